"""Free-decay fit: simulation-based least squares of a roll record (spec 03, identification step 6).

A gravity-actuated pendulum (two connected modules) is released from a tilt and rolls back to its
equilibrium; the unknowns ``theta = [r_b,y, r_b,z, D_|v|v, D_v]`` (CoB offset, m, and the damping that acts on
the motion, positive magnitudes) minimise ``J = sum_k (phi_k - phi_hat_k(theta))^2`` between the measured roll
``phi_k`` and the simulated roll ``phi_hat(theta)`` at the same times. Reported: the optimum with intervals
(:mod:`murkit.sysid.lsq`, Jacobian by forward differences of the simulation), its equilibrium angle, and the
mean squared error of the fitted model on every other run.

**Two or more runs** (:func:`identify_free_decay_runs`): every run is fitted on its own and the estimates are
combined as runs of one experiment, with the scatter over runs as their error (a random run effect: release,
water, rig, ``theta_i = theta + b_i + e_i``), ``theta_hat = mean_i theta_i`` and the interval
``theta_hat +- t_{1-a/2, k-1} s_k / sqrt(k)`` (``s_k`` the standard deviation of the k run estimates). The
one-run intervals above count only the noise within a run; repeated runs scatter more (issue 16, item 5), so
across runs they would not cover at their stated level. The interval is exact for normal run estimates of equal
spread; with two runs it is wide (``t_{0.975, 1} = 12.7``): that is what two runs can say.

The model is injected: a ``simulate_roll(theta, t) -> phi`` callable per run (bound to that run's release
state), so the same machinery serves the murkit morphology simulator (:mod:`murkit.sysid.decay_rig`, the
sphere pair of table P3) and any stand-in. The intervals assume
independent residuals; a simulator with a biased structure makes them optimistic.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from murkit.sysid.defaults import DEFAULT_CONFIDENCE
from murkit.sysid.lsq import LsqFit, SolverOptions, fit_least_squares

SimulateRoll = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``simulate_roll(theta, t) -> roll``: theta (4,) ``[r_by, r_bz, D_|v|v, D_v]``, t (n,) s; roll (n,) rad."""

FREE_DECAY_PARAM_NAMES: tuple[str, str, str, str] = ("r_b_y", "r_b_z", "D_vabsv", "D_v")
"""Names of ``theta`` in order."""
FD_RELATIVE_STEP = 1e-6
"""Relative forward-difference step of the simulation Jacobian (a fixed-step simulation is smooth in theta to
round-off, ~1e-14 rad, so the difference quotients carry ~1e-6 relative error)."""
EQUILIBRIUM_HORIZON_FACTOR = 20.0
"""The equilibrium angle is the simulated roll after this many record lengths (the decay has died out)."""
DECAY_SOLVER = SolverOptions(tolerance=1e-10, max_nfev=40)
"""Solver settings of a decay fit: every model evaluation is a simulation (and a Jacobian 4 to 8 more), so
the evaluations are capped; from a good start (e.g. :func:`murkit.sysid.decay_rig.initial_guess`) the fit
converges in a handful. ``x_scale`` is set per fit from the typical magnitudes."""


@dataclass(frozen=True, kw_only=True, slots=True)
class DecayRecord:
    """One measured decay and the simulator bound to its release state.

    Attributes
    ----------
    label : str
        Run label (``file#run``).
    t : (n,) array
        Time, s.
    roll : (n,) array
        Measured roll, rad.
    simulate_roll : SimulateRoll
        Model of this run.
    """

    label: str
    t: np.ndarray
    roll: np.ndarray
    simulate_roll: SimulateRoll


@dataclass(frozen=True, kw_only=True, slots=True)
class FreeDecayFit:
    """Result of :func:`identify_free_decay`.

    Attributes
    ----------
    fit : LsqFit
        Names :data:`FREE_DECAY_PARAM_NAMES`; data ``t`` and ``roll`` of the fitted run.
    fit_run : str
        Label of the fitted run.
    equilibrium_angle : float
        Roll at rest of the fitted model, rad.
    mse_fit_run : float
        Mean squared error on the fitted run, rad^2.
    mse_other_runs : dict of str to float
        Mean squared error on every other run, rad^2.
    """

    fit: LsqFit
    fit_run: str
    equilibrium_angle: float
    mse_fit_run: float
    mse_other_runs: dict[str, float]


