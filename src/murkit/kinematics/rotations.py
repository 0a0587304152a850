"""Rotation matrices, unit quaternions (scalar first, body to NED) and Euler angles (zyx).

Every function takes the backend ``ops`` (:mod:`murkit.backend`) first, so the same code evaluates in NumPy and
builds CasADi graphs. Equations: spec 01, section "Kinematics". With NumPy the functions broadcast over leading
axes: a (..., 4) array of quaternions gives (..., 3, 3) rotations, (..., 4) products, (..., 3) Euler angles, so
batches of states need no hand-written copies (every formula is written once, here).
"""

from __future__ import annotations

import numpy as np

from murkit.backend import NUMPY, Array, Ops

#: |sin(pitch)| above 1 - this counts as gimbal lock in :func:`euler_from_quat` (pitch within ~1.4e-6 rad of
#: +-90 deg, where the roll/yaw split is pure rounding noise).
GIMBAL_LOCK_TOLERANCE = 1e-12


def _split(ops: Ops, a: Array, n: int) -> list[Array]:
    """The ``n`` components of a vector: the last axis of a NumPy array (batched), the rows of a CasADi one."""
    if ops is NUMPY:
        arr = np.asarray(a, dtype=float)
        return [arr[..., i] for i in range(n)]
    return [a[i] for i in range(n)]


def _vector(ops: Ops, entries: list[Array]) -> Array:
    """A vector of scalar entries; with NumPy entries of shape (...) broadcast to a (..., len) array."""
    if ops is not NUMPY:
        return ops.vec(entries)
    if all(np.ndim(e) == 0 for e in entries):
        return np.array(entries, dtype=float)
    return np.stack(np.broadcast_arrays(*[np.asarray(e, dtype=float) for e in entries]), axis=-1)


def _matrix(ops: Ops, rows: list[list[Array]]) -> Array:
    """A matrix of scalar entries; with NumPy entries of shape (...) broadcast to a (..., r, c) array."""
    if ops is not NUMPY:
        return ops.mat(rows)
    flat = [e for row in rows for e in row]
    if all(np.ndim(e) == 0 for e in flat):
        return np.array(rows, dtype=float)
    parts = np.broadcast_arrays(*[np.asarray(e, dtype=float) for e in flat])
    return np.stack(parts, axis=-1).reshape(*parts[0].shape, len(rows), len(rows[0]))


def skew(ops: Ops, a: Array) -> Array:
    """Skew-symmetric matrix ``S(a)`` with ``S(a) b = a x b`` (spec 01).

    Parameters
    ----------
    ops : backend
    a : (3,) vector
        With NumPy also (..., 3).

    Returns
    -------
    (3, 3) matrix, (..., 3, 3) for a NumPy batch
    """
    x, y, z = _split(ops, a, 3)
    return _matrix(ops, [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def R_from_quat(ops: Ops, q: Array) -> Array:
    """Rotation ``R_nb`` (body {b} to NED {n}) from a unit quaternion, ``R = I + 2 eta S(eps) + 2 S(eps)^2``.

    Parameters
    ----------
    ops : backend
    q : (4,) unit quaternion ``[eta, eps1, eps2, eps3]``, scalar first
        With NumPy also (..., 4).

    Returns
    -------
    (3, 3) rotation matrix, (..., 3, 3) for a NumPy batch (the entries of ``I + 2 eta S + 2 S^2`` written out)
    """
    w, x, y, z = _split(ops, q, 4)
    return _matrix(
        ops,
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ],
    )


def R_from_euler(ops: Ops, phi: Array, theta: Array, psi: Array) -> Array:
    """Rotation ``R_nb = Rz(psi) Ry(theta) Rx(phi)`` (body {b} to NED {n}) from zyx Euler angles.

    Spec 01, "Kinematics": ``R(Theta) = Rz(psi) Ry(theta) Rx(phi)``.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    phi, theta, psi : scalar
        Roll, pitch and yaw of {b} relative to {n}, rad (floats, or CasADi scalars; NumPy arrays broadcast).

    Returns
    -------
    (3, 3) rotation matrix ``R_nb`` ((..., 3, 3) for NumPy arrays of angles)
    """
    cphi, sphi = ops.cos(phi), ops.sin(phi)
    cth, sth = ops.cos(theta), ops.sin(theta)
    cpsi, spsi = ops.cos(psi), ops.sin(psi)
    return _matrix(
        ops,
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ],
    )


