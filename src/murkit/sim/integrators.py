"""Integrators: integration only, no physics (spec 02, "Simulator loop"; spec 05 discretisation is in control).

``rk4_step`` is the default fixed-step method; ``integrate_adaptive`` wraps SciPy's embedded Runge–Kutta pairs as
the adaptive reference with ``rtol``/``atol``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from murkit.errors import SolverError

Rhs = Callable[[float, np.ndarray], np.ndarray]
INTEGRATORS = ("rk4", "adaptive")


def rk4_step(rhs: Rhs, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge–Kutta step of size ``h`` for ``x_dot = rhs(t, x)`` (order 4).

    The default fixed-step method of spec 02, "Simulator loop" (step 3).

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
    k1 = rhs(t, x)
    k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = rhs(t + h, x + h * k3)
    return np.asarray(x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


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
    sol = solve_ivp(
        rhs, (t0, float(t_out[-1])), x0, method=method, t_eval=t_out, rtol=rtol, atol=atol, max_step=max_step
    )
    if not sol.success:
        raise SolverError(
            f"adaptive integrator failed at t = {sol.t[-1] if sol.t.size else t0:.6g} s: {sol.message}"
        )
    return np.asarray(sol.y.T), int(sol.nfev)
