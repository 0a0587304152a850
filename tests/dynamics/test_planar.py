"""Planar 3-DOF reduction (spec 01, "Planar reduction"): eta_dot = R_z(psi) nu, M nu_dot + D nu = u, checked
against the closed-form first-order responses and the rotation of the velocity into {n}."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from murkit.backend import NUMPY
from murkit.dynamics.planar import planar_rhs

#: Spec 06, table P7: M_i = diag(10, 10, 1), D_i = diag(30, 30, 1).
M_P7 = np.array([10.0, 10.0, 1.0])
D_P7 = np.array([30.0, 30.0, 1.0])
#: RK4 with dt = 0.01 s on rates D/M <= 3 /s: local error (3 dt)^5 / 120 ~ 2e-10, global ~ 1e-9.
RK4_TOL = 1e-8
ROUNDING_TOL = 1e-12
finite = {"allow_nan": False, "allow_infinity": False}


@pytest.mark.parametrize(("dof", "force"), [(0, 4.0), (1, -2.5), (2, 1.2)])
def test_constant_input_first_order_response(dof: int, force: float, integrate: Any) -> None:
    """Constant input in one DOF from rest: nu_k(t) = (F / D_k)(1 - exp(-D_k t / M_k)); terminal u = X / D_u,
    r = N / D_r (closed form of M nu_dot + D nu = u)."""
    u = np.zeros(3)
    u[dof] = force
    dt, steps = 0.01, 1000
    traj = integrate(lambda x: planar_rhs(NUMPY, x, u, M_P7, D_P7), np.zeros(6), dt, steps)
    t = dt * np.arange(steps + 1)
    ref = force / D_P7[dof] * (1.0 - np.exp(-D_P7[dof] * t / M_P7[dof]))
    np.testing.assert_allclose(traj[:, 3 + dof], ref, atol=RK4_TOL)
    others = [k for k in range(3) if k != dof]
    np.testing.assert_allclose(traj[:, [3 + k for k in others]], 0.0, atol=ROUNDING_TOL)
    assert abs(traj[-1, 3 + dof] - force / D_P7[dof]) < abs(force / D_P7[dof]) * 1e-3


def test_straight_line_at_heading_goes_along_heading(integrate: Any) -> None:
    """Heading psi = pi/2 (East), surge only: the position moves East only, by the integral of the closed-form
    surge speed, (X/D)(t - (M/D)(1 - exp(-D t / M)))."""
    X = 3.0
    x0 = np.array([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])
    dt, steps = 0.01, 300
    traj = integrate(lambda x: planar_rhs(NUMPY, x, np.array([X, 0.0, 0.0]), M_P7, D_P7), x0, dt, steps)
    t = dt * steps
    tau_c = M_P7[0] / D_P7[0]
    east = X / D_P7[0] * (t - tau_c * (1.0 - np.exp(-t / tau_c)))
    np.testing.assert_allclose(traj[-1, 0:3], [0.0, east, np.pi / 2], atol=RK4_TOL)


@settings(max_examples=60, deadline=None)
@given(st.floats(-np.pi, np.pi, **finite), arrays(np.float64, 3, elements=st.floats(-2.0, 2.0, **finite)))
def test_eta_dot_rotates_with_heading(psi: float, nu: np.ndarray) -> None:
    """[N_dot, E_dot] = R_z(psi) [u, v] and psi_dot = r: the {n} speed equals the body speed and its course is
    psi + atan2(v, u) (hand rotation)."""
    x = np.concatenate([[1.0, -2.0, psi], nu])
    eta_dot = planar_rhs(NUMPY, x, np.zeros(3), M_P7, D_P7)[0:3]
    c, s = np.cos(psi), np.sin(psi)
    np.testing.assert_allclose(
        eta_dot, [c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]], atol=ROUNDING_TOL
    )
    assert abs(np.hypot(eta_dot[0], eta_dot[1]) - np.hypot(nu[0], nu[1])) < ROUNDING_TOL * 10


def test_heading_quarter_turns_hand_computed() -> None:
    """psi = 0 maps surge to North, psi = pi/2 to East, psi = pi to South; sway at psi = 0 goes East."""
    for psi, nu, expected in [
        (0.0, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        (np.pi / 2, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        (np.pi, [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        (0.0, [0.0, 1.0, 0.5], [0.0, 1.0, 0.5]),
    ]:
        x = np.concatenate([[0.0, 0.0, psi], nu])
        np.testing.assert_allclose(planar_rhs(NUMPY, x, np.zeros(3), M_P7, D_P7)[0:3], expected, atol=1e-15)
