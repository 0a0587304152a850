"""Kinematics of spec 01 checked against independent constructions (elementary rotations, Rodrigues' formula,
the Hamilton-product form of the quaternion rate, the logistic law of the unit-norm correction)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from murkit.backend import NUMPY
from murkit.kinematics.rotations import (
    J_q,
    R_from_euler,
    R_from_quat,
    T_euler,
    T_q,
    euler_from_quat,
    quat_conj,
    quat_from_euler,
    quat_mult,
    quat_normalize,
    quat_rate,
    skew,
)

#: Products and sums of a few unit-size numbers: a handful of float64 roundings.
ROUNDING_TOL = 1e-12
#: Euler round trip: arcsin amplifies rounding by 1/cos(theta) <= 1/sin(0.05) ~ 20 at the pitch limit used.
ROUND_TRIP_TOL = 1e-10
#: Central differences with step FD_STEP: truncation ~ h^2 |w|^3 ~ 1e-12, rounding ~ eps/h ~ 1e-10.
FD_STEP = 1e-6
FD_TOL = 1e-8
#: RK4 with 1000 steps on the logistic norm law (rate gamma <= 5 /s, dt = 2e-3 s): local error (gamma dt)^5.
NORM_LAW_TOL = 1e-9
#: Pitch kept this far (rad) from +-90 deg where Euler angles are singular (spec 01).
PITCH_MARGIN = 0.05

angle = st.floats(-np.pi, np.pi, allow_nan=False)
pitch = st.floats(-np.pi / 2 + PITCH_MARGIN, np.pi / 2 - PITCH_MARGIN, allow_nan=False)
component = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = st.tuples(component, component, component).map(np.array)
raw_quat = (
    st.tuples(component, component, component, component)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
)
unit_quat = raw_quat.map(lambda q: q / np.linalg.norm(q))
omega_st = st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3).map(np.array)

PROPERTY = settings(max_examples=60, deadline=None)


def _Rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _Ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _Rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rodrigues(omega: np.ndarray, t: float) -> np.ndarray:
    """exp(S(omega) t) by Rodrigues' formula (independent of the code under test)."""
    angle_ = np.linalg.norm(omega) * t
    if abs(angle_) < 1e-15:
        return np.eye(3)
    k = omega / np.linalg.norm(omega)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle_) * K + (1 - np.cos(angle_)) * K @ K


def _euler_from_R(R: np.ndarray) -> np.ndarray:
    """zyx Euler angles read off a rotation matrix (Fossen 2011, eq. 2.44-2.46)."""
    return np.array([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(R[2, 0]), np.arctan2(R[1, 0], R[0, 0])])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@PROPERTY
@given(vec3, vec3)
def test_skew_is_cross_product(a: np.ndarray, b: np.ndarray) -> None:
    """S(a) b = a x b and S^T = -S (spec 01 definition), against numpy.cross."""
    S = skew(NUMPY, a)
    np.testing.assert_allclose(S @ b, np.cross(a, b), atol=ROUNDING_TOL)
    np.testing.assert_array_equal(S.T, -S)


@PROPERTY
@given(unit_quat)
def test_R_from_quat_is_rotation(q: np.ndarray) -> None:
    """R(q) of a unit quaternion is orthonormal with determinant +1 (a proper rotation, SO(3))."""
    R = R_from_quat(NUMPY, q)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=ROUNDING_TOL)
    assert abs(np.linalg.det(R) - 1.0) < ROUNDING_TOL


@PROPERTY
@given(angle, pitch, angle)
def test_R_from_euler_is_zyx_product(phi: float, theta: float, psi: float) -> None:
    """R(Theta) = Rz(psi) Ry(theta) Rx(phi) (spec 01), built here from elementary rotations."""
    np.testing.assert_allclose(
        R_from_euler(NUMPY, phi, theta, psi), _Rz(psi) @ _Ry(theta) @ _Rx(phi), atol=ROUNDING_TOL
    )


@PROPERTY
@given(angle, pitch, angle)
def test_quat_from_euler_gives_same_rotation(phi: float, theta: float, psi: float) -> None:
    """R_from_quat(quat_from_euler(Theta)) equals R_from_euler(Theta): the same zyx rotation twice."""
    q = quat_from_euler(phi, theta, psi)
    assert abs(np.linalg.norm(q) - 1.0) < ROUNDING_TOL
    np.testing.assert_allclose(R_from_quat(NUMPY, q), R_from_euler(NUMPY, phi, theta, psi), atol=ROUNDING_TOL)


