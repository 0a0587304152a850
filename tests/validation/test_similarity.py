"""DTW, Pearson R, MSE and peak-to-peak measures (spec 04, "Similarity of two time series")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.validation.similarity import dtw, mse, peak_to_peak, pearson

EXACT_TOL = 1e-12
"""Sums of a few squares of short decimals."""


def _reference_dtw(x, y, eps=None):
    """Independent DTW from spec 04's recurrence: full accumulated-cost matrix and a backtracked path."""
    n, m = len(x), len(y)
    inf = math.inf
    g = [[inf] * m for _ in range(n)]
    for i in range(n):
        for j in range(m):
            if eps is not None and abs(i - j) > eps:
                continue
            d = (x[i] - y[j]) ** 2
            if i == 0 and j == 0:
                g[i][j] = d
                continue
            prev = min(
                g[i - 1][j] if i > 0 else inf,
                g[i - 1][j - 1] if i > 0 and j > 0 else inf,
                g[i][j - 1] if j > 0 else inf,
            )
            g[i][j] = d + prev
    path = [(n - 1, m - 1)]
    i, j = n - 1, m - 1
    while (i, j) != (0, 0):
        cands = [(g[i - 1][j - 1], i - 1, j - 1)] if i > 0 and j > 0 else []
        cands += [(g[i - 1][j], i - 1, j)] if i > 0 else []
        cands += [(g[i][j - 1], i, j - 1)] if j > 0 else []
        _, i, j = min(cands)
        path.append((i, j))
    path.reverse()
    mu = sum(abs(x[a] - y[b]) for a, b in path) / len(path)
    return g[n - 1][m - 1], path, mu


def test_dtw_tiny_case_by_hand():
    """x = [0, 1, 2], y = [0, 2]: delta = [[0, 4], [1, 1], [4, 0]], gamma(2, 1) = 0 + min(1, 1, 5) = 1.

    Either optimal path pairs the differences 0, 1, 0, so the distance is sqrt(1) = 1 and mu = 1/3.
    """
    r = dtw(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0]))
    assert r.distance == pytest.approx(1.0, abs=EXACT_TOL)
    assert r.mean_distance == pytest.approx(1.0 / 3.0, abs=EXACT_TOL)
    assert r.path_length == 3
    assert tuple(r.path[0]) == (0, 0) and tuple(r.path[-1]) == (2, 1)


@pytest.mark.parametrize("eps", [None, 0, 1, 3])
def test_dtw_matches_independent_recurrence(eps):
    """Seeded random series (no ties): gamma(n-1, m-1), the path and mu equal the independent implementation;
    the path is monotone, continuous and inside the window |i - j| <= eps."""
    rng = np.random.default_rng(42)
    x = rng.normal(size=14)
    y = rng.normal(size=14)
    g, path_ref, mu_ref = _reference_dtw(list(x), list(y), eps)
    r = dtw(x, y, window=eps)
    assert r.distance**2 == pytest.approx(g, rel=1e-12)
    assert [tuple(p) for p in r.path] == path_ref
    assert r.mean_distance == pytest.approx(mu_ref, rel=1e-12)
    steps = np.diff(r.path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)
    if eps is not None:
        assert np.all(np.abs(r.path[:, 0] - r.path[:, 1]) <= eps)


def test_dtw_unequal_lengths_match_reference():
    """Unequal lengths without a window: same accumulated cost as the recurrence."""
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=9), rng.normal(size=13)
    g, _, mu_ref = _reference_dtw(list(x), list(y))
    r = dtw(x, y)
    assert r.distance**2 == pytest.approx(g, rel=1e-12)
    assert r.mean_distance == pytest.approx(mu_ref, rel=1e-12)


def test_window_zero_is_pointwise_and_window_limits_warping():
    """eps = 0 is the plain Euclidean comparison; a window narrower than a time shift cannot absorb it."""
    t = np.linspace(0.0, 10.0, 400)
    x = np.sin(t) * np.exp(-0.1 * t)
    y = np.roll(x, 15)
    y[:15] = x[0]
    plain = np.linalg.norm(x - y)
    assert dtw(x, y, window=0).distance == pytest.approx(plain, rel=1e-12)
    narrow, wide = dtw(x, y, window=5), dtw(x, y, window=30)
    assert wide.distance < narrow.distance < plain


