"""The rigid weld between two modules, written once: constraint rows, residuals, projection (spec 02).

Every consumer of a weld (the NumPy reference, the compiled CasADi graphs, the fault diagnostics, the scenario
loader) evaluates it here. The functions take the backend ``ops`` first (:mod:`murkit.backend`): with NumPy
the states broadcast over leading axes (``x_a``, ``x_b`` of shape (..., 13) against connection data of shape
(..., 3)/(..., 4)), with CasADi they build graphs of (13, 1) states. A connection between A and B welds the
common point ``r_A``/``r_B`` (in the body frames) and freezes ``q_rel = q_A* (x) q_B``.

Per connection:

* **position error** ``c1 = p_A + R_A r_A - p_B - R_B r_B`` in {n} (spec 02, position loop closure);
* **attitude error** ``q_err = q_A (x) q_rel (x) q_B*`` in {n} (identity when the weld holds; its rotation
  vector is to first order ``R_A d_A - R_B d_B`` for body perturbations ``R <- R (I + S(d))``);
* **rates** ``c1_dot = R_A (v_A + w_A x r_A) - R_B (v_B + w_B x r_B)`` and ``R_A w_A - R_B w_B`` (the minimal
  NED rows applied to the velocities);
* **rows**: the NED form of the source (:func:`ned_rows`, position rows plus minimal or quaternion orientation
  rows) and the constant body form (:func:`body_rows`, ``w_B = C^T w_A``,
  ``v_B = C^T (v_A - S(r_A) w_A) + S(r_B) C^T w_A``);
* **projection** of poses onto the welds (spec 02, "Drift"): Newton steps of the mass-weighted minimal
  correction with the residual expressed in the frame of module B, where the Jacobian of a body perturbation
  ``p <- p + R d_v``, ``R <- R exp(S(d_w))`` is constant (:func:`projection_rows`). The NED rows are these rows
  premultiplied by ``R_B``, so both give the same minimal-norm step to second order in the residual.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.kinematics.rotations import (
    R_from_quat,
    T_q,
    quat_angle,
    quat_conj,
    quat_left_matrix,
    quat_mult,
    quat_perturb,
    quat_right_matrix,
    rotation_vector,
    skew,
)

if TYPE_CHECKING:
    pass


class WeldGeometry(Protocol):
    """What the weld functions read of a connection.

    One :class:`~murkit.multibody.morphology.Connection`, or :class:`StackedWelds` (the same attributes with a
    leading axis, one entry per connection, for NumPy).
    """

    @property
    def r_a(self) -> np.ndarray:
        """Common point in the body frame of A, m: (3,) or (m, 3)."""

    @property
    def r_b(self) -> np.ndarray:
        """Common point in the body frame of B, m: (3,) or (m, 3)."""

    @property
    def q_rel(self) -> np.ndarray:
        """Relative attitude ``q_A* (x) q_B``, scalar first: (4,) or (m, 4)."""

    @property
    def C_ab(self) -> np.ndarray:
        """Relative rotation ``C_AB = R(q_rel)``: (3, 3) or (m, 3, 3)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class StackedWelds:
    """The geometry of m connections stacked on a leading axis (NumPy evaluation over all welds at once).

    Attributes
    ----------
    r_a, r_b : (m, 3) arrays, m
    q_rel : (m, 4) array
    C_ab : (m, 3, 3) array
    """

    r_a: np.ndarray
    r_b: np.ndarray
    q_rel: np.ndarray
    C_ab: np.ndarray


ORIENTATION_FORMS = ("minimal", "quaternion")

#: Newton steps of the pose projection stop when every residual entry is below this (m, or rad / 2).
PROJECTION_CONVERGED = 1e-15


# --- backend helpers: matrix-vector products and slices that broadcast in NumPy ---------------------------


def _mv(ops: Ops, A: Array, v: Array) -> Array:
    """``A v`` for (..., r, c) matrices and (..., c) vectors (NumPy) or CasADi matrices."""
    if ops is NUMPY:
        return np.einsum("...ij,...j->...i", A, v)
    return A @ v


def _mm(ops: Ops, A: Array, B: Array) -> Array:
    """``A B`` for stacks of matrices (NumPy) or CasADi matrices."""
    return np.matmul(A, B) if ops is NUMPY else A @ B


def _t(ops: Ops, A: Array) -> Array:
    """Transpose of (a stack of) matrices."""
    return np.swapaxes(A, -1, -2) if ops is NUMPY else A.T


def _part(ops: Ops, x: Array, a: int, b: int) -> Array:
    """Entries ``a:b`` of a state (the last axis of a NumPy batch)."""
    return x[..., a:b] if ops is NUMPY else x[a:b]


