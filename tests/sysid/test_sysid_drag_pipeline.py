"""Steps 1-4 chained on synthetic towing-tank time series (spec 03): recovery of table P4's coefficients
exactly without noise, within the reported interval with noise and anomalies, and interval coverage of the
whole chain across seeds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from murkit.sysid import synthetic as S
from murkit.sysid.pipeline import identify_drag

EXACT_RTOL = 1e-9
"""Noise-free series: plateaus are exactly constant after the guard trim, so only solver round-off is left."""


@pytest.mark.parametrize("axis", ["surge", "heave", "pitch"])
def test_noise_free_towing_runs_recover_table_p4_exactly(axis: str, tow_runs) -> None:
    """Exact series (start transient, bracket drag, rig split, no noise): table P4's (c1, c2) to solver tolerance."""
    table = S.towing_dataset(axis, noise=None, anomalies=False)
    fit = identify_drag(tow_runs(table), axis=axis).fit.fit
    truth = np.array(S.P4_DRAG[axis])
    np.testing.assert_allclose(fit.params, truth, rtol=EXACT_RTOL, atol=EXACT_RTOL * truth[0])
    assert not fit.exclusions


@pytest.mark.parametrize("axis", ["surge", "heave", "pitch"])
def test_shipped_seed_with_noise_and_anomalies_recovers_table_p4_within_the_interval(
    axis: str, tow_runs
) -> None:
    """The shipped data sets' seeds (realistic noise, run-to-run scatter, anomalies): truth inside the 95 %
    intervals, and each anomaly handled as documented."""
    table = S.towing_dataset(axis)
    res = identify_drag(tow_runs(table), axis=axis)
    fit = res.fit.fit
    truth = np.array(S.P4_DRAG[axis])
    assert np.all((fit.ci_low <= truth) & (truth <= fit.ci_high)), (fit.params, fit.ci_low, fit.ci_high)
    if axis == "surge":  # the lone run with a tare error is the one excluded point
        assert len(fit.exclusions) == 1
        assert fit.x[fit.exclusions[0].index] == pytest.approx(0.575, abs=0.005)
    if axis == "heave":  # one spike in one run
        assert sum(r.segment.n_spikes for r in res.records if r.segment is not None) == 1
    if axis == "pitch":  # the aborted run is skipped with a reason
        skipped = [r for r in res.records if not r.used]
        assert len(skipped) == 1 and "settling" in skipped[0].reason


def test_chain_interval_coverage_across_seeds(tow_runs) -> None:
    """200 seeds of pitch tows with white load-cell noise only (the noise model the intervals assume; 5 speeds x
    2 runs): coverage counts of c1 and c2 lie in the 99.9 % binomial band of Bin(200, 0.95), [179, 198]."""
    n_seeds = 200
    noise = S.TowNoise(run_to_run=0.0, fluctuation=0.0)
    truth = np.array(S.P4_DRAG["pitch"])
    hits = np.zeros(2, dtype=int)
    for seed in range(n_seeds):
        table = S.towing_dataset("pitch", seed=5000 + seed, noise=noise, anomalies=False, repeats=2)
        fit = identify_drag(tow_runs(table), axis="pitch").fit.fit
        hits += (fit.ci_low <= truth) & (truth <= fit.ci_high)
    lo = stats.binom.ppf(0.0005, n_seeds, 0.95)
    hi = stats.binom.isf(0.0005, n_seeds, 0.95)
    assert np.all((hits >= lo) & (hits <= hi)), hits


def test_excluding_a_speed_by_hand(tow_runs) -> None:
    """exclude_speeds removes the fused point at that speed and reports it; an unknown speed is an error."""
    table = S.towing_dataset("heave", noise=None, anomalies=False)
    res = identify_drag(tow_runs(table), axis="heave", exclude_speeds=[0.5])
    fit = res.fit.fit
    assert [(round(float(fit.x[e.index]), 3), e.reason) for e in fit.exclusions] == [(0.5, "by hand")]
    with pytest.raises(ValueError, match="no fused point"):
        identify_drag(tow_runs(table), axis="heave", exclude_speeds=[0.9])
