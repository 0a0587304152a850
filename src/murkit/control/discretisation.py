"""Discretisation of ``x_dot = f_c(x, u)`` with ``u`` held over a step (spec 05, "Discretisation").

Explicit Euler and general explicit s-stage Runge–Kutta methods from a Butcher tableau ``(c, A, b)``:

``k_i = f_c(x + h Σ_{j<i} A_ij k_j, u)``, ``x_{k+1} = x_k + h Σ_i b_i k_i``.

The step functions only add and scale the values ``f_c`` returns, so they work unchanged on NumPy
arrays and on CasADi expressions: the same step builds the simulator's plant and the MPC's prediction model.
"""

from __future__ import annotations

from collections.abc import Callable

from murkit.backend import Array
from murkit.sim.integrators import (
    EULER,
    HEUN3,
    MIDPOINT,
    RK4,
    TABLEAUX,
    ButcherTableau,
    runge_kutta,
)

ContinuousRhs = Callable[[Array, Array], Array]
"""``f_c(x, u) -> x_dot``: a continuous-time right-hand side in either backend."""


def euler_step(f: ContinuousRhs, x: Array, u: Array, h: float) -> Array:
    """One explicit Euler step ``x + h f_c(x, u)`` (spec 05, "Discretisation").

    Parameters
    ----------
    f : ``f_c(x, u) -> x_dot``
    x : (n,) state at the start of the step
    u : (m,) input held over the step
    h : float
        Step length, s.

    Returns
    -------
    (n,) state after the step.
    """
    return x + h * f(x, u)


def rk_step(f: ContinuousRhs, x: Array, u: Array, h: float, tableau: ButcherTableau = RK4) -> Array:
    """One explicit Runge–Kutta step from a Butcher tableau with ``u`` held (spec 05, "Discretisation").

    The autonomous form of :func:`murkit.sim.integrators.runge_kutta` (the one implementation).

    Parameters
    ----------
    f : ``f_c(x, u) -> x_dot``
    x : (n,) state at the start of the step
    u : (m,) input held over the step
    h : float
        Step length, s.
    tableau : ButcherTableau
        The method (RK4 by default).

    Returns
    -------
    (n,) state after the step.
    """
    return runge_kutta(lambda _t, xi: f(xi, u), 0.0, x, h, tableau)


def discrete_step(
    f: ContinuousRhs, h: float, tableau: ButcherTableau = RK4, substeps: int = 1
) -> Callable[[Array, Array], Array]:
    """``x_{k+1} = F(x_k, u_k)``: ``substeps`` Runge–Kutta steps of length ``h / substeps`` with ``u`` held.

    Parameters
    ----------
    f : ``f_c(x, u) -> x_dot``
    h : float
        Sample time, s.
    tableau : ButcherTableau
        The method.
    substeps : int
        Number of equal sub-steps per sample (>= 1).

    Returns
    -------
    callable ``F(x, u) -> x_next`` in the backend of its arguments.
    """
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    hs = h / substeps

    def step(x: Array, u: Array) -> Array:
        for _ in range(substeps):
            x = rk_step(f, x, u, hs, tableau)
        return x

    return step


__all__ = [
    "EULER",
    "HEUN3",
    "MIDPOINT",
    "RK4",
    "TABLEAUX",
    "ButcherTableau",
    "discrete_step",
    "euler_step",
    "rk_step",
]