@PROPERTY
@given(angle, pitch, angle)
def test_euler_quaternion_round_trip(phi: float, theta: float, psi: float) -> None:
    """Euler -> quaternion -> Euler returns the angles (mod 2 pi) away from pitch +-90 deg (spec 01)."""
    back = euler_from_quat(NUMPY, quat_from_euler(phi, theta, psi))
    np.testing.assert_allclose(_wrap(back - np.array([phi, theta, psi])), 0.0, atol=ROUND_TRIP_TOL)


@PROPERTY
@given(unit_quat)
def test_quaternion_euler_round_trip(q: np.ndarray) -> None:
    """Quaternion -> Euler -> quaternion returns +-q (double cover) when pitch is not near +-90 deg."""
    phi, theta, psi = euler_from_quat(NUMPY, q)
    if abs(theta) > np.pi / 2 - PITCH_MARGIN:
        return
    q2 = quat_from_euler(phi, theta, psi)
    sign = np.sign(q2 @ q)
    np.testing.assert_allclose(sign * q2, q, atol=ROUND_TRIP_TOL)


@PROPERTY
@given(unit_quat, unit_quat)
def test_hamilton_product_composes_rotations(a: np.ndarray, b: np.ndarray) -> None:
    """R(a (x) b) = R(a) R(b) and R(q*) = R(q)^T (Hamilton convention, scalar first)."""
    np.testing.assert_allclose(
        R_from_quat(NUMPY, quat_mult(NUMPY, a, b)), R_from_quat(NUMPY, a) @ R_from_quat(NUMPY, b), atol=1e-12
    )
    np.testing.assert_allclose(R_from_quat(NUMPY, quat_conj(NUMPY, a)), R_from_quat(NUMPY, a).T, atol=1e-12)


@PROPERTY
@given(unit_quat, omega_st)
def test_T_q_matches_rotation_matrix_rate(q: np.ndarray, omega: np.ndarray) -> None:
    """Along q_dot = T_q(q) omega, R(q) changes as R_dot = R S(omega) (body angular velocity, spec 01).

    Central finite difference of R along q +- h q_dot (R is quadratic in q, so the difference is exact up to
    rounding).
    """
    q_dot = T_q(NUMPY, q) @ omega
    R_plus = R_from_quat(NUMPY, q + FD_STEP * q_dot)
    R_minus = R_from_quat(NUMPY, q - FD_STEP * q_dot)
    R_dot_fd = (R_plus - R_minus) / (2 * FD_STEP)
    R = R_from_quat(NUMPY, q)
    np.testing.assert_allclose(R_dot_fd, R @ skew(NUMPY, omega), atol=FD_TOL)


@PROPERTY
@given(unit_quat, omega_st)
def test_T_q_matches_quaternion_finite_difference(q: np.ndarray, omega: np.ndarray) -> None:
    """T_q omega equals the derivative of the exact rotation q(t) = q (x) [cos(|w| t/2), sin(|w| t/2) w/|w|].

    Reference: a body-frame rotation at constant omega composes on the right (q_dot = 1/2 q (x) [0, omega]).
    """
    n = np.linalg.norm(omega)
    if n < 1e-9:
        return

    def q_at(t: float) -> np.ndarray:
        dq = np.concatenate([[np.cos(n * t / 2)], np.sin(n * t / 2) * omega / n])
        return quat_mult(NUMPY, q, dq)

    fd = (q_at(FD_STEP) - q_at(-FD_STEP)) / (2 * FD_STEP)
    np.testing.assert_allclose(T_q(NUMPY, q) @ omega, fd, atol=FD_TOL)


@PROPERTY
@given(unit_quat)
def test_T_q_structure(q: np.ndarray) -> None:
    """For a unit q: q^T T_q = 0 (the rate is tangent to the unit sphere) and T_q^T T_q = I/4."""
    T = T_q(NUMPY, q)
    assert T.shape == (4, 3)
    np.testing.assert_allclose(q @ T, 0.0, atol=ROUNDING_TOL)
    np.testing.assert_allclose(T.T @ T, 0.25 * np.eye(3), atol=ROUNDING_TOL)


@PROPERTY
@given(angle, pitch, angle, omega_st)
def test_T_euler_matches_finite_difference(phi: float, theta: float, psi: float, omega: np.ndarray) -> None:
    """Theta_dot = T_Theta omega: Euler angles of R(t) = R(Theta) exp(S(omega) t), central difference."""
    R0 = _Rz(psi) @ _Ry(theta) @ _Rx(phi)
    plus = _euler_from_R(R0 @ _rodrigues(omega, FD_STEP))
    minus = _euler_from_R(R0 @ _rodrigues(omega, -FD_STEP))
    fd = _wrap(plus - minus) / (2 * FD_STEP)
    # 1/cos(theta) amplifies both the truncation and the rounding error near the pitch limit.
    scale = 1.0 / np.cos(theta) ** 2
    np.testing.assert_allclose(T_euler(NUMPY, phi, theta) @ omega, fd, atol=FD_TOL * scale)


