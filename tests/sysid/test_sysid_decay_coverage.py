"""Coverage of the free-decay intervals with two or more runs (issue 16 item 5; murkit.sysid.free_decay).

Reference: a known decay and the probability law of coverage. The fit machinery takes the model as an injected
``simulate_roll(theta, t)`` (:class:`murkit.sysid.free_decay.DecayRecord`); here it is an analytic stand-in
with four parameters, ``phi(t) = th0 + (phi0 - th0) exp(-th3 t) cos(th1 t + th2)`` (equilibrium angle,
frequency, phase, decay rate), so that hundreds of fits run in seconds: this shows the statistics of the
combination over runs, not the pendulum model (which :mod:`tests.sysid.test_sysid_decay_rig` checks). Data are
made here with NumPy: each run releases from its own angle, its parameters scatter about the truth by a
relative run effect (1-5 %, as water, release and rig vary between runs), and its roll carries white noise
(2 mrad at 20 Hz over 10 s).

Acceptance: with ``N`` trials the number of intervals covering the truth is Binomial(N, 0.95) when the
coverage is right; each coefficient passes when its count lies in the central 99.9 % range of that law. The
one-run intervals (noise within a run only) are shown to miss: their coverage across runs lies below it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from murkit.sysid.free_decay import DecayRecord, fit_decay_run, identify_free_decay_runs

TRUTH = np.array([0.05, 2.0, 0.3, 0.1])
"""Stand-in parameters: equilibrium (rad), frequency (rad/s), phase (rad), decay rate (1/s)."""
T = np.arange(0.0, 10.0, 0.05)
"""Record time, s (20 Hz, 10 s)."""
ROLL_NOISE = 0.002
"""White noise on the measured roll, rad."""
NOISES = (0.01, 0.02, 0.03, 0.04, 0.05)
"""Relative run-to-run scatter of the parameters (cycled over the trials)."""
TRIALS = 80
BAND = 0.999
LOWER = np.array([-np.inf, 0.1, -np.inf, 0.0])
"""Bounds of the stand-in fit (a positive frequency, a non-negative decay rate)."""


def stand_in(phi0: float):  # type: ignore[no-untyped-def]
    """The stand-in simulator of a run released at ``phi0`` (module docstring)."""

    def simulate_roll(theta: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.asarray(
            theta[0] + (phi0 - theta[0]) * np.exp(-theta[3] * t) * np.cos(theta[1] * t + theta[2])
        )

    return simulate_roll


def runs(rng: np.random.Generator, k: int, noise: float) -> list[DecayRecord]:
    """``k`` runs, each with its own release angle, parameters and roll noise (module docstring)."""
    out = []
    for i in range(k):
        sim = stand_in(0.3 + 0.05 * i)
        theta_i = TRUTH * (1.0 + rng.normal(0.0, noise, TRUTH.size))
        roll = sim(theta_i, T) + rng.normal(0.0, ROLL_NOISE, T.size)
        out.append(DecayRecord(label=f"run{i}", t=T, roll=roll, simulate_roll=sim))
    return out


@pytest.mark.parametrize("k", [2, 3])
def test_intervals_over_runs_cover_at_95_percent(k: int) -> None:
    """Each coefficient's interval over ``k`` runs covers the truth in a binomially consistent share of 80
    trials; the first run's own interval covers it far less often (it counts only the noise within a run)."""
    rng = np.random.default_rng(16_700 + k)
    covered = np.zeros(4, dtype=int)
    one_run = np.zeros(4, dtype=int)
    for trial in range(TRIALS):
        recs = runs(rng, k, NOISES[trial % len(NOISES)])
        est = identify_free_decay_runs(recs, theta0=TRUTH * 1.1, lower=LOWER, typical=np.abs(TRUTH))
        covered += (est.ci_low <= TRUTH) & (TRUTH <= est.ci_high)
        single = fit_decay_run(T, recs[0].roll, recs[0].simulate_roll, theta0=TRUTH * 1.1, lower=LOWER,
                               typical=np.abs(TRUTH))  # fmt: skip
        one_run += (single.ci_low <= TRUTH) & (TRUTH <= single.ci_high)
        assert est.run_params.shape == (k, 4) and est.dof == k - 1
    lo, hi = stats.binom.interval(BAND, TRIALS, 0.95)
    assert np.all((covered >= lo) & (covered <= hi)), (covered, (lo, hi))
    assert np.all(one_run < lo), one_run


def test_one_run_cannot_give_an_interval_over_runs() -> None:
    """With one run there is no scatter over runs: refused, not a zero-width interval."""
    rng = np.random.default_rng(1604)
    with pytest.raises(ValueError, match="at least two runs"):
        identify_free_decay_runs(runs(rng, 1, 0.02), theta0=TRUTH, lower=LOWER)