def T_euler(ops: Ops, phi: Array, theta: Array) -> Array:
    """Euler-rate transform ``T_Theta`` with ``Theta_dot = T_Theta omega`` (singular at pitch +-90 deg).

    Spec 01, "Kinematics": ``T_Theta = [[1, s_phi t_theta, c_phi t_theta], [0, c_phi, -s_phi],
    [0, s_phi / c_theta, c_phi / c_theta]]``. Yaw does not enter.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    phi, theta : scalar
        Roll and pitch, rad (floats, or CasADi scalars).

    Returns
    -------
    (3, 3) matrix
        Maps the angular velocity ``omega`` of {b} relative to {n}, in {b} (rad/s), to the Euler-angle rates
        ``[phi_dot, theta_dot, psi_dot]`` (rad/s).
    """
    cphi, sphi = ops.cos(phi), ops.sin(phi)
    cth, tth = ops.cos(theta), ops.tan(theta)
    return _matrix(ops, [[1.0, sphi * tth, cphi * tth], [0.0, cphi, -sphi], [0.0, sphi / cth, cphi / cth]])


def T_q(ops: Ops, q: Array) -> Array:
    """Quaternion-rate transform ``T_q = 1/2 [[-eps^T], [eta I3 + S(eps)]]`` (4 x 3), ``q_dot = T_q omega``.

    Spec 01, "Kinematics" (quaternion rate).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        ``[eta, eps1, eps2, eps3]``, scalar first, body {b} to NED {n} (the formula is linear in ``q``; it is
        not normalised here).

    Returns
    -------
    (4, 3) matrix
        Maps the angular velocity ``omega`` of {b} relative to {n}, in {b} (rad/s), to ``q_dot`` (1/s).
    """
    eta, e1, e2, e3 = _split(ops, q, 4)
    return 0.5 * _matrix(ops, [[-e1, -e2, -e3], [eta, -e3, e2], [e3, eta, -e1], [-e2, e1, eta]])


def quat_rate(ops: Ops, q: Array, omega_b: Array, gamma: float = 0.0) -> Array:
    """Quaternion derivative with the continuous unit-norm correction (spec 01).

    ``q_dot = T_q(q) omega + (gamma / 2)(1 - q^T q) q``; ``gamma = 0`` gives the plain kinematics.

    Parameters
    ----------
    ops : backend
    q : (4,) quaternion, scalar first
    omega_b : (3,) angular velocity of {b} relative to {n}, in {b}, rad/s
    gamma : float
        Correction gain, 1/s, >= 0.
    """
    out = T_q(ops, q) @ omega_b
    if gamma != 0.0:
        out = out + 0.5 * gamma * (1.0 - ops.dot(q, q)) * q
    return out


def J_q(ops: Ops, q: Array) -> Array:
    """Pose-rate Jacobian ``J_q = blockdiag(R(q), T_q(q))`` (7 x 6), ``eta_dot = J_q nu``.

    Spec 01, "Kinematics" (whole pose).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) unit quaternion
        Attitude ``[eta, eps1, eps2, eps3]``, scalar first, body {b} to NED {n}.

    Returns
    -------
    (7, 6) matrix
        Maps the body velocity ``nu = [v, omega]`` (in {b}, m/s and rad/s) to ``eta_dot = [p_dot, q_dot]``
        (position rate in {n}, m/s; quaternion rate, 1/s).
    """
    return ops.blocks([[R_from_quat(ops, q), ops.zeros(3, 3)], [ops.zeros(4, 3), T_q(ops, q)]])


