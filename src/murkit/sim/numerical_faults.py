"""Numerical faults of a running simulation: what went wrong, where and when (issue 9, item 2).

A simulation stops at the first step whose state is non-finite or whose weld residual exceeds
:attr:`~murkit.sim.simulation.SimOptions.residual_bound`, and at a non-finite command given to it (a
controller's NaN). It keeps every step before that one (the result files hold complete rows up to the last
good sample), records a :class:`Fault` and raises :class:`murkit.errors.SolverError` with a one-paragraph
diagnostic naming the time, the module and the term.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.errors import SolverError

STATE_TERMS: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")
"""Names of the 13 state components of a module, in state order (position, quaternion, body velocity)."""

WRENCH_TERMS: tuple[str, ...] = ("X", "Y", "Z", "K", "M", "N")
"""Names of the 6 components of a body wrench (force N, moment N m), SNAME notation."""

FAULT_KINDS = ("non-finite state", "residual", "non-finite input", "runaway", "grounded")


@dataclass(frozen=True, kw_only=True, slots=True)
class Fault:
    """Why a simulation stopped.

    Attributes
    ----------
    kind : ``"non-finite state"``, ``"residual"`` (a weld residual over the bound), ``"non-finite input"``,
        ``"runaway"`` (a state or energy balance beyond physics, :mod:`murkit.sim.runaway`) or ``"grounded"`` (a
        hull reached the sea floor, :mod:`murkit.sim.water`)
    t : float
        Time of the bad state (or of the bad command), s.
    step : int
        Index of the bad step (the state after ``step`` steps is bad; ``steps`` of the simulation is the last
        good one, ``step - 1``, for a state fault).
    t_good : float
        Time of the last good state kept, s.
    module : str
        Module whose state or input is bad (for a residual: module A of the connection).
    terms : tuple of str
        The bad components (state terms ``u v w ...``, wrench terms ``X ... N``, ``pwm<k>``, or
        ``position``/``angle`` for a residual).
    connection : tuple of str or None
        The two modules of the connection whose residual exceeded the bound.
    value : float
        The offending value (the residual, m or rad; NaN/inf for non-finite faults).
    bound : float or None
        The bound it exceeded (m or rad), residual faults only.
    message : str
        The one-paragraph diagnostic.
    details : dict
        More summary keys (e.g. the last finite speed of a non-finite fault).
    """

    kind: str
    t: float
    step: int
    t_good: float
    module: str
    terms: tuple[str, ...]
    message: str
    connection: tuple[str, str] | None = None
    value: float = float("nan")
    bound: float | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``"fault"`` entry of ``summary.json``."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "t": self.t,
            "step": self.step,
            "t_last_good": self.t_good,
            "module": self.module,
            "terms": list(self.terms),
        }
        if self.connection is not None:
            out["connection"] = list(self.connection)
        if np.isfinite(self.value):
            out["value"] = self.value
        if self.bound is not None:
            out["bound"] = self.bound
        out.update(self.details)
        return out

    def error(self) -> SolverError:
        """The exception to raise (its message is :attr:`message`)."""
        return SolverError(self.message)


def _fmt_terms(terms: Sequence[str]) -> str:
    return ", ".join(terms)


def nonfinite_state_fault(
    names: Sequence[str], X_bad: np.ndarray, X_good: np.ndarray, *, step: int, dt: float
) -> Fault:
    """Diagnose a non-finite state.

    Parameters
    ----------
    names : module names in state order
    X_bad : (n, 13) the first non-finite state (after ``step`` steps)
    X_good : (n, 13) the last finite state (after ``step - 1`` steps)
    step : index of the bad step
    dt : step, s
    """
    bad_rows = ~np.all(np.isfinite(X_bad), axis=1)
    i = int(np.argmax(bad_rows))
    terms = tuple(STATE_TERMS[j] for j in np.flatnonzero(~np.isfinite(X_bad[i])))
    others = [names[int(k)] for k in np.flatnonzero(bad_rows) if k != i]
    speed = float(np.max(np.abs(X_good[:, 7:10])))  # largest component: a norm of huge entries overflows
    rate = float(np.max(np.abs(X_good[:, 10:13])))
    t, t_good = step * dt, (step - 1) * dt
    also = f" (also {', '.join(repr(n) for n in others)})" if others else ""
    msg = (
        f"numerical fault at t = {t:.6g} s (step {step}): the state of module '{names[i]}'{also} became "
        f"non-finite in {_fmt_terms(terms)}. One step earlier the largest velocity component was {speed:.3g} m/s "
        f"and the largest angular rate component {rate:.3g} rad/s: the step dt = {dt:g} s is too long for the forces applied, "
        f"or an input is absurd. Results up to t = {t_good:.6g} s are kept."
    )
    return Fault(
        kind="non-finite state",
        t=t,
        step=step,
        t_good=t_good,
        module=names[i],
        terms=terms,
        message=msg,
        details={"last_speed_m_s": speed, "last_angular_rate_rad_s": rate},
    )


def residual_fault(
    connection: tuple[str, str],
    which: str,
    value: float,
    bound: float,
    other: float,
    *,
    step: int,
    dt: float,
    projected: bool,
) -> Fault:
    """Diagnose a weld residual over its bound.

    Parameters
    ----------
    connection : the two modules of the worst connection
    which : ``"position"`` (m) or ``"angle"`` (rad)
    value, bound : the residual and its bound
    other : the other residual of that connection (angle rad or position m)
    step : index of the bad step
    dt : step, s
    projected : whether drift projection was on (the residual was measured before it)
    """
    unit, other_unit = ("m", "rad") if which == "position" else ("rad", "m")
    t, t_good = step * dt, (step - 1) * dt
    cause = (
        "before the drift projection; the step moved the modules apart faster than the integration can follow "
        "(velocities or rates too large for dt)"
        if projected
        else "without drift control (drift: none lets it grow); use drift projection or a shorter dt"
    )
    msg = (
        f"numerical fault at t = {t:.6g} s (step {step}): the {which} residual of the connection "
        f"'{connection[0]}'-'{connection[1]}' is {value:.3g} {unit} (bound {bound:g} {unit}; {other:.3g} "
        f"{other_unit} in {'angle' if which == 'position' else 'position'}), measured {cause}. "
        f"Results up to t = {t_good:.6g} s are kept."
    )
    return Fault(
        kind="residual",
        t=t,
        step=step,
        t_good=t_good,
        module=connection[0],
        terms=(which,),
        connection=connection,
        value=value,
        bound=bound,
        message=msg,
    )


def nonfinite_input_fault(module: str, terms: Sequence[str], what: str, *, t: float, step: int) -> Fault:
    """Diagnose a non-finite command (wrench or PWM) given to a module.

    Parameters
    ----------
    module : module name
    terms : the non-finite components (``X ... N`` or ``pwm<k>``)
    what : ``"wrench"`` or ``"PWM command"``
    t : time of the command, s
    step : steps done when it was given
    """
    msg = (
        f"numerical fault at t = {t:.6g} s (step {step}): a non-finite {what} was commanded on module "
        f"'{module}' ({_fmt_terms(terms)}), e.g. by a controller. The state is still finite; results up to "
        f"t = {t:.6g} s are kept."
    )
    return Fault(
        kind="non-finite input", t=t, step=step, t_good=t, module=module, terms=tuple(terms), message=msg
    )


def weld_residuals(system: Any, X: np.ndarray) -> list[tuple[tuple[str, str], float, float]]:
    """Position (m) and angle (rad) residual of each connection at a state, as ``residuals_batch`` measures them.

    Parameters
    ----------
    system : MorphologySystem
    X : (n, 13) states

    Returns
    -------
    list of ``((a, b), |c1| m, angle rad)`` per connection (:func:`murkit.multibody.welds.residuals`).
    """
    if not system.morphology.connections:
        return []
    res = system.welds.residuals(np.asarray(X)[None])[0]
    return [
        ((c.a, c.b), float(r[0]), float(r[1]))
        for c, r in zip(system.morphology.connections, res, strict=True)
    ]


def locate_residual_fault(
    system: Any,
    x_start: np.ndarray,
    states: np.ndarray,
    step_fn: Any,
    W: np.ndarray,
    U: np.ndarray,
    bound: tuple[float, float],
    *,
    s0: int,
    dt: float,
    projected: bool,
) -> tuple[int, Fault]:
    """The first step of a chunk whose weld residual exceeds its bound, and its diagnostic.

    Parameters
    ----------
    system : MorphologySystem
    x_start : (13n,) state at the start of the chunk
    states : (m, 13n) the states stored after each step of the chunk
    step_fn : casadi.Function or None
        The compiled step ``(X, W, U) -> X_next[, work]``: given when the stored states are projected (the
        residual over the bound was seen before a projection); each step is then re-run from the stored state
        before it in CasADi's virtual machine (the same function as the compiled C) and measured unprojected.
        None: the stored states themselves are measured.
    W : (6n,) held wrenches
    U : (n_thr,) held or (m + 1, n_thr) per-step PWM, us
    bound : (position m, angle rad)
    s0 : steps done before the chunk
    dt : step, s
    projected : whether drift projection is on

    Returns
    -------
    j : index of the bad step in the chunk (the state after ``s0 + j + 1`` steps)
    fault : Fault
    """
    bp, ba = bound
    m, n = states.shape[0], system.n
    X_bad: np.ndarray | None = None
    j = m - 1
    if step_fn is not None:
        for jj in range(m):
            x_prev = x_start if jj == 0 else states[jj - 1]
            res = step_fn(x_prev, W, U[jj] if U.ndim == 2 else U)
            x_new = np.asarray(res[0] if isinstance(res, (list, tuple)) else res).reshape(n, 13)
            r = system.residuals_batch(x_new[None])[0]
            if r[0] > bp or r[1] > ba:
                j, X_bad = jj, x_new
                break
    if X_bad is None:
        res_all = system.residuals_batch(states.reshape(m, n, 13))
        bad = np.flatnonzero((res_all[:, 0] > bp) | (res_all[:, 1] > ba))
        j = int(bad[0]) if bad.size else m - 1
        X_bad = states[j].reshape(n, 13)
    # the connection and the measure farthest over their bound
    (a, b), pos, ang = max(weld_residuals(system, X_bad), key=lambda c: max(c[1] / bp, c[2] / ba))
    which, value, bnd, other = ("position", pos, bp, ang) if pos / bp >= ang / ba else ("angle", ang, ba, pos)
    fault = residual_fault((a, b), which, value, bnd, other, step=s0 + j + 1, dt=dt, projected=projected)
    return j, fault


def chunk_residual_fault(
    system: Any,
    x_start: np.ndarray,
    out: np.ndarray,
    m: int,
    W: np.ndarray,
    U: np.ndarray,
    *,
    last_residuals: Callable[[np.ndarray], np.ndarray],
    step_fn: Any,
    pre: tuple[float, float] | None,
    bound: tuple[float, float],
    s0: int,
    dt: float,
    projected: bool,
) -> tuple[int, Fault] | None:
    """The first step of a chunk whose weld residual exceeds ``bound`` (index in the chunk), or None.

    Checked on the chunk's last state and, where the compiled loop projected, on the worst residual it saw
    before its projections (``pre``); only then are the steps located (:func:`locate_residual_fault`): among
    the stored states, or, when the stored states are projected, by re-running the chunk's steps one by one
    with ``step_fn`` (CasADi's virtual machine, the same function as the compiled C) and measuring before
    projecting.

    Parameters
    ----------
    system : MorphologySystem
    x_start : (13n,) state at the start of the chunk
    out : (>= m, 13n) the states after each step of the chunk
    m : int
        Steps of the chunk to check (the first ``m`` rows of ``out``).
    W : (6n,) held wrenches
    U : (n_thr,) held or (m + 1, n_thr) per-step PWM, us
    last_residuals : callable
        The engine's (4,) residuals of one flat state.
    step_fn : casadi.Function or None
        The compiled step (None on the NumPy path).
    pre : (position m, angle rad) or None
        The worst residual the loop saw before its projections (None without checks).
    bound : (position m, angle rad)
        ``SimOptions.residual_bound``.
    s0 : steps done before the chunk
    dt : step, s
    projected : whether drift projection is on

    Returns
    -------
    (j, Fault) or None
    """
    bp, ba = bound
    if not system.morphology.connections or m <= 0 or (math.isinf(bp) and math.isinf(ba)):
        return None
    last = last_residuals(out[m - 1])
    pre_bad = pre is not None and (pre[0] > bp or pre[1] > ba)
    if not (last[0] > bp or last[1] > ba or pre_bad):
        return None
    fn = step_fn if pre_bad else None
    return locate_residual_fault(system, x_start, out[:m], fn, W, U, bound, s0=s0, dt=dt, projected=projected)