def _norm(ops: Ops, v: Array) -> Array:
    """Euclidean norm along the last axis (NumPy) or of a CasADi vector."""
    return np.linalg.norm(v, axis=-1) if ops is NUMPY else ops.norm(v)


def _const(ops: Ops, a: Array) -> Array:
    """Connection data as a constant of the backend."""
    if ops is NUMPY:
        return np.asarray(a, dtype=float)
    import casadi as ca

    return ca.DM(np.asarray(a, dtype=float))


# --- the weld of one connection ------------------------------------------------------------------------------


def weld_points(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> tuple[Array, Array]:
    """The common point seen from A and from B in {n}: ``p_A + R_A r_A`` and ``p_B + R_B r_B``, m.

    Parameters
    ----------
    ops : backend
    conn : Connection
        The weld (``r_a``, ``r_b`` in the body frames, m).
    x_a, x_b : (13,) states ``[p_n, q, v_b, w_b]`` of A and B (NumPy: also (..., 13); only the first 7 are read)

    Returns
    -------
    point_a, point_b : (3,) arrays in {n}, m (equal when the weld holds)
    """
    Ra = R_from_quat(ops, _part(ops, x_a, 3, 7))
    Rb = R_from_quat(ops, _part(ops, x_b, 3, 7))
    pa = _part(ops, x_a, 0, 3) + _mv(ops, Ra, _const(ops, conn.r_a))
    pb = _part(ops, x_b, 0, 3) + _mv(ops, Rb, _const(ops, conn.r_b))
    return pa, pb


def position_error(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> Array:
    """Loop-closure residual ``c1 = p_A + R_A r_A - p_B - R_B r_B`` in {n}, m (spec 02).

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    (3,) vector in {n}, m ((..., 3) for NumPy batches)
    """
    pa, pb = weld_points(ops, conn, x_a, x_b)
    return pa - pb


def attitude_error(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> Array:
    """Attitude residual quaternion ``q_A (x) q_rel (x) q_B*`` in {n} (the identity when the weld holds).

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    (4,) quaternion, scalar first ((..., 4) for NumPy batches)
    """
    q_a, q_b = _part(ops, x_a, 3, 7), _part(ops, x_b, 3, 7)
    return quat_mult(ops, quat_mult(ops, q_a, _const(ops, conn.q_rel)), quat_conj(ops, q_b))


def rate_errors(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> tuple[Array, Array]:
    """Rates of the weld residuals in {n}: ``c1_dot`` (m/s) and ``R_A w_A - R_B w_B`` (rad/s).

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    position_rate, angle_rate : (3,) vectors in {n}
    """
    Ra = R_from_quat(ops, _part(ops, x_a, 3, 7))
    Rb = R_from_quat(ops, _part(ops, x_b, 3, 7))
    v_a, w_a = _part(ops, x_a, 7, 10), _part(ops, x_a, 10, 13)
    v_b, w_b = _part(ops, x_b, 7, 10), _part(ops, x_b, 10, 13)
    r_a, r_b = _const(ops, conn.r_a), _const(ops, conn.r_b)
    pos = _mv(ops, Ra, v_a + ops.cross(w_a, r_a)) - _mv(ops, Rb, v_b + ops.cross(w_b, r_b))
    return pos, _mv(ops, Ra, w_a) - _mv(ops, Rb, w_b)


def residuals(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> tuple[Array, Array, Array, Array]:
    """The reported residuals of one weld: ``|c1|`` (m), attitude angle (rad) and their rates (m/s, rad/s).

    Spec 02, "Drift" (report the residuals in every result).

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    tuple of 4 scalars (NumPy batches: arrays of the leading shape)
    """
    pos_rate, ang_rate = rate_errors(ops, conn, x_a, x_b)
    return (
        _norm(ops, position_error(ops, conn, x_a, x_b)),
        quat_angle(ops, attitude_error(ops, conn, x_a, x_b)),
        _norm(ops, pos_rate),
        _norm(ops, ang_rate),
    )


def quick_residual(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> tuple[Array, Array]:
    """The cheap projection test: largest ``|c1|`` component (m) and largest entry of ``R_A C_AB - R_B`` (~rad).

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    (c1, dR)
        ``c1`` (3,) in {n}, m, and ``R_A C_AB - R_B`` (3, 3) (NumPy batches: leading axes added); the caller
        takes the largest absolute entries.
    """
    Ra = R_from_quat(ops, _part(ops, x_a, 3, 7))
    Rb = R_from_quat(ops, _part(ops, x_b, 3, 7))
    return position_error(ops, conn, x_a, x_b), _mm(ops, Ra, _const(ops, conn.C_ab)) - Rb


def pose_mismatch(
    conn: WeldGeometry, p_a: np.ndarray, q_a: np.ndarray, p_b: np.ndarray, q_b: np.ndarray
) -> tuple[float, float]:
    """Position (m) and angle (rad) by which two poses violate a connection (``|c1|`` and the attitude angle).

    Parameters
    ----------
    conn : Connection
    p_a, p_b : (3,) positions of modules a and b in {n}, m
    q_a, q_b : (4,) attitudes of a and b, unit quaternions, scalar first, body->NED

    Returns
    -------
    position : float
        ``|c1|``, m.
    angle : float
        Rotation angle of the relative-attitude error, rad, in ``[0, pi]``.
    """
    x_a = np.concatenate([p_a, q_a, np.zeros(6)])
    x_b = np.concatenate([p_b, q_b, np.zeros(6)])
    pos, ang, _, _ = residuals(NUMPY, conn, x_a, x_b)
    return float(pos), float(ang)


def orientation_residual(conn: WeldGeometry, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Attitude residual as the rotation vector of :func:`attitude_error` in {n}, rad (3,) (NumPy).

    Parameters
    ----------
    conn : Connection
    x_a, x_b : (13,) states of A and B

    Returns
    -------
    (3,) array, rad (zero when the weld holds)
    """
    return rotation_vector(attitude_error(NUMPY, conn, x_a, x_b))


def quaternion_residual(conn: WeldGeometry, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Residual of the 4-row quaternion form, ``c2 = q_A* (x) q_B - q_rel`` (4,) (NumPy).

    Spec 02 (orientation), with the constant relative quaternion ``q_A* (x) q_B`` instead of the source's
    ``q_A (x) q_B*`` (see :mod:`murkit.multibody.morphology`).

    Parameters
    ----------
    conn : Connection
    x_a, x_b : (13,) states of A and B

    Returns
    -------
    (4,) array (zero when the weld holds; not sign-invariant)
    """
    return np.asarray(np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, x_a[3:7]), x_b[3:7])) - conn.q_rel)


# --- constraint rows ----------------------------------------------------------------------------------------


def ned_rows(
    conn: WeldGeometry, x_a: np.ndarray, x_b: np.ndarray, orientation: str = "minimal"
) -> tuple[np.ndarray, np.ndarray]:
    """Constraint rows of the NED (source) form for one connection (the faithful reference, NumPy).

    Spec 02, "The rigid connection between modules A and B": position rows ``Phi1 = [R_A, -R_A S(r_A), -R_B,
    R_B S(r_B)]``, ``b1``, and the orientation rows: ``"minimal"`` (``R_A w_A - R_B w_B = 0``, 3 rows, ``b2 = 0``)
    or ``"quaternion"`` (``c2 = q_A* (x) q_B - q_rel`` differentiated twice, 4 rows of rank 3, with ``G``
    matrices from its two linear forms).

    Parameters
    ----------
    conn : Connection
    x_a, x_b : (13,) states ``[p_n, q, v_b, w_b]`` of A and B
    orientation : ``"minimal"`` (3 rows) or ``"quaternion"`` (4 rows)

    Returns
    -------
    Phi : (6 or 7, 12) rows on ``[nu_dot_A, nu_dot_B]``
    b : (6 or 7,) right-hand side
    """
    q_a, v_a, w_a = x_a[3:7], x_a[7:10], x_a[10:13]
    q_b, v_b, w_b = x_b[3:7], x_b[7:10], x_b[10:13]
    R_a, R_b = R_from_quat(NUMPY, q_a), R_from_quat(NUMPY, q_b)
    phi1 = np.hstack([R_a, -R_a @ skew(NUMPY, conn.r_a), -R_b, R_b @ skew(NUMPY, conn.r_b)])
    b1 = -R_a @ skew(NUMPY, w_a) @ (v_a + np.cross(w_a, conn.r_a)) + R_b @ skew(NUMPY, w_b) @ (
        v_b + np.cross(w_b, conn.r_b)
    )
    z3 = np.zeros((3, 3))
    if orientation == "minimal":
        phi2 = np.hstack([z3, R_a, z3, -R_b])
        b2 = np.zeros(3)
    elif orientation == "quaternion":
        G_a = quat_left_matrix(NUMPY, quat_conj(NUMPY, q_a))  # q_A* (x) q_B = G_a q_B
        G_b = quat_right_matrix(NUMPY, q_b) @ np.diag([1.0, -1.0, -1.0, -1.0])  # q_A* (x) q_B = G_b q_A
        T_a, T_b = T_q(NUMPY, q_a), T_q(NUMPY, q_b)
        qd_a, qd_b = T_a @ w_a, T_b @ w_b
        z43 = np.zeros((4, 3))
        phi2 = np.hstack([z43, G_b @ T_a, z43, G_a @ T_b])
        cross_term = np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, qd_a), qd_b))
        b2 = -(G_b @ T_q(NUMPY, qd_a) @ w_a + G_a @ T_q(NUMPY, qd_b) @ w_b + 2.0 * cross_term)
    else:
        raise ValueError(f"orientation must be one of {ORIENTATION_FORMS}, got {orientation!r}")
    return np.vstack([phi1, phi2]), np.concatenate([b1, b2])


def body_rows(conn: WeldGeometry) -> np.ndarray:
    """Constant velocity rows of the body form (6 x 12) on ``[v_A, w_A, v_B, w_B]``; ``b = 0``.

    ``C^T v_A + (S(r_B) C^T - C^T S(r_A)) w_A - v_B = 0`` and ``C^T w_A - w_B = 0`` (spec 02, "The same weld
    in body-frame velocities", ``C = C_AB``).

    Parameters
    ----------
    conn : Connection

    Returns
    -------
    (6, 12) array
    """
    Ct = conn.C_ab.T
    I3, z3 = np.eye(3), np.zeros((3, 3))
    top = np.hstack([Ct, skew(NUMPY, conn.r_b) @ Ct - Ct @ skew(NUMPY, conn.r_a), -I3, z3])
    return np.vstack([top, np.hstack([z3, Ct, z3, -I3])])


def projection_rows(conn: WeldGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Constant Jacobian (in the frame of module B) of the weld residual under body pose perturbations.

    For ``p_i <- p_i + R_i d_v,i`` and ``R_i <- R_i exp(S(d_w,i))`` the residual ``[R_B^T c1; 2 e_B]``
    (:func:`projection_residual`) changes by ``[C^T, -C^T S(r_A)] d_A + [-I, S(r_B)] d_B`` (position) and
    ``C^T d_w,A - d_w,B`` (attitude), with ``C = C_AB``.

    Parameters
    ----------
    conn : Connection

    Returns
    -------
    (rows_a, rows_b) : two (6, 6) arrays acting on ``d_A``, ``d_B`` (each ``[d_v, d_w]`` in its {b})
    """
    Ct = conn.C_ab.T
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    rows_a = np.vstack([np.hstack([Ct, -Ct @ skew(NUMPY, conn.r_a)]), np.hstack([Z3, Ct])])
    rows_b = np.vstack([np.hstack([-I3, skew(NUMPY, conn.r_b)]), np.hstack([Z3, -I3])])
    return rows_a, rows_b


def projection_residual(ops: Ops, conn: WeldGeometry, x_a: Array, x_b: Array) -> Array:
    """The weld residual in the frame of module B: ``[R_B^T c1 (m); 2 e_B (rad)]`` (6,).

    ``e_B`` is the vector part of ``q_B* (x) q_A (x) q_rel`` with the sign of its scalar part: half the
    attitude error's rotation vector in {b} of B.

    Parameters
    ----------
    ops : backend
    conn : Connection
    x_a, x_b : (13,) states of A and B (NumPy: also (..., 13))

    Returns
    -------
    (6,) vector ((..., 6) for NumPy batches)
    """
    q_a, q_b = _part(ops, x_a, 3, 7), _part(ops, x_b, 3, 7)
    Rb = R_from_quat(ops, q_b)
    c1_b = _mv(ops, _t(ops, Rb), position_error(ops, conn, x_a, x_b))
    q_err = quat_mult(ops, quat_mult(ops, quat_conj(ops, q_b), q_a), _const(ops, conn.q_rel))
    if ops is NUMPY:
        e = np.sign(q_err[..., :1]) * q_err[..., 1:4]
        return np.concatenate([c1_b, 2.0 * e], axis=-1)
    return ops.vec([c1_b, 2.0 * ops.sign(q_err[0]) * q_err[1:4]])


def apply_pose_step(ops: Ops, x: Array, d: Array) -> tuple[Array, Array]:
    """Position and attitude after a body perturbation ``d = [d_v, d_w]``: ``p + R d_v``, ``q (x) [1, d_w / 2]``.

    Parameters
    ----------
    ops : backend
    x : (13,) module state (only ``p``, ``q`` are read; NumPy: also (..., 13))
    d : (6,) perturbation in the module's {b}, m and rad

    Returns
    -------
    p : (3,) position in {n}, m
    q : (4,) unit quaternion, scalar first
    """
    q = _part(ops, x, 3, 7)
    d_v, d_w = _part(ops, d, 0, 3), _part(ops, d, 3, 6)
    return _part(ops, x, 0, 3) + _mv(ops, R_from_quat(ops, q), d_v), quat_perturb(ops, q, d_w)