def test_time_shifted_copy_far_below_euclidean():
    """A speed pulse and a copy delayed by 0.5 s (both at rest at the ends): DTW absorbs the shift, the plain
    Euclidean distance does not."""
    t = np.arange(0.0, 12.0, 0.02)

    def signal(s):
        return 0.4 * np.exp(-(((s - 5.0) / 1.2) ** 2)) + 0.1 * np.exp(-(((s - 7.5) / 0.6) ** 2))

    x, y = signal(t), signal(t - 0.5)
    r = dtw(x, y)
    euclid = np.linalg.norm(x - y)
    assert r.distance < 0.1 * euclid
    assert r.mean_distance < 0.1 * np.mean(np.abs(x - y))


def test_pearson_known_cases_and_undefined():
    """R = 1 for an affine increasing copy, -1 for a mirrored one; [1,2,3] vs [1,3,2] gives 1/2 by hand
    (sum dx dy = 1, sum dx^2 = sum dy^2 = 2); a constant signal makes R undefined, not NaN."""
    x = np.array([0.0, 1.0, 4.0, 2.0, -1.0])
    assert pearson(x, 2.0 * x + 3.0).r == pytest.approx(1.0, abs=EXACT_TOL)
    assert pearson(x, -x).r == pytest.approx(-1.0, abs=EXACT_TOL)
    assert pearson(np.array([1.0, 2.0, 3.0]), np.array([1.0, 3.0, 2.0])).r == pytest.approx(
        0.5, abs=EXACT_TOL
    )
    undefined = pearson(x, np.full(5, 1500.0))
    assert undefined.r is None and not undefined.defined
    assert "variance" in undefined.undefined_reason and "second" in undefined.undefined_reason
    assert str(undefined) == "undefined"
    with pytest.raises(DataError):
        pearson(x, x[:3])


def test_mse_by_hand():
    """MSE of [0, 1, 2] vs [1, 1, 0] is (1 + 0 + 4) / 3."""
    assert mse(np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 0.0])) == pytest.approx(
        5.0 / 3.0, abs=EXACT_TOL
    )
    with pytest.raises(DataError):
        mse(np.array([0.0, np.nan]), np.array([0.0, 1.0]))


def test_peak_to_peak_of_a_noisy_sine():
    """A sine of amplitude 0.2 and period 2 s with small noise: heights ~0.4, periods ~2 s (analytic)."""
    t = np.arange(0.0, 10.0, 0.01)
    rng = np.random.default_rng(9)
    x = 0.2 * np.sin(np.pi * t) + rng.normal(0.0, 0.002, t.size)
    p = peak_to_peak(t, x)
    assert p.oscillating and p.peak_times.size == 5
    assert p.mean_amplitude == pytest.approx(0.4, abs=0.01)  # noise of 0.002 on each extremum
    assert p.mean_period == pytest.approx(2.0, abs=0.02)  # two samples of timing jitter
    flat = peak_to_peak(t, 0.3 * t)
    assert not flat.oscillating and flat.mean_amplitude is None and flat.mean_period is None


def test_low_memory_path_search_gives_the_same_result(monkeypatch):
    """Long series use dtaidistance's Hirschberg variant: forced on a small case, it matches the recurrence
    (same accumulated cost and mu; the path may differ only where two paths cost the same)."""
    import murkit.validation.similarity as sim

    monkeypatch.setattr(sim, "LOWMEM_CELLS", 0)
    rng = np.random.default_rng(8)
    x, y = rng.normal(size=40), rng.normal(size=40)
    for eps in (None, 4):
        g, _, mu_ref = _reference_dtw(list(x), list(y), eps)
        r = sim.dtw(x, y, window=eps)
        assert r.distance**2 == pytest.approx(g, rel=1e-12)
        assert r.mean_distance == pytest.approx(mu_ref, rel=1e-12)
