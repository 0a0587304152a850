"""Drag-law fit ``c1 |u| u + c2 u`` (spec 03 step 4): exact recovery, an independent closed-form WLS, interval
coverage across seeds, the outlier rule and exclusions by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from murkit.sysid.drag_fit import drag_model, fit_drag

SPEEDS = np.array([0.2, 0.4, 0.6, 0.8, 1.0])
TRUTH = np.array([0.028, 0.287])
"""Table P4 pitch coefficients: both well inside the bound c >= 0 (no truncated intervals)."""
EXACT_RTOL = 1e-9
"""Noise-free data: the solver converges to round-off (tolerances 1e-12)."""
SOLVER_RTOL = 1e-7
"""Against the normal equations on noisy data: trf stops within its step tolerance, the normal equations carry
their condition number (about 1e3 here)."""
N_SEEDS = 200
BAND_PROBABILITY = 0.999
"""Two-sided acceptance band of the coverage counts: a correct 95 % interval fails this test once in 1000."""


def _binomial_band(n: int, p: float) -> tuple[int, int]:
    lo = int(stats.binom.ppf((1 - BAND_PROBABILITY) / 2, n, p))
    hi = int(stats.binom.isf((1 - BAND_PROBABILITY) / 2, n, p))
    return lo, hi  # n = 200, p = 0.95: [179, 198]


def _sigma(u: np.ndarray) -> np.ndarray:
    return 0.002 * (1.0 + 2.0 * u)


def test_noise_free_points_are_recovered_exactly() -> None:
    """Points on the table-P4 heave law give back (74.23, 0.19) to solver tolerance, with a zero-width interval."""
    truth = np.array([74.23, 0.19])
    fit = fit_drag(SPEEDS, drag_model(truth, SPEEDS)).fit
    np.testing.assert_allclose(fit.params, truth, rtol=EXACT_RTOL)
    np.testing.assert_allclose(fit.ci_high - fit.ci_low, 0.0, atol=EXACT_RTOL * truth[0])


def test_matches_an_independent_closed_form_weighted_least_squares() -> None:
    """No bound active: optimum and covariance equal the normal-equation solution (A^T W A)^-1 A^T W y with
    s^2 = r^T W r / (n - p) and weights normalised to mean 1."""
    rng = np.random.default_rng(3)
    sig = _sigma(SPEEDS)
    y = drag_model(TRUTH, SPEEDS) + sig * rng.standard_normal(SPEEDS.size)
    fit = fit_drag(SPEEDS, y, variances=sig**2, outlier_alpha=None).fit
    A = np.column_stack([np.abs(SPEEDS) * SPEEDS, SPEEDS])
    w = 1 / sig**2
    w = w / w.mean()
    N = A.T @ (w[:, None] * A)
    c = np.linalg.solve(N, A.T @ (w * y))
    r = y - A @ c
    s2 = float(r @ (w * r)) / (SPEEDS.size - 2)
    np.testing.assert_allclose(fit.params, c, rtol=SOLVER_RTOL)
    np.testing.assert_allclose(fit.cov, s2 * np.linalg.inv(N), rtol=SOLVER_RTOL)
    t = stats.t.ppf(0.975, SPEEDS.size - 2)
    np.testing.assert_allclose(fit.ci_high, c + t * np.sqrt(np.diag(s2 * np.linalg.inv(N))), rtol=SOLVER_RTOL)


def test_95_percent_intervals_cover_the_truth_about_95_percent_of_the_time() -> None:
    """200 seeds of Gaussian points with known variances: coverage counts of c1, c2 and of the curve at
    0.7 rad/s lie in the 99.9 % binomial band of Bin(200, 0.95), [179, 198]; the outlier rule (family-wise 1 %)
    removes a good point in at most 8 seeds (Bin(200, 0.01) exceeds 8 with probability 2e-4)."""
    sig = _sigma(SPEEDS)
    hits = np.zeros(3, dtype=int)
    false_exclusions = 0
    u_check = np.array([0.7])
    f_check = drag_model(TRUTH, u_check)[0]
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(1000 + seed)
        y = drag_model(TRUTH, SPEEDS) + sig * rng.standard_normal(SPEEDS.size)
        res = fit_drag(SPEEDS, y, variances=sig**2)
        fit = res.fit
        hits[:2] += (fit.ci_low <= TRUTH) & (TRUTH <= fit.ci_high)
        _, lo, hi = res.band(u_check)
        hits[2] += int(lo[0] <= f_check <= hi[0])
        false_exclusions += len(fit.exclusions)
    lo_band, hi_band = _binomial_band(N_SEEDS, 0.95)
    assert np.all((hits >= lo_band) & (hits <= hi_band)), hits
    assert false_exclusions <= 8


def test_outlier_is_excluded_and_reported_and_the_rest_recovers_the_truth() -> None:
    """Eight good points and one 40-sigma outlier: the rule excludes exactly that point, says why, and the refit
    equals the closed-form WLS solution on the eight good points."""
    u = np.linspace(0.15, 1.0, 9)
    sig = _sigma(u)
    rng = np.random.default_rng(8)
    y = drag_model(TRUTH, u) + sig * rng.standard_normal(u.size)
    y[5] += 40 * sig[5]
    fit = fit_drag(u, y, variances=sig**2).fit
    assert [e.index for e in fit.exclusions] == [5]
    assert "outlier rule" in fit.exclusions[0].reason
    assert not fit.included[5] and fit.included.sum() == 8
    good = np.arange(u.size) != 5
    A = np.column_stack([u * u, u])[good]
    w = 1 / sig[good] ** 2
    np.testing.assert_allclose(
        fit.params, np.linalg.solve(A.T @ (w[:, None] * A), A.T @ (w * y[good])), rtol=SOLVER_RTOL
    )


def test_points_excluded_by_hand_are_reported() -> None:
    """An index excluded by hand is left out and reported 'by hand'; the fit uses the others."""
    y = drag_model(TRUTH, SPEEDS)
    y[2] += 1.0
    fit = fit_drag(SPEEDS, y, exclude=[2]).fit
    assert [(e.index, e.reason) for e in fit.exclusions] == [(2, "by hand")]
    np.testing.assert_allclose(fit.params, TRUTH, rtol=EXACT_RTOL)


def test_bounds_hold_and_an_interval_at_the_bound_is_clipped() -> None:
    """Purely quadratic truth (table P4 surge, c2 = 0) with noise: c2 >= 0 always; when it ends on the bound the
    interval starts at 0 and the flag says so."""
    truth = np.array([34.96, 0.0])
    at_bound_seen = False
    for seed in range(20):
        rng = np.random.default_rng(seed)
        y = drag_model(truth, SPEEDS) + 0.1 * rng.standard_normal(SPEEDS.size)
        fit = fit_drag(SPEEDS, y, outlier_alpha=None).fit
        assert np.all(fit.params >= 0.0) and np.all(fit.ci_low >= 0.0)
        if fit.at_bound[1]:
            at_bound_seen = True
            assert fit.params[1] == 0.0 and fit.ci_low[1] == 0.0 and fit.ci_high[1] > 0.0
    assert at_bound_seen


def test_too_few_points_are_refused() -> None:
    """Two points leave no residual degree of freedom for an interval."""
    with pytest.raises(ValueError, match="need at least 3"):
        fit_drag(SPEEDS[:2], drag_model(TRUTH, SPEEDS[:2]))
