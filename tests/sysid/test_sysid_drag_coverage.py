"""Coverage of the drag fit's 95 % intervals with repeated runs (issue 16 item 5), seeded and fast.

Reference: a known drag law ``F = d_q u|u| + d_l u`` and the probability law of coverage. The run points
(steady mean and variance of each run) are made here with NumPy, not with murkit's generator: per run a
relative run-to-run error ``F e``, ``e ~ N(0, noise)``, plus the within-run noise of the mean (standard
deviation :data:`SD_WITHIN`, N), whose variance each run reports as an estimate with 40 degrees of freedom
(as a steady segment does). This is the model murkit's fusion assumes (:mod:`murkit.sysid.replicates`), so
these tests check the code against that model, with data made independently of it; ``benchmarks/coverage.py``
runs the same study with thousands of trials and on full time series.

Acceptance: with ``N`` trials the number of intervals covering the truth is Binomial(N, 0.95) when the
coverage is right; a coefficient passes when its count lies in the central 99.9 % range of that law
(:data:`TRIALS` = 400 gives 366...393, i.e. 91.5 %...98.3 %; the per-speed scale factor murkit used before,
82 % in the issue's study, fails it). The outlier rule's stated level is its family-wise false-exclusion
probability 0.01: the number of fits that drop a good point must not exceed the 99.9 % quantile of
Binomial(N, 0.01) (10 of 400).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from murkit.sysid.drag_pipeline import fit_drag_runs
from murkit.sysid.fusion import RunPoint
from murkit.sysid.replicates import pool_runs, relative_scatter

SPEEDS = np.array([0.2, 0.35, 0.5, 0.65, 0.8])
"""Tow speeds, m/s (those of the shipped surge data)."""
TRUTH = np.array([35.0, 8.0])
"""``d_q`` (kg/m) and ``d_l`` (kg/s): both inside the bounds, so the intervals are not clipped."""
SD_WITHIN = 0.03
"""Standard deviation of a run's steady mean from its own noise, N (0.25 N load cells over ~100 samples)."""
NOISES = (0.01, 0.02, 0.03, 0.04, 0.05)
"""Run-to-run scatter, fraction of the drag (cycled over the trials)."""
TRIALS = 400
"""Trials per number of runs."""
BAND = 0.999
"""Central probability of the acceptance range of each count."""


def run_points(rng: np.random.Generator, n_runs: int, noise: float) -> list[RunPoint]:
    """``n_runs`` runs at each speed (module docstring)."""
    out = []
    for u in SPEEDS:
        F = TRUTH[0] * u * abs(u) + TRUTH[1] * u
        for i in range(n_runs):
            mean = F * (1.0 + rng.normal(0.0, noise)) + rng.normal(0.0, SD_WITHIN)
            var = SD_WITHIN**2 * rng.chisquare(40) / 40
            out.append(RunPoint(label=f"{u:g}#{i}", speed=float(u), mean=float(mean), variance=float(var)))
    return out


@pytest.mark.parametrize("n_runs", [2, 3])
def test_intervals_cover_the_truth_at_95_percent_and_the_outlier_rule_keeps_good_points(n_runs: int) -> None:
    """Each coefficient's 95 % interval covers the truth in a binomially consistent share of 400 trials; at most
    the 99.9 % quantile of Binomial(400, 0.01) fits drop a (good) point."""
    rng = np.random.default_rng(16_500 + n_runs)
    covered = np.zeros(2, dtype=int)
    dropped = 0
    for k in range(TRIALS):
        _, fit = fit_drag_runs(run_points(rng, n_runs, NOISES[k % len(NOISES)]), axis="surge")
        covered += (fit.fit.ci_low <= TRUTH) & (TRUTH <= fit.fit.ci_high)
        dropped += bool(fit.fit.exclusions)
    lo, hi = stats.binom.interval(BAND, TRIALS, 0.95)
    assert np.all((covered >= lo) & (covered <= hi)), (covered, (lo, hi))
    assert dropped <= stats.binom.ppf(BAND, TRIALS, 0.01), dropped


def test_fit_on_fused_points_with_pure_error_equals_weighted_fit_on_every_run() -> None:
    """Cross-check against an independent implementation: the fused-point fit with the runs' scatter pooled in
    (murkit) gives the same coefficients, residual variance and covariance as an ordinary weighted least-squares
    fit of every run (NumPy), weights ``1 / (v_i + kappa^2 F_j^2)`` with murkit's ``kappa`` (the identity
    behind the pure-error decomposition, Draper & Smith sec. 2.1)."""
    rng = np.random.default_rng(1601)
    pts = run_points(rng, 3, 0.04)
    fusion, fit = fit_drag_runs(pts, axis="surge", outlier_alpha=None)
    assert not np.any(fit.fit.at_bound)
    kappa = fusion.relative_scatter
    group_mean = {u: np.mean([p.mean for p in pts if p.speed == u]) for u in SPEEDS}
    u = np.array([p.speed for p in pts])
    y = np.array([p.mean for p in pts])
    w = 1.0 / np.array([p.variance + kappa**2 * group_mean[p.speed] ** 2 for p in pts])
    w = w / w.mean() * (1.0 / np.array([q.variance for q in fusion.points])).mean() / 3.0  # fit's units
    A = np.column_stack([u * np.abs(u), u])
    sw = np.sqrt(w)
    c, *_ = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)
    r = sw * (y - A @ c)
    s2 = float(r @ r) / (u.size - 2)
    cov = s2 * np.linalg.inv((A * w[:, None]).T @ A)
    np.testing.assert_allclose(fit.fit.params, c, rtol=1e-9)
    assert fit.fit.dof == u.size - 2
    # murkit's s2 is in units of its normalised point weights; the covariance is unit-free
    np.testing.assert_allclose(fit.fit.cov, cov, rtol=1e-7)


def test_relative_scatter_recovers_kappa_on_many_speeds() -> None:
    """Many speeds, three runs each, kappa = 4 %: the pooled estimate within 15 % of it (its relative standard
    deviation is about 3.5 % with 400 degrees of freedom); without run-to-run scatter it is (near) zero."""
    rng = np.random.default_rng(1602)
    speeds = np.linspace(0.2, 1.0, 200)

    def groups(noise: float) -> list[list[RunPoint]]:
        out = []
        for u in speeds:
            F = TRUTH[0] * u * u + TRUTH[1] * u
            out.append(
                [
                    RunPoint(label="", speed=u, mean=F * (1 + rng.normal(0, noise)) + rng.normal(0, 0.03),
                             variance=0.03**2)
                    for _ in range(3)
                ]
            )  # fmt: skip
        return out

    assert relative_scatter(groups(0.04)) == pytest.approx(0.04, rel=0.15)
    assert relative_scatter(groups(0.0)) < 0.002
    single = pool_runs(run_points(rng, 1, 0.04))  # one run per speed: no scatter to pool
    assert single.relative_scatter == 0.0 and single.pure_error_dof.sum() == 0
