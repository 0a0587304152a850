"""Motion-capture marker kinematics: moving simulated output to the tracked marker frame {Q} (spec 04).

An optical tracker reports the pose of a marker frame {Q} fixed on the vehicle at ``r_bq_b`` (the
source's ``p_Q``) from the CoM, in the body frame {b}. To compare like with like, the simulated CoM motion is
moved to the marker (spec 04, "Motion-capture kinematics")::

    p_Q^n = p^n + R_nb r_bq_b
    v_Q^n = v^n + omega^n x (R_nb r_bq_b)

with ``p^n`` the CoM position in NED, ``v^n = R_nb v_b`` its NED velocity and ``omega^n = R_nb omega_b`` the
angular velocity of {b} relative to {n}, expressed in {n}. The marker frame is assumed parallel to {b} (the
tracker's rigid body is aligned with the hull), so the attitude columns are unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import DataError
from murkit.kinematics.rotations import R_from_euler, R_from_quat

BRACKET_MARKER_OFFSET_B: tuple[float, float, float] = (0.2415, -0.165, 0.0)
"""Marker offset ``p_Q`` of the two-BlueROV bracket pair in the body frame, m (spec 04)."""


def marker_position(p_nb_n: np.ndarray, R_nb: np.ndarray, r_bq_b: Sequence[float]) -> np.ndarray:
    """Position of the marker, ``p_Q^n = p^n + R_nb p_Q`` (spec 04, "Motion-capture kinematics").

    Parameters
    ----------
    p_nb_n : (3,) or (N, 3) array
        CoM position in NED, m.
    R_nb : (3, 3) or (N, 3, 3) array
        Rotation from {b} to {n}.
    r_bq_b : (3,) sequence
        Marker offset from the CoM in {b}, m.

    Returns
    -------
    (3,) or (N, 3) array
        Marker position in NED, m.
    """
    r = np.asarray(r_bq_b, dtype=float)
    p_q: np.ndarray = np.asarray(p_nb_n, dtype=float) + np.einsum(
        "...ij,j->...i", np.asarray(R_nb, dtype=float), r
    )
    return p_q


def marker_velocity(
    v_nb_n: np.ndarray, omega_nb_n: np.ndarray, R_nb: np.ndarray, r_bq_b: Sequence[float]
) -> np.ndarray:
    """Velocity of the marker, ``v_Q^n = v^n + omega^n x (R_nb p_Q)`` (spec 04, "Motion-capture kinematics").

    Parameters
    ----------
    v_nb_n : (3,) or (N, 3) array
        CoM linear velocity in NED, m/s.
    omega_nb_n : (3,) or (N, 3) array
        Angular velocity of {b} relative to {n}, expressed in {n}, rad/s.
    R_nb : (3, 3) or (N, 3, 3) array
        Rotation from {b} to {n}.
    r_bq_b : (3,) sequence
        Marker offset from the CoM in {b}, m.

    Returns
    -------
    (3,) or (N, 3) array
        Marker velocity in NED, m/s.
    """
    r_n = np.einsum("...ij,j->...i", np.asarray(R_nb, dtype=float), np.asarray(r_bq_b, dtype=float))
    return np.asarray(v_nb_n, dtype=float) + np.cross(np.asarray(omega_nb_n, dtype=float), r_n)


def rotations_from_columns(columns: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    """Rotations ``R_nb`` of module ``name`` from trajectory columns (quaternion if present, else Euler).

    Parameters
    ----------
    columns : mapping of column name to (N,) array
        Trajectory columns in the result-folder contract (spec 00).
    name : str
        Module name.

    Returns
    -------
    (N, 3, 3) array
        ``R_nb`` per sample.

    Raises
    ------
    DataError
        If neither ``<name>.qw..qz`` nor ``<name>.roll/pitch/yaw`` are present.
    """
    quat = [f"{name}.{f}" for f in ("qw", "qx", "qy", "qz")]
    euler = [f"{name}.{f}" for f in ("roll", "pitch", "yaw")]
    if all(c in columns for c in quat):
        q = np.column_stack([columns[c] for c in quat])
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        return np.array([R_from_quat(NUMPY, qk) for qk in q])
    if all(c in columns for c in euler):
        e = np.column_stack([columns[c] for c in euler])
        return np.array([R_from_euler(NUMPY, *ek) for ek in e])
    raise DataError(f"module '{name}' has neither quaternion nor Euler-angle columns", key=f"{name}.qw")


def marker_columns(
    columns: Mapping[str, np.ndarray], name: str, r_bq_b: Sequence[float]
) -> dict[str, np.ndarray]:
    """Move one module's trajectory columns from its CoM to the marker {Q} (spec 04).

    Positions ``<name>.x/y/z`` become ``p_Q^n``; body velocities ``<name>.u/v/w`` become the marker velocity
    expressed in {b}, ``R_nb^T v_Q^n = v_b + omega_b x p_Q`` (the same vector as spec 04's ``v_Q^n``, seen in
    the body frame, so it can be compared with surge/sway estimated from the tracker). Attitude and
    angular-velocity columns are unchanged (the marker frame is parallel to {b}); other columns are copied.

    Parameters
    ----------
    columns : mapping of column name to (N,) array
        Trajectory columns (spec 00): ``<name>.x y z``, the attitude and, if present, ``u v w p q r``.
    name : str
        Module name.
    r_bq_b : (3,) sequence
        Marker offset from the CoM in {b}, m.

    Returns
    -------
    dict of column name to (N,) array
        A new set of columns.
    """
    out = {k: np.asarray(v, dtype=float).copy() for k, v in columns.items()}
    R_nb = rotations_from_columns(columns, name)
    pos = [f"{name}.{f}" for f in ("x", "y", "z")]
    if all(c in columns for c in pos):
        p_q = marker_position(np.column_stack([columns[c] for c in pos]), R_nb, r_bq_b)
        for i, c in enumerate(pos):
            out[c] = p_q[:, i]
    lin = [f"{name}.{f}" for f in ("u", "v", "w")]
    ang = [f"{name}.{f}" for f in ("p", "q", "r")]
    if all(c in columns for c in lin + ang):
        v_b = np.column_stack([columns[c] for c in lin])
        w_b = np.column_stack([columns[c] for c in ang])
        v_n = np.einsum("nij,nj->ni", R_nb, v_b)
        w_n = np.einsum("nij,nj->ni", R_nb, w_b)
        vq_n = marker_velocity(v_n, w_n, R_nb, r_bq_b)
        vq_b = np.einsum("nji,nj->ni", R_nb, vq_n)
        for i, c in enumerate(lin):
            out[c] = vq_b[:, i]
    return out
