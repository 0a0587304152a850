"""Steady-segment extraction (spec 03, identification step 1): filters against their analytic responses,
plateau detection against synthetic steps whose plateau is known."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.sysid.steady import (
    NoSteadySegmentError,
    butterworth_lowpass,
    drop_settling,
    find_steady_segment,
    moving_mean,
    robust_noise_sigma,
    set_speed_mask,
)

FS = 20.0
CUTOFF = 2.0
GAIN_TOL = 2e-3
"""Measured sinusoid gain vs the analytic one: edge transients are cut off, so only round-off and the finite
least-squares amplitude fit remain."""
EXACT_TOL = 1e-12
"""Noise-free plateau statistics: round-off only."""
SIGMA_REL_TOL = 0.03
"""Robust noise estimate on 20000 samples: its standard error is about 1 %, so 3 % is a 3-sigma bound."""


def _amplitude(t: np.ndarray, y: np.ndarray, f: float) -> float:
    A = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    a, b = np.linalg.lstsq(A, y, rcond=None)[0]
    return float(np.hypot(a, b))


@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 3.0, 4.0])
def test_zero_phase_butterworth_gain_matches_the_bilinear_butterworth_formula(f: float) -> None:
    """Forward-backward 6th-order Butterworth: gain ``1 / (1 + (tan(pi f/fs) / tan(pi fc/fs))^12)``, no phase."""
    t = np.arange(0.0, 200.0, 1.0 / FS)
    y = np.sin(2 * np.pi * f * t)
    out = butterworth_lowpass(y, FS, CUTOFF)
    mid = slice(400, -400)
    ratio = np.tan(np.pi * f / FS) / np.tan(np.pi * CUTOFF / FS)
    expected = 1.0 / (1.0 + ratio**12)
    assert _amplitude(t[mid], out[mid], f) == pytest.approx(expected, abs=GAIN_TOL)
    # zero phase: the output is in phase with the input (its cosine component vanishes)
    A = np.column_stack([np.sin(2 * np.pi * f * t[mid]), np.cos(2 * np.pi * f * t[mid])])
    _, b = np.linalg.lstsq(A, out[mid], rcond=None)[0]
    assert abs(b) < GAIN_TOL


def test_moving_mean_hand_case() -> None:
    """Centred 3-sample mean of 1..5, edges averaged over the samples available (hand computation)."""
    np.testing.assert_allclose(
        moving_mean(np.array([1.0, 2, 3, 4, 5]), 3), [1.5, 2, 3, 4, 4.5], rtol=0, atol=EXACT_TOL
    )


def test_robust_noise_sigma_of_white_noise_on_a_slow_signal() -> None:
    """MAD of differences recovers the white-noise sigma under a slow ramp and sinusoid."""
    rng = np.random.default_rng(11)
    t = np.arange(20000) / FS
    y = 0.05 * t + np.sin(0.2 * t) + 0.7 * rng.standard_normal(t.size)
    assert robust_noise_sigma(y) == pytest.approx(0.7, rel=SIGMA_REL_TOL)


def _step(noise: float, seed: int = 5, spike: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """0 until 1 s, raised-cosine rise to 10 over 0.5 s, plateau until 8 s, fall to 0 over 0.5 s, 0 to 12 s."""
    t = np.arange(0.0, 12.0, 1.0 / FS)
    up = 0.5 * (1 - np.cos(np.pi * np.clip((t - 1.0) / 0.5, 0, 1)))
    down = 0.5 * (1 - np.cos(np.pi * np.clip((t - 8.0) / 0.5, 0, 1)))
    y = 10.0 * (up - down)
    rng = np.random.default_rng(seed)
    y = y + noise * rng.standard_normal(t.size)
    if spike:
        y[int(6.0 * FS)] += spike
    return t, y


def test_plateau_of_an_exact_step_is_found_and_reduced_exactly() -> None:
    """Noise-free step: the segment lies inside the true plateau [1.5, 8] s and its mean is the level exactly."""
    t, y = _step(noise=0.0)
    seg = find_steady_segment(t, y)
    assert 1.5 <= seg.t_start and seg.t_end <= 8.0
    assert seg.t_end - seg.t_start >= 4.0
    assert seg.mean == pytest.approx(10.0, abs=EXACT_TOL)
    assert seg.variance == pytest.approx(0.0, abs=EXACT_TOL)


def test_plateau_of_a_noisy_step_is_found_and_its_mean_is_within_four_standard_errors() -> None:
    """Noisy step (sigma 0.3): segment inside [1.5, 8] s covering most of it; mean within 4 sigma/sqrt(n)."""
    t, y = _step(noise=0.3)
    seg = find_steady_segment(t, y)
    assert 1.5 <= seg.t_start <= 3.0 and 6.8 <= seg.t_end <= 8.0
    assert abs(seg.mean - 10.0) <= 4.0 * 0.3 / np.sqrt(seg.n)
    assert seg.variance == pytest.approx(0.09, rel=0.3)  # chi-square with ~100 dof: +-30 % is > 2 sigma
    assert seg.var_of_mean == pytest.approx(seg.variance / seg.n)


def test_a_spike_is_flagged_and_left_out_of_the_statistics() -> None:
    """A +50 one-sample spike on the plateau is counted and does not move the mean beyond its noise."""
    t, y = _step(noise=0.3, spike=50.0)
    seg = find_steady_segment(t, y)
    assert seg.n_spikes == 1
    assert abs(seg.mean - 10.0) <= 4.0 * 0.3 / np.sqrt(seg.n)


def test_a_ramp_has_no_steady_segment() -> None:
    """A signal that never settles gives NoSteadySegmentError, not a made-up plateau."""
    t = np.arange(0.0, 12.0, 1.0 / FS)
    with pytest.raises(NoSteadySegmentError):
        find_steady_segment(t, 1.0 + 2.0 * t)


def test_where_restricts_the_plateau() -> None:
    """With the allowed samples restricted to the rest after 8.5 s, the zero level is found instead."""
    t, y = _step(noise=0.0)
    seg = find_steady_segment(t, y, where=t >= 8.5)
    assert seg.t_start >= 8.5 and seg.mean == pytest.approx(0.0, abs=EXACT_TOL)


def test_drop_settling_hand_case() -> None:
    """Each contiguous True run loses its first 1.5 s (hand-worked on a 1 s grid)."""
    t = np.arange(10.0)
    mask = np.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 0], dtype=bool)
    expected = np.array([0, 0, 0, 1, 0, 0, 0, 1, 1, 0], dtype=bool)
    np.testing.assert_array_equal(drop_settling(t, mask, 1.5), expected)


def test_set_speed_mask_marks_the_hold_of_a_trapezoidal_profile() -> None:
    """Ramp 0 -> 0.5 m/s over 1 s, hold 5 s, ramp down: the mask is the hold, shrunk by at most the smoothing."""
    t = np.arange(0.0, 8.0, 1.0 / FS)
    u = np.interp(t, [0, 1, 6, 7, 8], [0, 0.5, 0.5, 0, 0])
    mask = set_speed_mask(t, u)
    assert not mask[t < 0.7].any() and not mask[t > 6.3].any()
    assert mask[(t >= 1.3) & (t <= 5.7)].all()