def _fd_jacobian(
    simulate_roll: SimulateRoll, typical: np.ndarray, upper: np.ndarray
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Forward-difference Jacobian ``d roll / d theta`` (n, 4) of a simulator (backward at an upper bound).

    Forward differences cost one simulation per parameter; with the step :data:`FD_RELATIVE_STEP` their
    truncation error (~1e-6 relative) is far below what the intervals resolve.
    """

    def jac(theta: np.ndarray, t: np.ndarray) -> np.ndarray:
        base = np.asarray(simulate_roll(theta, t))
        cols = []
        for k in range(theta.size):
            h = FD_RELATIVE_STEP * max(abs(float(theta[k])), float(typical[k]))
            if theta[k] + h > upper[k]:
                h = -h
            probe = theta.copy()
            probe[k] += h
            cols.append((np.asarray(simulate_roll(probe, t)) - base) / h)
        return np.column_stack(cols)

    return jac


def fit_decay_run(
    t: np.ndarray,
    roll: np.ndarray,
    simulate_roll: SimulateRoll,
    *,
    theta0: np.ndarray,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    typical: np.ndarray | None = None,
    confidence: float = DEFAULT_CONFIDENCE,
    solver: SolverOptions = DECAY_SOLVER,
) -> LsqFit:
    """Minimise ``sum (phi_k - phi_hat_k(theta))^2`` over one record.

    Parameters
    ----------
    t : (n,) array
        Time, s.
    roll : (n,) array
        Measured roll, rad.
    simulate_roll : SimulateRoll
        Model of this run.
    theta0 : (4,) array
        Starting point ``[r_b,y, r_b,z, D_|v|v, D_v]``.
    lower, upper : (4,) arrays, optional
        Bounds (default: CoB free, damping >= 0).
    typical : (4,) array, optional
        Typical magnitudes setting the difference steps (default ``max(|theta0|, 1e-3)``).
    confidence : float
        Interval level.
    solver : SolverOptions
        Solver settings (default :data:`DECAY_SOLVER`; its ``x_scale`` is replaced by ``typical``).

    Returns
    -------
    LsqFit
    """
    theta0 = np.asarray(theta0, dtype=float).reshape(4)
    lo = np.array([-np.inf, -np.inf, 0.0, 0.0]) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(4, np.inf) if upper is None else np.asarray(upper, dtype=float)
    typ = np.maximum(np.abs(theta0), 1e-3) if typical is None else np.asarray(typical, dtype=float)

    def model(theta: np.ndarray, tt: np.ndarray) -> np.ndarray:
        return np.asarray(simulate_roll(theta, tt), dtype=float)

    return fit_least_squares(
        model,
        _fd_jacobian(simulate_roll, typ, hi),
        np.asarray(t, dtype=float),
        np.asarray(roll, dtype=float),
        names=FREE_DECAY_PARAM_NAMES,
        x0=theta0,
        lower=lo,
        upper=hi,
        outlier_alpha=None,
        confidence=confidence,
        solver=SolverOptions(tolerance=solver.tolerance, max_nfev=solver.max_nfev, x_scale=typ),
    )


def equilibrium_angle(simulate_roll: SimulateRoll, theta: np.ndarray, t: np.ndarray) -> float:
    """Roll at rest of a model: the simulated roll after :data:`EQUILIBRIUM_HORIZON_FACTOR` record lengths.

    Parameters
    ----------
    simulate_roll : SimulateRoll
    theta : (4,) array
    t : (n,) array
        The record's time, s (sets the horizon).

    Returns
    -------
    float, rad
    """
    t = np.asarray(t, dtype=float)
    horizon = t[0] + EQUILIBRIUM_HORIZON_FACTOR * (t[-1] - t[0])
    t_long = np.linspace(t[0], horizon, 2001)
    return float(np.asarray(simulate_roll(np.asarray(theta, dtype=float), t_long))[-1])


def identify_free_decay(
    records: Sequence[DecayRecord],
    *,
    theta0: np.ndarray,
    fit_index: int = 0,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    typical: np.ndarray | None = None,
    confidence: float = DEFAULT_CONFIDENCE,
    solver: SolverOptions = DECAY_SOLVER,
    equilibrium: Callable[[np.ndarray], float] | None = None,
) -> FreeDecayFit:
    """Fit one run and score the fitted model on every other run (module docstring).

    Parameters
    ----------
    records : sequence of DecayRecord
        Runs with their simulators.
    theta0 : (4,) array
        Starting point.
    fit_index : int
        Which run to fit.
    lower, upper, typical : (4,) arrays, optional
        As in :func:`fit_decay_run`.
    confidence : float
        Interval level.
    solver : SolverOptions
        As in :func:`fit_decay_run`.
    equilibrium : callable, optional
        ``equilibrium(theta) -> roll at rest`` (rad) where the model has a closed form (e.g.
        :func:`murkit.sysid.decay_rig.equilibrium_roll`); default :func:`equilibrium_angle` (long simulation).

    Returns
    -------
    FreeDecayFit
    """
    if not records:
        raise ValueError("no free-decay runs")
    if not 0 <= fit_index < len(records):
        raise ValueError(f"fit_index {fit_index} is outside 0..{len(records) - 1}")
    rec = records[fit_index]
    fit = fit_decay_run(
        rec.t,
        rec.roll,
        rec.simulate_roll,
        theta0=theta0,
        lower=lower,
        upper=upper,
        typical=typical,
        confidence=confidence,
        solver=solver,
    )
    theta = fit.params

    def mse(r: DecayRecord) -> float:
        return float(np.mean((np.asarray(r.simulate_roll(theta, r.t)) - r.roll) ** 2))

    others = {r.label: mse(r) for i, r in enumerate(records) if i != fit_index}
    return FreeDecayFit(
        fit=fit,
        fit_run=rec.label,
        equilibrium_angle=(
            equilibrium(theta)
            if equilibrium is not None
            else equilibrium_angle(rec.simulate_roll, theta, rec.t)
        ),
        mse_fit_run=mse(rec),
        mse_other_runs=others,
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class RunsEstimate:
    """Free-decay parameters from several runs, with intervals from the scatter over runs (module docstring).

    Attributes
    ----------
    params : (4,) array
        ``theta_hat``, the mean of the runs' estimates (names :data:`FREE_DECAY_PARAM_NAMES`; m, m, kg m^2,
        kg m^2/s as the rig's parameters).
    ci_low, ci_high : (4,) arrays
        Interval at ``confidence`` (Student t with ``k - 1`` degrees of freedom), clipped to the bounds.
    stderr : (4,) array
        ``s_k / sqrt(k)``.
    run_params : (k, 4) array
        Each run's estimate.
    labels : tuple of str
        The runs, in order.
    dof : int
        ``k - 1``.
    confidence : float
    """

    params: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    stderr: np.ndarray
    run_params: np.ndarray
    labels: tuple[str, ...]
    dof: int
    confidence: float


def combine_runs(
    run_params: np.ndarray,
    labels: Sequence[str],
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
) -> RunsEstimate:
    """Combine per-run estimates (k, p) into their mean with a Student-t interval on their scatter.

    Parameters
    ----------
    run_params : (k, p) array
        One estimate per run (k >= 2).
    labels : sequence of str
        The runs' labels (k).
    confidence : float
        Interval level.
    lower, upper : (p,) arrays, optional
        Bounds the interval is clipped to.

    Returns
    -------
    RunsEstimate

    Raises
    ------
    ValueError
        With fewer than two runs (no scatter to estimate the error from).
    """
    est = np.asarray(run_params, dtype=float)
    k = est.shape[0]
    if k < 2:
        raise ValueError("intervals over runs need at least two runs")
    mean = est.mean(axis=0)
    stderr = est.std(axis=0, ddof=1) / np.sqrt(k)
    half = float(stats.t.ppf(0.5 + 0.5 * confidence, k - 1)) * stderr
    lo = np.full(mean.size, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(mean.size, np.inf) if upper is None else np.asarray(upper, dtype=float)
    return RunsEstimate(
        params=mean,
        ci_low=np.maximum(mean - half, lo),
        ci_high=np.minimum(mean + half, hi),
        stderr=stderr,
        run_params=est,
        labels=tuple(labels),
        dof=k - 1,
        confidence=confidence,
    )


def identify_free_decay_runs(
    records: Sequence[DecayRecord],
    *,
    theta0: np.ndarray,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    typical: np.ndarray | None = None,
    confidence: float = DEFAULT_CONFIDENCE,
    solver: SolverOptions = DECAY_SOLVER,
    fitted: Mapping[int, np.ndarray] | None = None,
) -> RunsEstimate:
    """Fit every run from ``theta0`` and combine the estimates over runs (module docstring).

    Parameters
    ----------
    records : sequence of DecayRecord
        Two or more runs with their simulators.
    theta0, lower, upper, typical, confidence, solver
        As in :func:`fit_decay_run` (the bounds also clip the combined interval).
    fitted : mapping of run index to (4,) array, optional
        Estimates already made (e.g. the run :func:`identify_free_decay` fitted, with the same start and
        bounds): taken as they are, not fitted again.

    Returns
    -------
    RunsEstimate
    """
    done = dict(fitted or {})
    fits = [
        np.asarray(done[i], dtype=float) if i in done else fit_decay_run(
            r.t, r.roll, r.simulate_roll, theta0=theta0, lower=lower, upper=upper, typical=typical,
            confidence=confidence, solver=solver,
        ).params
        for i, r in enumerate(records)
    ]  # fmt: skip
    lo = np.array([-np.inf, -np.inf, 0.0, 0.0]) if lower is None else lower
    return combine_runs(
        np.array(fits), [r.label for r in records], confidence=confidence, lower=lo, upper=upper
    )