def quat_mult(ops: Ops, a: Array, b: Array) -> Array:
    """Hamilton product ``a (x) b`` of two scalar-first quaternions.

    For unit quaternions it composes rotations: ``R(a (x) b) = R(a) R(b)`` (e.g. ``q_nb (x) q_bc = q_nc``).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    a, b : (4,) quaternions
        Scalar first, ``[w, x, y, z]``; NumPy (..., 4) batches broadcast against each other.

    Returns
    -------
    (4,) quaternion ``a (x) b``, scalar first ((..., 4) for NumPy batches)
    """
    a0, a1, a2, a3 = _split(ops, a, 4)
    b0, b1, b2, b3 = _split(ops, b, 4)
    return _vector(
        ops,
        [
            a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
        ],
    )


def quat_conj(ops: Ops, q: Array) -> Array:
    """Conjugate ``q* = [eta, -eps]`` (the inverse of a unit quaternion: ``R(q*) = R(q)^T``).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        ``[eta, eps1, eps2, eps3]``, scalar first (NumPy: also (..., 4)).

    Returns
    -------
    (4,) quaternion ``[eta, -eps1, -eps2, -eps3]`` ((..., 4) for a NumPy batch)
    """
    w, x, y, z = _split(ops, q, 4)
    return _vector(ops, [w, -x, -y, -z])


def quat_normalize(q: Array) -> Array:
    """Project a NumPy quaternion back onto the unit sphere (post-step renormalisation, spec 01).

    Parameters
    ----------
    q : (4,) or (..., 4) array_like
        Quaternions, scalar first, non-zero (NumPy only).

    Returns
    -------
    array of the shape of ``q``, ``q / |q|`` along the last axis
    """
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_from_zyx(ops: Ops, phi: Array, theta: Array, psi: Array) -> Array:
    """Unit quaternion (scalar first) of ``Rz(psi) Ry(theta) Rx(phi)`` in either backend (spec 01, zyx).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    phi, theta, psi : scalar
        Roll, pitch and yaw of {b} relative to {n}, rad (NumPy arrays broadcast).

    Returns
    -------
    (4,) quaternion ``[eta, eps1, eps2, eps3]``, body {b} to NED {n} ((..., 4) for NumPy arrays), with
    ``R_from_quat(q)`` equal to :func:`R_from_euler` of the same angles.
    """
    cr, sr = ops.cos(0.5 * phi), ops.sin(0.5 * phi)
    cp, sp = ops.cos(0.5 * theta), ops.sin(0.5 * theta)
    cy, sy = ops.cos(0.5 * psi), ops.sin(0.5 * psi)
    return _vector(
        ops,
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
    )


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """NumPy form of :func:`quat_from_zyx`: the unit quaternion of zyx Euler angles (rad).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw of {b} relative to {n} (zyx convention), rad.

    Returns
    -------
    (4,) array
        Unit quaternion ``[eta, eps1, eps2, eps3]``, body {b} to NED {n}.
    """
    return np.asarray(quat_from_zyx(NUMPY, phi, theta, psi))


