"""Discretisation of ``x_dot = f_c(x, u)`` with ``u`` held over a step (spec 05, "Discretisation").

Explicit Euler and general explicit s-stage Runge–Kutta methods from a Butcher tableau ``(c, A, b)``:

``k_i = f_c(x + h Σ_{j<i} A_ij k_j, u)``, ``x_{k+1} = x_k + h Σ_i b_i k_i``.

The step functions only add and scale the values ``f_c`` returns, so they work unchanged on NumPy
arrays and on CasADi expressions: the same step builds the simulator's plant and the MPC's prediction model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.backend import Array

ContinuousRhs = Callable[[Array, Array], Array]
"""``f_c(x, u) -> x_dot``: a continuous-time right-hand side in either backend."""

_TABLEAU_TOL = 1e-12
"""Tolerance of the consistency checks of a tableau (exact rationals in floating point)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ButcherTableau:
    """An explicit Runge–Kutta method (spec 05, "Discretisation").

    Parameters
    ----------
    name : str
        Short name used in files and messages.
    c : (s,) nodes, ``c_i = Σ_j A_ij`` (row-sum condition).
    A : (s, s) strictly lower-triangular coefficient matrix (explicit method).
    b : (s,) weights, ``Σ b_i = 1`` (consistency).
    order : int
        Classical order of accuracy, for reference and tests.
    """

    name: str
    c: tuple[float, ...]
    A: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    order: int

    def __post_init__(self) -> None:
        s = len(self.b)
        A = np.asarray(self.A, dtype=float)
        if s == 0 or len(self.c) != s or A.shape != (s, s):
            raise ValueError(f"tableau {self.name!r}: c, A, b must have s, s x s and s entries")
        if np.any(np.triu(A) != 0.0):
            raise ValueError(f"tableau {self.name!r}: A must be strictly lower triangular (explicit method)")
        if abs(sum(self.b) - 1.0) > _TABLEAU_TOL:
            raise ValueError(f"tableau {self.name!r}: weights b must sum to 1")
        if np.max(np.abs(A.sum(axis=1) - np.asarray(self.c))) > _TABLEAU_TOL:
            raise ValueError(f"tableau {self.name!r}: nodes c must equal the row sums of A")

    @property
    def stages(self) -> int:
        """Number of stages s."""
        return len(self.b)


EULER = ButcherTableau(name="euler", c=(0.0,), A=((0.0,),), b=(1.0,), order=1)
"""Explicit Euler, ``x_{k+1} = x_k + h f_c(x_k, u_k)``."""

MIDPOINT = ButcherTableau(name="midpoint", c=(0.0, 0.5), A=((0.0, 0.0), (0.5, 0.0)), b=(0.0, 1.0), order=2)
"""Explicit midpoint rule (order 2)."""

HEUN3 = ButcherTableau(
    name="heun3",
    c=(0.0, 1.0 / 3.0, 2.0 / 3.0),
    A=((0.0, 0.0, 0.0), (1.0 / 3.0, 0.0, 0.0), (0.0, 2.0 / 3.0, 0.0)),
    b=(0.25, 0.0, 0.75),
    order=3,
)
"""Heun's third-order method."""

RK4 = ButcherTableau(
    name="rk4",
    c=(0.0, 0.5, 0.5, 1.0),
    A=((0.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0), (0.0, 0.5, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    order=4,
)
"""The classical fourth-order Runge–Kutta method (the default, spec 05)."""

TABLEAUX: dict[str, ButcherTableau] = {t.name: t for t in (EULER, MIDPOINT, HEUN3, RK4)}
"""Shipped tableaux by name (the names scenario files use)."""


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
    """One explicit Runge–Kutta step from a Butcher tableau (spec 05, "Discretisation").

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
    k: list[Any] = []
    for i in range(tableau.stages):
        xi = x
        for j in range(i):
            a = tableau.A[i][j]
            if a != 0.0:
                xi = xi + (h * a) * k[j]
        k.append(f(xi, u))
    out = x
    for bi, ki in zip(tableau.b, k, strict=True):
        if bi != 0.0:
            out = out + (h * bi) * ki
    return out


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
