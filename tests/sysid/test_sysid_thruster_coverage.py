"""Coverage of the thruster map's 95 % intervals with repeated runs (issue 16 item 5), seeded and fast.

Reference: a known power law per direction (:class:`murkit.propulsion.power_law.PowerLaw`, gain, edge and
exponent depending on the supply voltage) and the probability law of coverage. The steady points are made here
with NumPy, not with murkit's generator: ``n_runs`` runs at each PWM (40 ... 400 us beyond neutral) and each of
three voltages, each run the true thrust times ``1 + e``, ``e ~ N(0, noise)`` (a run-to-run scatter
proportional to the thrust, 1-5 %, the issue's study). That is the model murkit's fusion of repeated runs
assumes (:mod:`murkit.sysid.replicates`), so this checks the code against the model with data made
independently of it; it shows the statistics, not that real thrusters scatter so.
``benchmarks/coverage.py`` runs the same study with thousands of trials and compares it with the plain fit.

Acceptance: with ``N`` trials the number of intervals covering the truth is Binomial(N, 0.95) when the
coverage is right; each of the nine coefficients passes when its count lies in the central 99.9 % range of that
law (:data:`TRIALS` = 150 gives 132 ... 149). The outlier rule's stated level is its family-wise
false-exclusion probability 0.01: the number of fits that drop a (good) point must not exceed the 99.9 %
quantile of Binomial(N, 0.01) (6 of 150; the plain unweighted fit, which treats a scatter proportional to the
thrust as constant, drops one in about half of the fits).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from murkit.propulsion.power_law import PowerLaw
from murkit.sysid.power_law_fit import fit_direction

TRUTH = PowerLaw(gain=7.0, gain_per_V=0.08, gain_per_V2=-0.004, edge_us=15.0, edge_per_V=-0.8,
                 exponent=1.5, exponent_per_V=0.02)  # fmt: skip
"""The forward law of a T200-class thruster (7 N 100 us beyond a 15 us edge at 16 V), shape varying with V."""
TRUTH_VECTOR = np.array([np.log(7.0), 0.08, -0.004, 15.0, -0.8, 0.0, 1.5, 0.02, 0.0])
"""The fit's coefficients ``log k, e, n`` and their per-V, per-V^2 terms (order of the fit's names)."""
OFFSETS_US = np.arange(40.0, 401.0, 40.0)
"""``|PWM - neutral|`` of the points, us (all beyond the edge)."""
DV = (-4.0, 0.0, 4.0)
"""Supply voltages relative to the nominal 16 V: 12, 16, 20 V."""
NOISES = (0.01, 0.02, 0.03, 0.04, 0.05)
"""Run-to-run scatter, fraction of the thrust (cycled over the trials)."""
TRIALS = 150
BAND = 0.999


def steady_points(rng: np.random.Generator, n_runs: int, noise: float) -> tuple[np.ndarray, ...]:
    """``(|dPWM| (us), dv (V), thrust (N))`` of ``n_runs`` runs per point (module docstring)."""
    rows = []
    for dv in DV:
        k, e, n = TRUTH.at(dv)
        for x in OFFSETS_US:
            thrust = k * ((x - e) / 100.0) ** n
            rows.extend((x, dv, thrust * (1.0 + rng.normal(0.0, noise))) for _ in range(n_runs))
    return tuple(np.array(c) for c in zip(*rows, strict=True))


@pytest.mark.parametrize("n_runs", [2, 3])
def test_thruster_map_intervals_cover_at_95_percent_and_keep_good_points(n_runs: int) -> None:
    """Each coefficient's 95 % interval covers the truth in a binomially consistent share of 150 trials; at most
    the 99.9 % quantile of Binomial(150, 0.01) fits drop a point."""
    rng = np.random.default_rng(16_600 + n_runs)
    covered = np.zeros(TRUTH_VECTOR.size, dtype=int)
    dropped = 0
    for k in range(TRIALS):
        x, dv, y = steady_points(rng, n_runs, NOISES[k % len(NOISES)])
        fit = fit_direction(x, dv, y, direction="forward", quantity="thrust", degree=2).fit
        covered += (fit.ci_low <= TRUTH_VECTOR) & (TRUTH_VECTOR <= fit.ci_high)
        dropped += bool(fit.exclusions)
    lo, hi = stats.binom.interval(BAND, TRIALS, 0.95)
    assert np.all((covered >= lo) & (covered <= hi)), (covered, (lo, hi))
    assert dropped <= stats.binom.ppf(BAND, TRIALS, 0.01), dropped


def test_repeated_rows_are_fused_into_one_point_each() -> None:
    """Two runs per point: the fit sees one point per (PWM, voltage) with the runs' scatter as pure error
    (30 points, 30 pure-error degrees of freedom); one run per point stays the plain fit (no pure error)."""
    rng = np.random.default_rng(1603)
    x, dv, y = steady_points(rng, 2, 0.03)
    fit = fit_direction(x, dv, y, direction="forward", quantity="thrust", degree=2).fit
    assert fit.y.size == OFFSETS_US.size * len(DV) and fit.pure_error_dof == OFFSETS_US.size * len(DV)
    single = fit_direction(x[::2], dv[::2], y[::2], direction="forward", quantity="thrust", degree=2).fit
    assert single.y.size == OFFSETS_US.size * len(DV) and single.pure_error_dof == 0
