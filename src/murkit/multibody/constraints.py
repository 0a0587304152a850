"""Constraint rows ``Phi nu_dot = b`` of one rigid connection, in the forms of spec 02.

Per connection between A and B the rows act on ``[v_dot_A, w_dot_A, v_dot_B, w_dot_B]`` (12 columns):

* **NED form** (the source's, the faithful reference): position loop closure ``c1 = p_A + R_A r_A - p_B - R_B r_B``
  differentiated twice (``Phi1``, ``b1``), plus orientation rows, either
  - ``"minimal"``: equal angular velocity in {n}, ``R_A w_A - R_B w_B = 0`` (3 rows, full rank, ``b2 = 0``), or
  - ``"quaternion"``: ``c2 = q_A* (x) q_B - q_rel`` differentiated twice (4 rows, rank 3: exercises the
    pseudo-inverse). The source writes ``q_A (x) q_B*``; with body-to-NED quaternions that product is not constant
    for welded bodies with different attitudes (see :mod:`murkit.multibody.morphology`), so the constant
    relative quaternion ``q_A* (x) q_B`` is used, with ``G`` matrices from its two linear forms.
* **Body form** (the fast path): ``w_B = C^T w_A``, ``v_B = C^T (v_A - S(r_A) w_A) + S(r_B) C^T w_A`` with the
  constant ``C = C_AB``: constant ``Phi``, ``b = 0``.
"""

from __future__ import annotations

import numpy as np

from murkit.backend import NUMPY
from murkit.kinematics.rotations import R_from_quat, T_q, quat_conj, quat_mult, skew
from murkit.multibody.morphology import Connection

ORIENTATION_FORMS = ("minimal", "quaternion")


def quat_left_matrix(q: np.ndarray) -> np.ndarray:
    """``L(q)`` with ``q (x) p = L(q) p`` (4 x 4).

    Parameters
    ----------
    q : (4,) array
        Quaternion ``[w, x, y, z]``, scalar first (the left factor of the Hamilton product).

    Returns
    -------
    (4, 4) array
    """
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def quat_right_matrix(q: np.ndarray) -> np.ndarray:
    """``Rm(q)`` with ``p (x) q = Rm(q) p`` (4 x 4).

    Parameters
    ----------
    q : (4,) array
        Quaternion ``[w, x, y, z]``, scalar first (the right factor of the Hamilton product).

    Returns
    -------
    (4, 4) array
    """
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


_CONJ = np.diag([1.0, -1.0, -1.0, -1.0])


def ned_rows(
    conn: Connection, x_a: np.ndarray, x_b: np.ndarray, orientation: str = "minimal"
) -> tuple[np.ndarray, np.ndarray]:
    """Constraint rows of the NED (source) form for one connection.

    Spec 02, "The rigid connection between modules A and B": position rows ``Phi1``, ``b1`` and the
    orientation rows ``Phi2``, ``b2`` of the chosen form (see the module docstring for the quaternion form).

    Parameters
    ----------
    conn : Connection
        The weld: common point ``r_a``, ``r_b`` in the body frames of A and B (m) and relative attitude
        ``q_rel`` (:class:`~murkit.multibody.morphology.Connection`).
    x_a, x_b : (13,) arrays
        States ``[p_n (3), q (4, scalar first, body->NED), v_b (3), w_b (3)]`` of modules A and B.
    orientation : ``"minimal"`` (3 rows) or ``"quaternion"`` (4 rows)

    Returns
    -------
    Phi : (6 or 7, 12) rows on ``[nu_dot_A, nu_dot_B]``
    b : (6 or 7,) right-hand side
    """
    q_a, v_a, w_a = x_a[3:7], x_a[7:10], x_a[10:13]
    q_b, v_b, w_b = x_b[3:7], x_b[7:10], x_b[10:13]
    R_a = R_from_quat(NUMPY, q_a)
    R_b = R_from_quat(NUMPY, q_b)
    S_ra = skew(NUMPY, conn.r_a)
    S_rb = skew(NUMPY, conn.r_b)
    phi1 = np.hstack([R_a, -R_a @ S_ra, -R_b, R_b @ S_rb])
    b1 = -R_a @ skew(NUMPY, w_a) @ (v_a + np.cross(w_a, conn.r_a)) + R_b @ skew(NUMPY, w_b) @ (
        v_b + np.cross(w_b, conn.r_b)
    )
    z3 = np.zeros((3, 3))
    if orientation == "minimal":
        phi2 = np.hstack([z3, R_a, z3, -R_b])
        b2 = np.zeros(3)
    elif orientation == "quaternion":
        G_a = quat_left_matrix(np.asarray(quat_conj(NUMPY, q_a)))  # q_A* (x) q_B = G_a q_B
        G_b = quat_right_matrix(q_b) @ _CONJ  # q_A* (x) q_B = G_b q_A
        T_a, T_b = T_q(NUMPY, q_a), T_q(NUMPY, q_b)
        qd_a, qd_b = T_a @ w_a, T_b @ w_b
        z43 = np.zeros((4, 3))
        phi2 = np.hstack([z43, G_b @ T_a, z43, G_a @ T_b])
        cross_term = np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, qd_a), qd_b))
        b2 = -(G_b @ T_q(NUMPY, qd_a) @ w_a + G_a @ T_q(NUMPY, qd_b) @ w_b + 2.0 * cross_term)
    else:
        raise ValueError(f"orientation must be one of {ORIENTATION_FORMS}, got {orientation!r}")
    return np.vstack([phi1, phi2]), np.concatenate([b1, b2])


