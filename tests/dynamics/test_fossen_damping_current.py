"""Damping and ocean current (spec 01, kinetics; issue 2): terminal surge speed, damping on the velocity
relative to the water, Galilean invariance under a constant current, drift with the current."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from murkit.backend import NUMPY
from murkit.dynamics.fossen import damping_force, module_rhs, nu_dot_unconstrained, terms_from_params
from murkit.kinematics.rotations import R_from_quat, quat_from_euler
from murkit.params.vehicle import Environment, ModuleParams

#: Rounding of sums of products of size |D| |nu|^2 ~ 1e2.
ROUNDING_TOL = 1e-12
#: Terminal speed after ~18 linearised time constants (e^-18 ~ 2e-8 of the initial gap) with RK4.
TERMINAL_REL_TOL = 1e-6
#: Two RK4 runs (dt = 0.01 s, 2 s) of the same motion seen from two frames: each is accurate to ~1e-10.
GALILEAN_TOL = 1e-8
#: Relative velocity after 60 s of linear decay at 0.22 /s from 0.4 m/s: ~1e-6 m/s.
DRIFT_TOL = 1e-5

finite = {"allow_nan": False, "allow_infinity": False}


def _state(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    return np.concatenate([np.zeros(3), q, nu])


def test_damping_hand_computed() -> None:
    """D(nu) nu = D_L nu + D_Q |nu| o nu, entry by entry (spec 01), with positive magnitudes."""
    D_L = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    D_Q = np.array([10.0, 20.0, 30.0, 1.0, 2.0, 3.0])
    nu = np.array([0.5, -1.0, 2.0, -0.5, 0.0, 1.5])
    expected = [0.5 + 10 * 0.25, -2.0 - 20.0, 6.0 + 120.0, -0.05 - 0.25, 0.0, 0.45 + 6.75]
    np.testing.assert_allclose(damping_force(NUMPY, D_L, D_Q, nu), expected, atol=ROUNDING_TOL)


@pytest.mark.parametrize("thrust", [10.0, -4.0])
def test_surge_terminal_speed(thrust: float, integrate: Any, p2: Any) -> None:
    """Constant surge thrust X from rest reaches u with X_|u|u |u| u + X_u u = X: the positive root of
    X_|u|u u^2 + X_u u = |X| with the sign of X (issue 2). P2 numbers: X_u = 0.61, X_|u|u = 3.8."""
    terms = terms_from_params(p2(), Environment())
    tau = np.array([thrust, 0, 0, 0, 0, 0])
    xl, xq = 0.61, 3.8
    u_ref = np.sign(thrust) * (-xl + np.sqrt(xl**2 + 4 * xq * abs(thrust))) / (2 * xq)
    x0 = _state(np.array([1.0, 0, 0, 0]), np.zeros(6))
    traj = integrate(lambda x: module_rhs(NUMPY, x, tau, terms), x0, 0.05, 1000)
    assert abs(traj[-1, 7] / u_ref - 1.0) < TERMINAL_REL_TOL
    np.testing.assert_allclose(traj[-1, 8:13], 0.0, atol=ROUNDING_TOL)  # pure surge: nothing else moves
    x_eq = _state(np.array([1.0, 0, 0, 0]), np.array([u_ref, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(module_rhs(NUMPY, x_eq, tau, terms)[7:], 0.0, atol=ROUNDING_TOL)


def _galilean_case(p2: Any) -> tuple[ModuleParams, np.ndarray, np.ndarray]:
    params = p2()
    x0 = _state(quat_from_euler(0.2, -0.1, 0.8), np.array([0.4, -0.2, 0.1, 0.3, -0.2, 0.5]))
    v_c_n = np.array([0.3, -0.25, 0.05])
    return params, x0, v_c_n


def test_current_is_a_galilean_frame_change(integrate: Any, p2: Any) -> None:
    """A neutrally buoyant module in a constant, uniform current moves exactly like the same module in still
    water seen from a frame drifting with the water (Fossen 2011, section 8.3): with nu_r = nu - [R^T v_c; 0],
    p_A(t) = p_B(t) + v_c t, q_A = q_B, nu_A = nu_B + [R_A^T v_c; 0]. Uses P2 (unequal added mass, so the
    Munk moment of the relative flow matters) and a tumbling initial state."""
    params, x0_a, v_c_n = _galilean_case(p2)
    terms_a = terms_from_params(params, Environment(current_n=v_c_n))
    terms_b = terms_from_params(params, Environment())
    x0_b = x0_a.copy()
    x0_b[7:10] -= R_from_quat(NUMPY, x0_a[3:7]).T @ v_c_n
    tau = np.array([1.0, 0.5, -0.3, 0.02, 0.01, -0.03])
    dt, steps = 0.01, 200
    traj_a = integrate(lambda x: module_rhs(NUMPY, x, tau, terms_a), x0_a, dt, steps)
    traj_b = integrate(lambda x: module_rhs(NUMPY, x, tau, terms_b), x0_b, dt, steps)
    t = dt * np.arange(steps + 1)
    np.testing.assert_allclose(traj_a[:, 0:3], traj_b[:, 0:3] + t[:, None] * v_c_n, atol=GALILEAN_TOL)
    np.testing.assert_allclose(traj_a[:, 3:7], traj_b[:, 3:7], atol=GALILEAN_TOL)
    v_c_b = np.array([R_from_quat(NUMPY, x[3:7]).T @ v_c_n for x in traj_a])
    np.testing.assert_allclose(traj_a[:, 7:10], traj_b[:, 7:10] + v_c_b, atol=GALILEAN_TOL)
    np.testing.assert_allclose(traj_a[:, 10:13], traj_b[:, 10:13], atol=GALILEAN_TOL)


@settings(max_examples=50, deadline=None)
@given(
    arrays(np.float64, 3, elements=st.floats(-np.pi, np.pi, **finite)),
    arrays(np.float64, 3, elements=st.floats(-1.0, 1.0, **finite)),
    arrays(np.float64, 6, elements=st.floats(-2.0, 2.0, **finite)),
)
def test_damping_acts_on_relative_velocity_only(euler: np.ndarray, v_c_n: np.ndarray, nu: np.ndarray) -> None:
    """Without rotation, the acceleration in a current v_c equals the still-water acceleration at the relative
    velocity nu - [R^T v_c; 0] (damping and added-mass terms see only the relative flow, spec 01); a module
    moving with the water (nu_r = 0, upright-neutral) feels no force."""
    params = ModuleParams(
        mass=14.3,
        inertia=[0.13, 0.16, 0.02],
        added_mass=[6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453],
        linear_damping=[0.61, 3.0, 1.9, 0.05, 0.0353, 0.0764],
        quadratic_damping=[3.8, 18.9, 12.1, 0.0082, 0.05, 0.108],
    )
    q = quat_from_euler(*euler)
    nu = nu.copy()
    nu[3:6] = 0.0
    tau = np.array([0.3, -0.2, 0.1, 0.0, 0.01, -0.02])
    v_c_b = R_from_quat(NUMPY, q).T @ v_c_n
    with_current = terms_from_params(params, Environment(current_n=v_c_n))
    still = terms_from_params(params, Environment())
    nu_r = nu - np.concatenate([v_c_b, np.zeros(3)])
    np.testing.assert_allclose(
        nu_dot_unconstrained(NUMPY, q, nu, tau, with_current),
        nu_dot_unconstrained(NUMPY, q, nu_r, tau, still),
        atol=ROUNDING_TOL * 100,
    )
    at_rest_in_water = np.concatenate([v_c_b, np.zeros(3)])
    np.testing.assert_allclose(
        nu_dot_unconstrained(NUMPY, q, at_rest_in_water, np.zeros(6), with_current), 0.0, atol=ROUNDING_TOL
    )


def test_unpowered_module_drifts_with_current(integrate: Any) -> None:
    """A neutrally buoyant, unpowered module released at rest in a constant current is dragged until it moves
    with the water: p_dot -> v_c and nu_r -> 0 (spec 01 current; isotropic translational added mass, so no
    Munk moment turns it)."""
    params = ModuleParams(
        mass=20.0,
        inertia=[0.5, 0.5, 0.5],
        added_mass=[2.5, 2.5, 2.5, 0.05, 0.05, 0.05],
        linear_damping=[5.0, 5.0, 5.0, 0.5, 0.5, 0.5],
        quadratic_damping=[3.8, 3.8, 3.8, 0.01, 0.01, 0.01],
        r_b=[0.0, 0.0, -0.02],
    )
    v_c_n = np.array([0.3, -0.25, 0.05])
    terms = terms_from_params(params, Environment(current_n=v_c_n))
    x0 = _state(quat_from_euler(0.0, 0.0, 0.7), np.zeros(6))
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, 0.05, 1200)
    x_end = traj[-1]
    R = R_from_quat(NUMPY, x_end[3:7])
    np.testing.assert_allclose(R @ x_end[7:10], v_c_n, atol=DRIFT_TOL)
    np.testing.assert_allclose(module_rhs(NUMPY, x_end, np.zeros(6), terms)[0:3], v_c_n, atol=DRIFT_TOL)
    np.testing.assert_allclose(x_end[10:13], 0.0, atol=DRIFT_TOL)
    speed_rel = np.linalg.norm(
        traj[:, 7:10] - np.array([R_from_quat(NUMPY, x[3:7]).T @ v_c_n for x in traj]), axis=1
    )
    assert np.all(np.diff(speed_rel) <= ROUNDING_TOL)  # the relative speed only decays
