"""Integrators: integration only, no physics (spec 02, "Simulator loop"; spec 05, "Discretisation").

:func:`runge_kutta` is the one explicit Runge–Kutta step (a Butcher tableau; NumPy or CasADi), :func:`rk4_step`
the simulator's default fixed-step method; ``integrate_adaptive`` wraps SciPy's embedded Runge–Kutta pairs as
the adaptive reference with ``rtol``/``atol``. :func:`renormalise_quaternions` is the post-step projection of
the integrated attitudes back onto the unit sphere, written once for both engines.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.backend import Array, Ops
from murkit.errors import SolverError

Rhs = Callable[[float, Any], Any]
"""``rhs(t, x) -> x_dot`` in either backend."""
INTEGRATORS = ("rk4", "adaptive")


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


def runge_kutta(rhs: Rhs, t: float, x: Array, h: float, tableau: ButcherTableau) -> Array:
    """One explicit Runge–Kutta step of ``x_dot = rhs(t, x)`` from a Butcher tableau ``(c, A, b)``.

    ``k_i = rhs(t + c_i h, x + h sum_{j<i} A_ij k_j)``, ``x_next = x + h sum_i b_i k_i`` (spec 05,
    "Discretisation"). The step only adds and scales what ``rhs`` returns, so the same code integrates NumPy
    arrays and builds CasADi graphs: this is the one Runge–Kutta implementation of murkit (the simulator's
    NumPy reference, its compiled step and the MPC's prediction model all call it).

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> x_dot``, same shape as ``x``.
    t : float
        Time at the start of the step, s.
    x : (n,) array or CasADi vector
        State at ``t``.
    h : float
        Step size, s.
    tableau : ButcherTableau
        The method.

    Returns
    -------
    State at ``t + h`` (a new array; ``x`` is not modified).
    """
    k: list[Any] = []
    for i in range(tableau.stages):
        xi = x
        for j in range(i):
            a = tableau.A[i][j]
            if a != 0.0:
                xi = xi + (h * a) * k[j]
        k.append(rhs(t + tableau.c[i] * h, xi))
    out = x
    for bi, ki in zip(tableau.b, k, strict=True):
        if bi != 0.0:
            out = out + (h * bi) * ki
    return out


def rk4_step(rhs: Rhs, t: float, x: Array, h: float) -> Array:
    """One classical Runge–Kutta step of size ``h`` for ``x_dot = rhs(t, x)`` (order 4; :data:`RK4`).

    The default fixed-step method of spec 02, "Simulator loop" (step 3); NumPy arrays or CasADi graphs.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> x_dot``, same shape as ``x``; evaluated four times.
    t : float
        Time at the start of the step, s.
    x : (n,) array
        State at ``t`` (any flat state, e.g. the stacked morphology state, 13 entries per module).
    h : float
        Step size, s.

    Returns
    -------
    (n,) array
        State at ``t + h`` (a new array; ``x`` is not modified).
    """
    return runge_kutta(rhs, t, x, h, RK4)


def integrate_adaptive(
    rhs: Rhs,
    t0: float,
    x0: np.ndarray,
    t_out: np.ndarray,
    *,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    method: str = "DOP853",
    max_step: float = np.inf,
) -> tuple[np.ndarray, int]:
    """Integrate from ``t0`` to ``t_out[-1]`` with an adaptive embedded RK pair, returning states at ``t_out``.

    The adaptive reference integrator of spec 02, "Simulator loop" (``scipy.integrate.solve_ivp``).

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> x_dot`` with ``x`` and ``x_dot`` of shape (n,).
    t0 : float
        Initial time, s.
    x0 : (n,) array
        State at ``t0``.
    t_out : (k,) array
        Output times, s, within ``[t0, t_out[-1]]`` and increasing; the last one is the end time.
    rtol, atol : float
        Relative and absolute local error tolerances of the step-size control (``atol`` in the units of the
        state entries).
    method : str
        SciPy's method name: ``"DOP853"`` (default, order 8), ``"RK45"`` or ``"RK23"`` (or any other
        ``solve_ivp`` method).
    max_step : float
        Largest step, s (default unbounded).

    Returns
    -------
    x : (len(t_out), n) states
    nfev : number of right-hand-side evaluations

    Raises
    ------
    SolverError
        If SciPy reports a failure (step size underflow, non-finite state).
    """
    from scipy.integrate import solve_ivp  # here: 0.35 s to import (with scipy.optimize), reference runs only

    sol = solve_ivp(
        rhs, (t0, float(t_out[-1])), x0, method=method, t_eval=t_out, rtol=rtol, atol=atol, max_step=max_step
    )
    if not sol.success:
        raise SolverError(
            f"adaptive integrator failed at t = {sol.t[-1] if sol.t.size else t0:.6g} s: {sol.message}"
        )
    return np.asarray(sol.y.T), int(sol.nfev)


def renormalise_quaternions(ops: Ops, x: Array, n: int) -> Array:
    """A flat morphology state with each module's quaternion divided by its norm (spec 01, renormalisation).

    The post-step projection onto unit quaternions of both engines: the NumPy reference applies it after each
    step, the compiled step ends with it (``ops = CASADI``), so the two run the same formula
    ``q / sqrt(q . q)``.

    Parameters
    ----------
    ops : backend
    x : (13n,) array or CasADi column
        Stacked states ``[p_n (3), q (4, scalar first), v_b (3), w_b (3)]`` of ``n`` modules.
    n : int
        Number of modules.

    Returns
    -------
    (13n,) array or CasADi column
        ``x`` with unit quaternions (a new value; ``x`` is not modified).
    """
    parts: list[Array] = []
    for i in range(n):
        b = 13 * i
        q = x[b + 3 : b + 7]
        parts += [x[b : b + 3], q / ops.sqrt(ops.dot(q, q)), x[b + 7 : b + 13]]
    return ops.vec(parts)
