"""The free-decay rig on murkit's morphology simulator, and the fit (spec 03 item 6).

:func:`simulate_decay` builds the rig of :mod:`murkit.sysid.decay_rig` as a :class:`murkit.sim.Simulation`
(compiled CasADi RK4 backend, welds in the body form, drift control off: the body-form weld is a linear
velocity invariant that RK4 keeps exactly, and the position residual after 30 s at ``dt = 0.1 s`` is ~5e-8 m),
so the simulated roll is a smooth function of theta for the difference Jacobian. The step is at most
:data:`murkit.sysid.decay_rig.DEFAULT_DT` = 0.1 s: against a 0.005 s reference the roll differs by 2e-6 rad
over 30 s, three orders below a tracker's noise, and a 30 s run costs ~40 ms. Roll and its rate are read
every step and evaluated at the sample times by cubic Hermite interpolation (exact at the steps, which
coincide with uniformly spaced samples). :func:`identify_rig` binds each run to its simulation and runs
:func:`murkit.sysid.free_decay.identify_free_decay` from :func:`murkit.sysid.decay_rig.initial_guess`.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from murkit.backend import NUMPY
from murkit.errors import SolverError
from murkit.kinematics.rotations import T_euler, euler_from_quat
from murkit.multibody.morphology import Module, Morphology, connection_from_poses
from murkit.sim import SimOptions, Simulation
from murkit.sysid.data import DecayRun
from murkit.sysid.decay_rig import (
    DecayRig,
    equilibrium_roll,
    hull_params,
    initial_guess,
    pendulum_terms,
    quat_x,
    rot_x,
)
from murkit.sysid.defaults import DEFAULT_CONFIDENCE
from murkit.sysid.free_decay import (
    DECAY_SOLVER,
    DecayRecord,
    FreeDecayFit,
    SimulateRoll,
    identify_free_decay,
)

CACHE_SIZE = 32
"""Simulations remembered per run (the solver asks for the same theta more than once)."""
_NEVER = 2**31 - 1
"""``output_every`` that keeps :class:`murkit.sim.Simulation` from recording (the roll is read per step)."""


def rig_morphology(rig: DecayRig, theta: np.ndarray, phi0: float) -> tuple[Morphology, np.ndarray]:
    """The welded pair at rest with hull A at roll ``phi0`` (rod midpoint at the origin of {n}).

    Parameters
    ----------
    rig : DecayRig
    theta : (4,) array
    phi0 : float
        Roll of hull A, rad.

    Returns
    -------
    morphology : Morphology
        Modules ``A`` and ``B`` and their weld.
    X0 : (2, 13) array
        Initial states ``[p_n, q, v_b, w_b]``.
    """
    params = hull_params(rig, theta)
    half = 0.5 * rig.rod_length
    R_a = rot_x(phi0)
    p_a = R_a @ np.array([0.0, -half, 0.0])
    p_b = R_a @ np.array([0.0, half, 0.0])
    q_a = quat_x(phi0)
    q_b = quat_x(phi0 + rig.mount_roll)
    conn = connection_from_poses("A", "B", p_a, q_a, p_b, q_b, np.zeros(3))
    morphology = Morphology(
        modules=(Module(name="A", params=params), Module(name="B", params=params)), connections=(conn,)
    )
    X0 = np.zeros((2, 13))
    X0[0, 0:3], X0[0, 3:7] = p_a, q_a
    X0[1, 0:3], X0[1, 3:7] = p_b, q_b
    return morphology, X0


def step_for(t: np.ndarray, dt_max: float) -> float:
    """Integration step (s) for samples ``t``: at most ``dt_max``, commensurate with the sample interval.

    The largest step ``<= dt_max`` that divides the median sample interval, or a whole multiple of that
    interval when the samples are denser than ``dt_max``.
    """
    dt_s = float(np.median(np.diff(t))) if t.size > 1 else dt_max
    if dt_s >= dt_max:
        return dt_s / math.ceil(dt_s / dt_max - 1e-9)
    return dt_s * max(1, math.floor(dt_max / dt_s + 1e-9))


def _roll_and_rate(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll (rad) and its rate (rad/s) of state rows ``[p, q, v, w]`` (k, 13).

    The zyx Euler roll and the first row of ``T_Theta`` applied to the body rates (spec 01).
    """
    eul = np.asarray(euler_from_quat(NUMPY, X[:, 3:7]))
    T = np.asarray(T_euler(NUMPY, eul[:, 0], eul[:, 1]))
    return eul[:, 0], np.einsum("kj,kj->k", T[:, 0, :], X[:, 10:13])