def body_rows(conn: Connection) -> np.ndarray:
    """Constant constraint rows of the body form (6 x 12); ``b = 0``.

    Rows: ``C^T v_A + (S(r_B) C^T - C^T S(r_A)) w_A - v_B = 0`` and ``C^T w_A - w_B = 0`` (spec 02, "The same
    weld in body-frame velocities", with ``C = C_AB``).

    Parameters
    ----------
    conn : Connection
        The weld: common point ``r_a``, ``r_b`` in the body frames of A and B (m) and relative attitude
        ``q_rel`` (:class:`~murkit.multibody.morphology.Connection`).

    Returns
    -------
    (6, 12) array
        Rows acting on ``[v_A, w_A, v_B, w_B]`` (each in its own body frame), or on their derivatives.
    """
    Ct = conn.C_ab.T
    I3 = np.eye(3)
    z3 = np.zeros((3, 3))
    top = np.hstack([Ct, skew(NUMPY, conn.r_b) @ Ct - Ct @ skew(NUMPY, conn.r_a), -I3, z3])
    bottom = np.hstack([z3, Ct, z3, -I3])
    return np.vstack([top, bottom])


def position_residual(conn: Connection, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Loop-closure residual ``c1 = p_A + R_A r_A - p_B - R_B r_B`` in {n}, m (3,).

    Spec 02, "The rigid connection between modules A and B" (position loop closure).

    Parameters
    ----------
    conn : Connection
        The weld: common point ``r_a``, ``r_b`` in the body frames of A and B (m) and relative attitude
        ``q_rel`` (:class:`~murkit.multibody.morphology.Connection`).
    x_a, x_b : (13,) arrays
        States ``[p_n (3), q (4, scalar first, body->NED), v_b (3), w_b (3)]`` of modules A and B.

    Returns
    -------
    (3,) array
        ``c1`` in {n}, m (zero when the weld holds).
    """
    R_a = R_from_quat(NUMPY, x_a[3:7])
    R_b = R_from_quat(NUMPY, x_b[3:7])
    return np.asarray(x_a[0:3] + R_a @ conn.r_a - x_b[0:3] - R_b @ conn.r_b)


def orientation_residual(conn: Connection, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Attitude residual of a weld as a rotation vector in {n}, rad (3,).

    It is the rotation vector of ``R_A C_AB R_B^T`` (identity when the weld holds); to first order a pose
    perturbation ``R_i <- R_i (I + S(d_i))`` changes it by ``R_A d_A - R_B d_B``, the minimal orientation rows.

    Parameters
    ----------
    conn : Connection
        The weld: common point ``r_a``, ``r_b`` in the body frames of A and B (m) and relative attitude
        ``q_rel`` (:class:`~murkit.multibody.morphology.Connection`).
    x_a, x_b : (13,) arrays
        States ``[p_n (3), q (4, scalar first, body->NED), v_b (3), w_b (3)]`` of modules A and B.

    Returns
    -------
    (3,) array
        Rotation vector in {n}, rad (angle in ``[0, pi]`` times the unit axis; zero when the weld holds).
    """
    q_err = np.asarray(quat_mult(NUMPY, quat_mult(NUMPY, x_a[3:7], conn.q_rel), quat_conj(NUMPY, x_b[3:7])))
    if q_err[0] < 0.0:
        q_err = -q_err
    n = np.linalg.norm(q_err[1:])
    if n < 1e-300:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(n, q_err[0])
    return np.asarray(q_err[1:] / n * angle)


def quaternion_residual(conn: Connection, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Residual of the 4-row quaternion form, ``c2 = q_A* (x) q_B - q_rel`` (4,).

    Spec 02, "The rigid connection between modules A and B" (orientation), with the constant relative
    quaternion ``q_A* (x) q_B`` instead of the source's ``q_A (x) q_B*`` (see the module docstring).

    Parameters
    ----------
    conn : Connection
        The weld: common point ``r_a``, ``r_b`` in the body frames of A and B (m) and relative attitude
        ``q_rel`` (:class:`~murkit.multibody.morphology.Connection`).
    x_a, x_b : (13,) arrays
        States ``[p_n (3), q (4, scalar first, body->NED), v_b (3), w_b (3)]`` of modules A and B.

    Returns
    -------
    (4,) array
        ``c2``, dimensionless (zero when the weld holds; not sign-invariant: ``-q_rel`` is the same attitude).
    """
    return np.asarray(np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, x_a[3:7]), x_b[3:7])) - conn.q_rel)