def quat_left_matrix(ops: Ops, q: Array) -> Array:
    """``L(q)`` with ``q (x) p = L(q) p`` (4 x 4), the left factor of the Hamilton product as a matrix.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        ``[w, x, y, z]``, scalar first (NumPy: also (..., 4)).

    Returns
    -------
    (4, 4) matrix ((..., 4, 4) for a NumPy batch)
    """
    w, x, y, z = _split(ops, q, 4)
    return _matrix(ops, [[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def quat_right_matrix(ops: Ops, q: Array) -> Array:
    """``Rm(q)`` with ``p (x) q = Rm(q) p`` (4 x 4), the right factor of the Hamilton product as a matrix.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        ``[w, x, y, z]``, scalar first (NumPy: also (..., 4)).

    Returns
    -------
    (4, 4) matrix ((..., 4, 4) for a NumPy batch)
    """
    w, x, y, z = _split(ops, q, 4)
    return _matrix(ops, [[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def quat_angle(ops: Ops, q: Array) -> Array:
    """Rotation angle ``2 atan2(|eps|, |eta|)`` of a unit quaternion, rad in ``[0, pi]`` (sign of q ignored).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        Scalar first (NumPy: also (..., 4), giving (...)).

    Returns
    -------
    scalar (NumPy batch: (...) array)
    """
    w, x, y, z = _split(ops, q, 4)
    return 2.0 * ops.arctan2(ops.sqrt(x * x + y * y + z * z), ops.fabs(w))


def rotation_vector(q: Array) -> np.ndarray:
    """Rotation vector (angle in ``[0, pi]`` times the unit axis) of NumPy unit quaternions, rad.

    Parameters
    ----------
    q : (4,) or (..., 4) array_like
        Unit quaternions, scalar first; ``q`` and ``-q`` give the same vector.

    Returns
    -------
    (3,) or (..., 3) array (zero for the identity)
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0.0, -q, q)
    n = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(n, q[..., :1])
    return np.asarray(np.where(n < 1e-300, 0.0, q[..., 1:] * (angle / np.where(n < 1e-300, 1.0, n))))


def quat_perturb(ops: Ops, q: Array, dtheta: Array) -> Array:
    """Attitude rotated by a small body-frame rotation vector: ``q (x) [1, dtheta / 2]``, renormalised.

    The first-order exponential map of a drift-projection step (spec 02, "Drift"); exact to second order in
    ``|dtheta|`` (the ~1e-12 residuals of a projection).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) unit quaternion, scalar first, body {b} to NED {n} (NumPy: also (..., 4))
    dtheta : (3,) rotation vector in {b}, rad (NumPy: also (..., 3))

    Returns
    -------
    (4,) unit quaternion ((..., 4) for NumPy batches)
    """
    dx, dy, dz = _split(ops, dtheta, 3)
    p = quat_mult(ops, q, _vector(ops, [1.0 + 0.0 * dx, 0.5 * dx, 0.5 * dy, 0.5 * dz]))
    if ops is NUMPY:
        return quat_normalize(p)
    return p / ops.norm(p)


def euler_from_quat(ops: Ops, q: Array) -> Array:
    """Roll, pitch, yaw (rad) of a unit quaternion (zyx convention; pitch clipped at +-90 deg).

    The inverse of :func:`quat_from_euler` (spec 01: Euler angles are derived for output only). At gimbal lock
    (``|sin(pitch)| > 1 - GIMBAL_LOCK_TOLERANCE``) only ``psi - phi`` (or ``psi + phi``) is defined: roll is
    reported as 0 and yaw as ``2 atan2(q3, q0)`` wrapped to ``[-pi, pi]``.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) unit quaternion
        Attitude ``[q0, q1, q2, q3]``, scalar first, body {b} to NED {n}; with NumPy also (..., 4).

    Returns
    -------
    (3,) vector, (..., 3) for a NumPy batch
        ``[phi, theta, psi]``: roll and yaw in ``[-pi, pi]``, pitch in ``[-pi/2, pi/2]``, rad.
    """
    q0, q1, q2, q3 = _split(ops, q, 4)
    s_theta = ops.clip(2.0 * (q0 * q2 - q3 * q1), -1.0, 1.0)
    theta = ops.arcsin(s_theta)
    # At pitch +-90 deg (gimbal lock) only psi -+ phi is defined: report phi = 0, psi = 2 atan2(q3, q0).
    locked = ops.fabs(s_theta) > 1.0 - GIMBAL_LOCK_TOLERANCE
    phi = ops.where(locked, 0.0, ops.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2)))
    psi_locked = 2.0 * ops.arctan2(q3, q0)
    psi_locked = ops.arctan2(ops.sin(psi_locked), ops.cos(psi_locked))
    psi = ops.where(
        locked, psi_locked, ops.arctan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    )
    return _vector(ops, [phi, theta, psi])


def euler_from_quat_np(q: Array) -> np.ndarray:
    """NumPy shortcut of :func:`euler_from_quat`.

    Parameters
    ----------
    q : (4,) array_like
        Unit quaternion, scalar first, body {b} to NED {n}.

    Returns
    -------
    (3,) array
        Roll, pitch, yaw, rad.
    """
    return np.asarray(euler_from_quat(NUMPY, np.asarray(q, dtype=float)))