@PROPERTY
@given(unit_quat)
def test_J_q_block_structure(q: np.ndarray) -> None:
    """J_q = blockdiag(R(q), T_q(q)) is 7 x 6 with zero off-diagonal blocks (spec 01, whole pose)."""
    J = J_q(NUMPY, q)
    assert J.shape == (7, 6)
    np.testing.assert_array_equal(J[0:3, 0:3], R_from_quat(NUMPY, q))
    np.testing.assert_array_equal(J[3:7, 3:6], T_q(NUMPY, q))
    np.testing.assert_array_equal(J[0:3, 3:6], 0.0)
    np.testing.assert_array_equal(J[3:7, 0:3], 0.0)


def _rk4_quat(q0: np.ndarray, omega: np.ndarray, gamma: float, dt: float, n: int) -> np.ndarray:
    out = [q0]
    q = q0
    for _ in range(n):
        k1 = quat_rate(NUMPY, q, omega, gamma)
        k2 = quat_rate(NUMPY, q + 0.5 * dt * k1, omega, gamma)
        k3 = quat_rate(NUMPY, q + 0.5 * dt * k2, omega, gamma)
        k4 = quat_rate(NUMPY, q + dt * k3, omega, gamma)
        q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(q)
    return np.array(out)


@settings(max_examples=8, deadline=None)
@given(
    unit_quat,
    st.floats(0.7, 1.3).filter(lambda s: abs(s - 1) > 0.05),
    st.floats(0.5, 5.0),
    st.sampled_from([0.0, 1.0]),
    omega_st,
)
def test_unit_norm_correction_pulls_back(
    q_unit: np.ndarray, scale: float, gamma: float, spin: float, omega: np.ndarray
) -> None:
    """The correction (gamma/2)(1 - q^T q) q drives |q| -> 1 exponentially (spec 01, unit-norm drift).

    With n = q^T q and q^T T_q = 0 for any q, n_dot = gamma (1 - n) n: the logistic law with solution
    n(t) = 1 / (1 + (1/n0 - 1) exp(-gamma t)), whether or not the body rotates; with omega = 0 the direction
    of q does not change.
    """
    dt, steps = 2e-3, 1000
    w = spin * omega
    q0 = scale * q_unit
    traj = _rk4_quat(q0, w, gamma, dt, steps)
    n = np.einsum("ij,ij->i", traj, traj)
    t = dt * np.arange(steps + 1)
    n_ref = 1.0 / (1.0 + (1.0 / scale**2 - 1.0) * np.exp(-gamma * t))
    np.testing.assert_allclose(n, n_ref, atol=NORM_LAW_TOL)
    assert np.all(np.diff(np.abs(n - 1.0)) < 0.0)  # pulled back monotonically, never overshooting
    if spin == 0.0:
        np.testing.assert_allclose(traj[-1] / np.linalg.norm(traj[-1]), q_unit, atol=ROUNDING_TOL * 10)


def test_no_correction_means_norm_is_kept_only_by_the_integrator() -> None:
    """With gamma = 0 the exact flow keeps |q| = 1 (q^T T_q = 0); a coarse explicit Euler step does not, and
    post-step renormalisation (quat_normalize) restores it without changing the rotation axis."""
    q = quat_from_euler(0.2, -0.4, 1.0)
    omega = np.array([2.0, -1.0, 0.5])
    for _ in range(50):
        q = q + 0.05 * quat_rate(NUMPY, q, omega, 0.0)
    assert np.linalg.norm(q) > 1.01  # explicit Euler grows the norm: (1 + |w|^2 dt^2 / 4)^(1/2) per step
    qn = quat_normalize(q)
    assert abs(np.linalg.norm(qn) - 1.0) < ROUNDING_TOL
    np.testing.assert_allclose(qn * np.linalg.norm(q), q, atol=ROUNDING_TOL)


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2])
def test_euler_at_gimbal_lock_still_represents_the_rotation(theta: float) -> None:
    """At pitch exactly +-90 deg the Euler triple is not unique (spec 01: singular), but any triple returned
    for output must still be *a* zyx triple of the same rotation: R_from_euler(euler_from_quat(q)) = R(q)."""
    q = quat_from_euler(0.3, theta, 0.2)
    phi, th, psi = euler_from_quat(NUMPY, q)
    np.testing.assert_allclose(R_from_euler(NUMPY, phi, th, psi), R_from_quat(NUMPY, q), atol=1e-6)
