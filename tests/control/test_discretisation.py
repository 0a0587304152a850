"""Order of convergence of the explicit Runge–Kutta steps (spec 05, "Discretisation")."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from murkit.control.discretisation import (
    EULER,
    HEUN3,
    MIDPOINT,
    RK4,
    ButcherTableau,
    discrete_step,
    euler_step,
    rk_step,
)

ORDER_TOL = 0.15
"""Allowed deviation of the observed order log2(e(h)/e(h/2)) from the classical order: the asymptotic ratio is
reached only as h -> 0, and at the step sizes used here the next error term shifts it by less than 0.1."""

T_END = 1.0
"""Integration interval, s."""


def _integrate(f, x0, u, h, tableau):
    x = np.array(x0, dtype=float)
    for _ in range(round(T_END / h)):
        x = rk_step(f, x, u, h, tableau)
    return x


def _oscillator(x, u):
    """Damped oscillator x'' + 0.4 x' + 4 x = u (u held constant)."""
    return np.array([x[1], u[0] - 4.0 * x[0] - 0.4 * x[1]])


def _oscillator_exact(x0, u, t):
    """Analytic solution of the damped oscillator with constant input (independent of the integrators)."""
    zeta_wn, wn2 = 0.2, 4.0
    wd = np.sqrt(wn2 - zeta_wn**2)
    xs = u[0] / wn2  # static deflection
    a = x0[0] - xs
    b = (x0[1] + zeta_wn * a) / wd
    e = np.exp(-zeta_wn * t)
    pos = xs + e * (a * np.cos(wd * t) + b * np.sin(wd * t))
    vel = e * (
        -zeta_wn * (a * np.cos(wd * t) + b * np.sin(wd * t))
        + (-a * wd * np.sin(wd * t) + b * wd * np.cos(wd * t))
    )
    return np.array([pos, vel])


def _riccati(x, u):
    """Nonlinear scalar ODE x' = x^2 (u unused); exact x(t) = x0 / (1 - x0 t)."""
    return x * x


@pytest.mark.parametrize("tableau", [EULER, MIDPOINT, HEUN3, RK4], ids=lambda t: t.name)
def test_order_on_linear_oscillator(tableau: ButcherTableau) -> None:
    """Halving h divides the global error by 2^p (p = the tableau's order), against the analytic solution."""
    x0, u = np.array([1.0, 0.0]), np.array([0.8])
    exact = _oscillator_exact(x0, u, T_END)
    hs = [0.05, 0.025] if tableau.order < 4 else [0.1, 0.05]
    errs = [np.linalg.norm(_integrate(_oscillator, x0, u, h, tableau) - exact) for h in hs]
    observed = np.log2(errs[0] / errs[1])
    assert abs(observed - tableau.order) < ORDER_TOL, (tableau.name, observed)


@pytest.mark.parametrize("tableau", [EULER, MIDPOINT, HEUN3, RK4], ids=lambda t: t.name)
def test_order_on_nonlinear_ode(tableau: ButcherTableau) -> None:
    """Same order on the nonlinear x' = x^2 (exact solution x0 / (1 - x0 t))."""
    x0 = np.array([0.5])
    exact = x0 / (1.0 - x0 * T_END)
    hs = [0.05, 0.025]
    errs = [abs(_integrate(_riccati, x0, None, h, tableau) - exact)[0] for h in hs]
    observed = np.log2(errs[0] / errs[1])
    assert abs(observed - tableau.order) < ORDER_TOL, (tableau.name, observed)


def test_euler_step_is_the_one_stage_tableau() -> None:
    """``euler_step`` equals the one-stage tableau and the textbook formula x + h f(x, u)."""
    x, u, h = np.array([1.0, -0.5]), np.array([0.3]), 0.1
    expected = x + h * _oscillator(x, u)
    np.testing.assert_allclose(euler_step(_oscillator, x, u, h), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rk_step(_oscillator, x, u, h, EULER), expected, rtol=0, atol=1e-15)


def test_same_step_in_casadi_and_numpy() -> None:
    """One definition, two backends: the CasADi graph of an RK4 step evaluates to the NumPy step

    (round-off).
    """
    F = discrete_step(lambda x, u: ca.vertcat(x[1], u[0] - 4.0 * x[0] - 0.4 * x[1]), 0.05, RK4, substeps=2)
    xs, us = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    fun = ca.Function("F", [xs, us], [F(xs, us)])
    x, u = np.array([0.7, -0.2]), np.array([1.3])
    ref = discrete_step(_oscillator, 0.05, RK4, substeps=2)(x, u)
    np.testing.assert_allclose(np.asarray(fun(x, u)).ravel(), ref, rtol=0, atol=1e-14)


def test_inconsistent_tableau_refused() -> None:
    """Weights that do not sum to one, or an implicit (upper-triangular) A, are refused."""
    with pytest.raises(ValueError):
        ButcherTableau(name="bad", c=(0.0, 0.5), A=((0.0, 0.0), (0.5, 0.0)), b=(0.5, 0.6), order=2)
    with pytest.raises(ValueError):
        ButcherTableau(name="implicit", c=(0.5,), A=((0.5,),), b=(1.0,), order=2)
