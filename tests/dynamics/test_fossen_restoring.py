"""Restoring forces of gravity and buoyancy (spec 01, kinetics: g(eta) = -[R^T(f_g + f_b); r_b x R^T f_b]):
equilibria, hand-computed cases, the small-angle BG_z form, pendulum period, terminal sinking speed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from murkit.backend import NUMPY
from murkit.dynamics.fossen import (
    kinetic_energy,
    module_rhs,
    restoring_energy,
    restoring_force,
    terms_from_params,
)
from murkit.kinematics.rotations import R_from_euler, euler_from_quat, quat_from_euler
from murkit.params.vehicle import Environment

ENV = Environment()
#: A handful of roundings of products of size W |r_b| or W.
ROUNDING_TOL = 1e-12
#: Period of a pendulum with amplitude a is T0 (1 + a^2/16 + ...): 2.5e-5 at a = 0.02 rad (observed: exactly
#: that); RK4 with 400 steps per period adds < 1e-9. 1e-4 relative catches a 0.02 % error in inertia or BG.
PERIOD_REL_TOL = 1e-4
#: Terminal speed after ~15 time constants: residual e^-15 ~ 3e-7 of the initial gap.
TERMINAL_REL_TOL = 1e-5
#: RK4 at dt = 2e-3 s on a tumbling module (rates ~2 /s): energy error relative to the largest kinetic energy
#: measured 3e-10 over the 2 s run; 1e-8 keeps margin and catches any O(1) sign or lever-arm error.
ENERGY_TOL = 1e-8
#: Small-angle linearisation g ~ W BG [phi, theta]: the neglected terms are of relative size angle^2 / 2.
SMALL_ANGLE = 0.05


def _state(phi: float = 0.0, theta: float = 0.0, psi: float = 0.0) -> np.ndarray:
    x = np.zeros(13)
    x[3:7] = quat_from_euler(phi, theta, psi)
    return x


@settings(max_examples=40, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(0.001, 0.3))
def test_upright_is_equilibrium_for_neutral_vehicle_with_cob_above(psi: float, bg: float) -> None:
    """Neutrally buoyant (B = W), CoB above the CoM (r_b = [0, 0, -BG]): g = 0 upright at any heading, so a
    module at rest stays at rest (x_dot = 0)."""
    terms = terms_from_params(_p2_neutral(bg), ENV)
    R = R_from_euler(NUMPY, 0.0, 0.0, psi)
    np.testing.assert_allclose(restoring_force(NUMPY, R, terms.W, terms.B, terms.r_b), 0.0, atol=ROUNDING_TOL)
    np.testing.assert_allclose(module_rhs(NUMPY, _state(psi=psi), np.zeros(6), terms), 0.0, atol=ROUNDING_TOL)


def _p2_neutral(bg: float, **changes: Any) -> Any:
    from murkit.params.vehicle import ModuleParams

    values: dict[str, Any] = {
        "mass": 14.3,
        "inertia": [0.13, 0.16, 0.02],
        "added_mass": [6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453],
        "r_b": [0.0, 0.0, -bg],
    }
    values.update(changes)
    return ModuleParams(**values)


def test_restoring_hand_computed_cob_forward() -> None:
    """CoB 0.1 m ahead of the CoM, upright, B = W = 100 N: buoyancy lifts the nose, g = [0,0,0, 0,-10,0], so
    the pitch acceleration (tau - g) is nose-up (positive pitch, SNAME)."""
    g = restoring_force(NUMPY, np.eye(3), 100.0, 100.0, np.array([0.1, 0.0, 0.0]))
    np.testing.assert_allclose(g, [0, 0, 0, 0, -10.0, 0], atol=ROUNDING_TOL)


def test_restoring_hand_computed_heavy_on_its_side() -> None:
    """Heavy (W = 120 N, B = 100 N) rolled +90 deg, so body y points down and body z points West: the net 20 N
    weight acts along +y_b (g_Y = -20); the CoB 0.1 m above the CoM now sits 0.1 m East of it, and buoyancy
    there gives the righting moment -B * 0.1 = -10 N m about x_b, i.e. g_K = +10 (hand-computed)."""
    R = R_from_euler(NUMPY, np.pi / 2, 0.0, 0.0)
    g = restoring_force(NUMPY, R, 120.0, 100.0, np.array([0.0, 0.0, -0.1]))
    np.testing.assert_allclose(g, [0, -20.0, 0, 10.0, 0, 0], atol=ROUNDING_TOL)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-SMALL_ANGLE, SMALL_ANGLE),
    st.floats(-SMALL_ANGLE, SMALL_ANGLE),
    st.floats(-np.pi, np.pi),
    st.floats(0.001, 0.3),
)
def test_small_angle_bgz_form_agrees_with_vector_form(
    phi: float, theta: float, psi: float, bg: float
) -> None:
    """The BG_z form g = [0,0,0, BG W cos(theta) sin(phi), BG W sin(theta), 0] of spec 01 agrees with the full
    vector form at small angles (W = B, CoB straight above the CoM; for that geometry the two coincide,
    Fossen 2011 eq. 4.8 with x_b = y_b = 0), and both reduce to the linear stiffness W BG [phi, theta]."""
    W = 140.0
    R = R_from_euler(NUMPY, phi, theta, psi)
    g = restoring_force(NUMPY, R, W, W, np.array([0.0, 0.0, -bg]))
    g_bg = np.array([0, 0, 0, bg * W * np.cos(theta) * np.sin(phi), bg * W * np.sin(theta), 0])
    np.testing.assert_allclose(g, g_bg, atol=ROUNDING_TOL * W)
    linear = np.array([0, 0, 0, W * bg * phi, W * bg * theta, 0])
    np.testing.assert_allclose(g, linear, atol=W * bg * SMALL_ANGLE**3)


@pytest.mark.parametrize(("axis", "inertia_index"), [("roll", 3), ("pitch", 4)])
def test_small_angle_period(axis: str, inertia_index: int, integrate: Any) -> None:
    """Undamped small roll (pitch) of a neutrally buoyant module with CoB BG above the CoM oscillates with
    period 2 pi sqrt((I_xx + K_pdot) / (W BG)) (resp. I_yy + M_qdot): the pendulum law of spec 01 / issue 2.

    Measured from the upward zero crossings of the Euler angle along an RK4 trajectory.
    """
    bg = 0.0114
    params = _p2_neutral(bg)
    terms = terms_from_params(params, ENV)
    W = params.weight(ENV)
    period = 2 * np.pi * np.sqrt(params.M[inertia_index, inertia_index] / (W * bg))
    dt = period / 400
    amplitude = 0.02
    x0 = _state(phi=amplitude) if axis == "roll" else _state(theta=amplitude)
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, dt, 4 * 400 + 50)
    angle = np.array([euler_from_quat(NUMPY, x[3:7])[inertia_index - 3] for x in traj])
    t = dt * np.arange(angle.size)
    i = np.nonzero((angle[:-1] < 0) & (angle[1:] >= 0))[0]
    crossings = t[i] - angle[i] * dt / (angle[i + 1] - angle[i])
    assert crossings.size >= 3
    measured = np.mean(np.diff(crossings))
    assert abs(measured / period - 1.0) < PERIOD_REL_TOL
    # the oscillation stays in its plane (no coupling into the other tilt axis)
    other = np.array([euler_from_quat(NUMPY, x[3:7])[4 - inertia_index] for x in traj])
    assert np.abs(other).max() < 1e-9


@pytest.mark.parametrize("volume_ratio", [0.95, 1.05])
def test_terminal_heave_speed_balances_net_weight(volume_ratio: float, integrate: Any) -> None:
    """A heavy module (V < m / rho) sinks, a light one rises, at the speed where heave drag balances W - B:
    the root of Z_|w|w |w| w + Z_w w = W - B with the sign of W - B (spec 01 damping and restoring)."""
    mass = 14.3
    params = _p2_neutral(
        0.0114,
        linear_damping=[0.61, 3.0, 1.9, 0.05, 0.0353, 0.0764],
        quadratic_damping=[3.8, 18.9, 12.1, 0.0082, 0.05, 0.108],
        volume=volume_ratio * mass / ENV.rho,
    )
    terms = terms_from_params(params, ENV)
    net = params.weight(ENV) - params.buoyancy(ENV)
    zl, zq = 1.9, 12.1
    w_ref = np.sign(net) * (-zl + np.sqrt(zl**2 + 4 * zq * abs(net))) / (2 * zq)
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), _state(), 0.02, 1000)
    w_end = traj[-1, 9]
    assert abs(w_end / w_ref - 1.0) < TERMINAL_REL_TOL
    assert np.sign(traj[-1, 2]) == np.sign(net)  # z down: a heavy module goes deeper
    # the terminal state is an exact equilibrium of the velocity dynamics
    x_eq = _state()
    x_eq[9] = w_ref
    np.testing.assert_allclose(module_rhs(NUMPY, x_eq, np.zeros(6), terms)[7:], 0.0, atol=1e-12)


def test_total_energy_conserved_with_restoring(integrate: Any) -> None:
    """Undamped, unforced, 3 % heavy module with an off-axis CoB, tumbling: kinetic plus restoring potential
    1/2 nu^T M nu - W z + B z_CoB is a constant of motion (g is the gradient of that potential: the power of
    -g equals minus its rate). Checks the sign and lever arm of every restoring term at large angles."""
    params = _p2_neutral(0.0, r_b=[0.02, -0.015, -0.03], volume=0.97 * 14.3 / ENV.rho)
    terms = terms_from_params(params, ENV)
    x0 = _state(phi=1.0, theta=-0.6, psi=0.3)
    x0[7:13] = [0.2, -0.1, 0.05, 1.5, -1.0, 0.8]
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, 2e-3, 1000)
    H = np.array([kinetic_energy(params.M, x[7:13]) + restoring_energy(x[3:7], x[0:3], terms) for x in traj])
    kinetic = np.array([kinetic_energy(params.M, x[7:13]) for x in traj])
    assert np.ptp(kinetic) > 0.1 * kinetic[0]  # energy really flows between kinetic and potential
    np.testing.assert_allclose(H, H[0], atol=ENERGY_TOL * kinetic.max())