def simulate_decay(rig: DecayRig, theta: np.ndarray, phi0: float, t: np.ndarray) -> np.ndarray:
    """Hull A's roll of the rig released at rest at ``phi0`` at ``t[0]``, simulated by murkit (module doc).

    Parameters
    ----------
    rig : DecayRig
    theta : (4,) array
        ``[r_b,y, r_b,z, D_|v|v, D_v]``.
    phi0 : float
        Release roll of hull A, rad.
    t : (n,) array
        Increasing times, s; ``t[0]`` is the release.

    Returns
    -------
    (n,) array
        Roll of hull A, rad (continuous: not wrapped to (-pi, pi]).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    tau = t - t[0]
    h = step_for(t, rig.dt)
    n_steps = math.ceil(tau[-1] / h - 1e-9) if tau[-1] > 0.0 else 0
    morphology, X0 = rig_morphology(rig, theta, phi0)
    sim = Simulation(
        morphology,
        X0,
        env=rig.env,
        options=SimOptions(dt=h, drift="none", output_every=_NEVER, backend="compiled"),
    )
    states = np.empty((n_steps + 1, 13))
    states[0] = sim.state("A")
    for k in range(1, n_steps + 1):
        sim.step(1)
        states[k] = sim.state("A")
    roll, rate = _roll_and_rate(states)
    roll = np.unwrap(roll)
    roll += 2.0 * math.pi * round((phi0 - roll[0]) / (2.0 * math.pi))
    if n_steps == 0:
        return np.full(t.size, roll[0])
    nodes = h * np.arange(n_steps + 1)
    return np.asarray(CubicHermiteSpline(nodes, roll, rate)(np.clip(tau, 0.0, nodes[-1])))


def roll_simulator(rig: DecayRig, phi0: float) -> SimulateRoll:
    """``simulate_roll(theta, t)`` of one run (release at ``t[0]``, roll ``phi0``), remembering recent calls.

    A simulation that fails (:class:`murkit.errors.SolverError`: the state became non-finite) returns NaN.

    Returns
    -------
    SimulateRoll
    """
    cache: OrderedDict[tuple[bytes, bytes], np.ndarray] = OrderedDict()

    def simulate_roll(theta: np.ndarray, t: np.ndarray) -> np.ndarray:
        th = np.asarray(theta, dtype=float).reshape(4)
        tt = np.asarray(t, dtype=float).reshape(-1)
        key = (th.tobytes(), tt.tobytes())
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
            return hit.copy()
        try:
            out = simulate_decay(rig, th, phi0, tt)
        except SolverError:
            # the explicit step is unstable for this theta (e.g. a huge damping): NaN residuals make the
            # solver shrink its trust region (scipy's trf), or stop at the start with a clear error
            out = np.full(tt.size, np.nan)
        cache[key] = out
        if len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
        return out.copy()

    return simulate_roll


def decay_records(rig: DecayRig, runs: Sequence[DecayRun]) -> list[DecayRecord]:
    """Bind each run to a murkit simulation of the rig released at the run's release angle.

    Parameters
    ----------
    rig : DecayRig
    runs : sequence of DecayRun

    Returns
    -------
    list of DecayRecord
    """
    return [
        DecayRecord(label=r.label, t=r.t, roll=r.roll, simulate_roll=roll_simulator(rig, r.release_roll))
        for r in runs
    ]


def identify_rig(
    rig: DecayRig,
    runs: Sequence[DecayRun],
    *,
    fit_index: int = 0,
    theta0: np.ndarray | None = None,
    confidence: float = DEFAULT_CONFIDENCE,
) -> tuple[FreeDecayFit, list[DecayRecord], np.ndarray]:
    """Fit ``theta`` to one run with murkit's simulator and score it on every other run (spec 03 item 6).

    Parameters
    ----------
    rig : DecayRig
    runs : sequence of DecayRun
    fit_index : int
        The run to fit (0-based).
    theta0 : (4,) array, optional
        Starting point (default :func:`initial_guess` on the fitted run).
    confidence : float
        Interval level.

    Returns
    -------
    fit : FreeDecayFit
        Equilibrium from :func:`equilibrium_roll`.
    records : list of DecayRecord
        The runs bound to their simulators (for plots).
    theta0 : (4,) array
        The starting point used.

    Raises
    ------
    ValueError
        No runs, or ``fit_index`` out of range.
    """
    if not runs:
        raise ValueError("no free-decay runs")
    if not 0 <= fit_index < len(runs):
        raise ValueError(f"fit run {fit_index + 1} is outside 1..{len(runs)}")
    records = decay_records(rig, runs)
    fit_run = runs[fit_index]
    start = initial_guess(rig, fit_run.t, fit_run.roll) if theta0 is None else np.asarray(theta0, dtype=float)
    result = identify_free_decay(
        records,
        theta0=start,
        fit_index=fit_index,
        confidence=confidence,
        equilibrium=lambda th: equilibrium_roll(rig, th),
    )
    return result, records, start


def fit_warnings(result: FreeDecayFit, rig: DecayRig, runs: Sequence[DecayRun]) -> list[str]:
    """Plain-language warnings about a rig fit: bounds reached, solver limit, records too short.

    Parameters
    ----------
    result : FreeDecayFit
    rig : DecayRig
    runs : sequence of DecayRun
        The runs given to :func:`identify_rig`.

    Returns
    -------
    list of str
    """
    fit = result.fit
    out = []
    for k in np.flatnonzero(fit.at_bound):
        out.append(
            f"{fit.names[k]} ended on its bound {fit.params[k]:.6g}: the data do not support a value inside "
            "the bounds (its interval is one-sided)"
        )
    if fit.nfev >= DECAY_SOLVER.max_nfev:
        out.append(
            f"the solver stopped at its limit of {DECAY_SOLVER.max_nfev} simulations before converging: try "
            "another start (--theta0)"
        )
    period = pendulum_terms(rig, fit.params).period
    for r in runs:
        if float(r.t[-1] - r.t[0]) < period:
            out.append(
                f"run {r.label} lasts {float(r.t[-1] - r.t[0]):.3g} s, less than one small-angle period "
                f"({period:.3g} s) of the fitted pendulum: stiffness and damping are poorly separated"
            )
    return out
