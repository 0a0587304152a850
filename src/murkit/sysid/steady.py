"""Steady-segment extraction from a force time series (spec 03, identification step 1).

A towing run holds the carriage at the imposed speed for a while; the force there is stationary with roughly
Gaussian noise. The source low-passed the load-cell signals with a 6th-order Butterworth filter and a moving
mean before taking plateaus; this module does the same and finds the plateau automatically:

1. **Despike** (Hampel rule): a sample further than ``spike_sigma`` noise standard deviations (step 3's
   estimate) from a running median (5 samples) is a spike; it is replaced by the median for filtering and left
   out of the statistics.
2. **Smooth**: zero-phase 6th-order Butterworth low-pass (``scipy.signal.sosfiltfilt``, cut-off
   ``cutoff_hz``), then a centred moving mean over ``mean_window_s``.
3. **Noise level**: ``sigma = 1.4826 MAD(diff y) / sqrt(2)`` (robust; the slow signal cancels in the
   differences). The smoothed signal's noise is ``sigma_f = sigma ||h||_2`` with ``h`` the impulse response of
   step 2 (exact for white noise).
4. **Plateau**: starting from the median of the smoothed signal over the allowed samples, take the longest
   contiguous run of allowed samples within ``band = max(n_sigma sigma_f, rel_tol |level|, span_tol span)``
   of the level (``span`` the record's peak-to-peak, a floor for a plateau at zero),
   re-centre the level on that run and repeat until the run no longer changes.
5. **Guard**: trim ``guard_s`` (default ``1 / cutoff_hz + mean_window_s / 2``) from both ends, so that the
   filter's memory of the transient does not leak into the raw samples used; the segment must still last
   ``min_duration_s``.
6. **Reduce**: mean ``mu`` and sample variance ``sigma^2`` of the raw (non-spike) samples of the segment;
   ``var_of_mean = sigma^2 / n`` assumes uncorrelated samples (the fits downstream take only relative weights
   from it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal

from murkit.sysid.defaults import DEFAULT_CUTOFF_HZ, DEFAULT_MEAN_WINDOW_S, DEFAULT_MIN_DURATION_S

BUTTERWORTH_ORDER = 6
"""Order of the low-pass filter (spec 03: 6th-order Butterworth)."""
DEFAULT_N_SIGMA = 4.0
"""Half width of the plateau band in standard deviations of the smoothed noise."""
DEFAULT_REL_TOL = 0.02
"""Floor of the band as a fraction of the plateau level (slow hydrodynamic fluctuation, vortex shedding)."""
SPAN_TOL = 1e-3
"""Floor of the band as a fraction of the record's peak-to-peak (a noise-free plateau at level zero)."""
DEFAULT_SPIKE_SIGMA = 6.0
"""Hampel threshold in robust standard deviations."""
MAD_TO_SIGMA = 1.4826
"""Median absolute deviation to standard deviation for Gaussian noise."""
MIN_ADMISSIBLE_S = 0.05
"""A plateau at least this long (after trimming) is named with the ``--min-duration-s`` that admits it, s."""
HAMPEL_KERNEL = 5
"""Running-median length of the despiking rule, samples."""


class NoSteadySegmentError(ValueError):
    """No plateau long enough was found (the message says why)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SteadySegment:
    """A plateau reduced to its statistics.

    Attributes
    ----------
    start, stop : int
        Sample indices of the segment, half-open ``[start, stop)``.
    t_start, t_end : float
        Times of the first and last sample of the segment, s.
    mean : float
        Mean ``mu`` of the raw samples (spikes left out), units of the signal.
    variance : float
        Sample variance ``sigma^2`` of those samples.
    n : int
        Number of samples used.
    var_of_mean : float
        ``variance / n``.
    n_spikes : int
        Samples of the segment left out as spikes.
    noise_sigma : float
        Robust noise standard deviation of the whole record.
    """

    start: int
    stop: int
    t_start: float
    t_end: float
    mean: float
    variance: float
    n: int
    var_of_mean: float
    n_spikes: int
    noise_sigma: float


def sample_rate(t: np.ndarray) -> float:
    """Sample rate ``1 / median(diff t)``, Hz, of a (n,) time vector in s."""
    dt = np.diff(np.asarray(t, dtype=float))
    if dt.size == 0 or not np.median(dt) > 0.0:
        raise ValueError("time must have at least two increasing samples")
    return float(1.0 / np.median(dt))


def butterworth_lowpass(
    y: np.ndarray, fs: float, cutoff_hz: float, order: int = BUTTERWORTH_ORDER
) -> np.ndarray:
    """Zero-phase Butterworth low-pass (forward-backward, second-order sections).

    Parameters
    ----------
    y : (n,) array
        Uniformly sampled signal.
    fs : float
        Sample rate, Hz.
    cutoff_hz : float
        Cut-off frequency, Hz (must be below ``0.9 fs / 2``).
    order : int
        Filter order (6 in spec 03).

    Returns
    -------
    (n,) array
    """
    if not 0.0 < cutoff_hz < 0.45 * fs:
        raise ValueError(
            f"cut-off {cutoff_hz} Hz must be positive and below 0.45 x the sample rate {fs:.4g} Hz"
        )
    sos = signal.butter(order, cutoff_hz, btype="low", fs=fs, output="sos")
    y = np.asarray(y, dtype=float)
    padlen = min(3 * (2 * sos.shape[0] + 1), y.size - 1)
    return np.asarray(signal.sosfiltfilt(sos, y, padlen=padlen))


def moving_mean(y: np.ndarray, window: int) -> np.ndarray:
    """Centred moving mean over ``window`` samples (odd; edges averaged over the samples available).

    Parameters
    ----------
    y : (n,) array
    window : int
        Window length in samples (even values are increased by one).

    Returns
    -------
    (n,) array
    """
    y = np.asarray(y, dtype=float)
    w = max(1, int(window))
    if w % 2 == 0:
        w += 1
    if w == 1:
        return y.copy()
    kernel = np.ones(w)
    num = np.convolve(y, kernel, mode="same")
    den = np.convolve(np.ones_like(y), kernel, mode="same")
    return np.asarray(num / den)


def smooth(
    y: np.ndarray,
    fs: float,
    *,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    mean_window_s: float = DEFAULT_MEAN_WINDOW_S,
    order: int = BUTTERWORTH_ORDER,
) -> np.ndarray:
    """Butterworth low-pass followed by a moving mean (step 2 of the module docstring).

    Parameters
    ----------
    y : (n,) array
    fs : float
        Sample rate, Hz.
    cutoff_hz, mean_window_s, order
        Filter settings.

    Returns
    -------
    (n,) array
    """
    return moving_mean(butterworth_lowpass(y, fs, cutoff_hz, order), round(mean_window_s * fs))


@lru_cache(maxsize=64)
def _smoother_gain(fs: float, cutoff_hz: float, mean_window_s: float, order: int, n: int) -> float:
    """``||h||_2`` of :func:`smooth`'s impulse response (noise gain for white noise)."""
    m = max(n, 64)
    impulse = np.zeros(m)
    impulse[m // 2] = 1.0
    h = smooth(impulse, fs, cutoff_hz=cutoff_hz, mean_window_s=mean_window_s, order=order)
    return float(np.sqrt(np.sum(h**2)))


def robust_noise_sigma(y: np.ndarray) -> float:
    """Noise standard deviation ``1.4826 MAD(diff y) / sqrt(2)`` of a (n,) signal (step 3)."""
    d = np.diff(np.asarray(y, dtype=float))
    if d.size == 0:
        return 0.0
    return float(MAD_TO_SIGMA * np.median(np.abs(d - np.median(d))) / np.sqrt(2.0))


def despike(y: np.ndarray, *, spike_sigma: float = DEFAULT_SPIKE_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """Hampel rule: flag samples far from a running median and replace them by it (step 1).

    Parameters
    ----------
    y : (n,) array
    spike_sigma : float
        Threshold in robust standard deviations.

    Returns
    -------
    cleaned : (n,) array
    is_spike : (n,) bool array
    """
    y = np.asarray(y, dtype=float)
    if y.size < HAMPEL_KERNEL:
        return y.copy(), np.zeros(y.size, dtype=bool)
    med = signal.medfilt(y, HAMPEL_KERNEL)
    med[:2] = np.median(y[:HAMPEL_KERNEL])
    med[-2:] = np.median(y[-HAMPEL_KERNEL:])
    dev = y - med
    sigma = robust_noise_sigma(y)
    if sigma == 0.0:
        return y.copy(), np.zeros(y.size, dtype=bool)
    is_spike = np.abs(dev) > spike_sigma * sigma
    return np.where(is_spike, med, y), is_spike


def _longest_true_run(mask: np.ndarray) -> tuple[int, int]:
    """Half-open bounds of the longest contiguous run of True (``(0, 0)`` if none)."""
    if not mask.any():
        return 0, 0
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    starts, stops = edges[0::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


def find_steady_segment(
    t: np.ndarray,
    y: np.ndarray,
    *,
    where: np.ndarray | None = None,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    mean_window_s: float = DEFAULT_MEAN_WINDOW_S,
    order: int = BUTTERWORTH_ORDER,
    min_duration_s: float = DEFAULT_MIN_DURATION_S,
    n_sigma: float = DEFAULT_N_SIGMA,
    rel_tol: float = DEFAULT_REL_TOL,
    guard_s: float | None = None,
    spike_sigma: float = DEFAULT_SPIKE_SIGMA,
) -> SteadySegment:
    """Find the plateau of a record and reduce it to mean and variance (module docstring, steps 1-6).

    Parameters
    ----------
    t : (n,) array
        Time, s, increasing, uniformly sampled.
    y : (n,) array
        Signal (force N, torque N m, or any other).
    where : (n,) bool array, optional
        Samples allowed in the plateau (e.g. where the carriage is at its set speed, or one PWM step).
    cutoff_hz, mean_window_s, order
        Smoothing settings.
    min_duration_s : float
        Shortest acceptable segment after the guard trim, s.
    n_sigma, rel_tol : float
        Plateau band (step 4).
    guard_s : float, optional
        Trim at both ends, s (default ``1 / cutoff_hz + mean_window_s / 2``).
    spike_sigma : float
        Hampel threshold (step 1).

    Returns
    -------
    SteadySegment

    Raises
    ------
    NoSteadySegmentError
        If no plateau of ``min_duration_s`` is found.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    allowed = np.ones(y.size, dtype=bool) if where is None else np.asarray(where, dtype=bool)
    if not allowed.any():
        raise NoSteadySegmentError("no samples are allowed (e.g. the set speed is never reached)")
    fs = sample_rate(t)
    cleaned, is_spike = despike(y, spike_sigma=spike_sigma)
    y_f = smooth(cleaned, fs, cutoff_hz=cutoff_hz, mean_window_s=mean_window_s, order=order)
    sigma = robust_noise_sigma(cleaned)
    sigma_f = sigma * _smoother_gain(fs, cutoff_hz, mean_window_s, order, y.size)

    level = float(np.median(y_f[allowed]))
    span = float(np.ptp(y_f))
    bounds = (-1, -1)
    for _ in range(50):
        band = max(n_sigma * sigma_f, rel_tol * abs(level), SPAN_TOL * span)
        inside = allowed & (np.abs(y_f - level) <= band)
        new_bounds = _longest_true_run(inside)
        if new_bounds[1] == new_bounds[0]:
            raise NoSteadySegmentError(f"the smoothed signal never stays within {band:.3g} of a level")
        level = float(np.mean(y_f[new_bounds[0] : new_bounds[1]]))
        if new_bounds == bounds:
            break
        bounds = new_bounds

    guard = (1.0 / cutoff_hz + 0.5 * mean_window_s) if guard_s is None else guard_s
    t0, t1 = t[bounds[0]] + guard, t[bounds[1] - 1] - guard
    seg = np.flatnonzero((t >= t0 - 1e-9) & (t <= t1 + 1e-9))
    seg = seg[(seg >= bounds[0]) & (seg < bounds[1])]
    if seg.size < 2 or t[seg[-1]] - t[seg[0]] < min_duration_s - 0.5 / fs:
        duration = max(0.0, t1 - t0)
        admit = math.floor(duration * 100.0) / 100.0
        hint = (
            f" (option --min-duration-s {admit:g} admits it; a higher --cutoff-hz trims less)"
            if admit >= MIN_ADMISSIBLE_S
            else " (a higher --cutoff-hz trims less)"
        )
        raise NoSteadySegmentError(
            f"the longest plateau lasts {duration:.3g} s after trimming {guard:.3g} s at each end; "
            f"need {min_duration_s:.3g} s{hint}"
        )
    start, stop = int(seg[0]), int(seg[-1]) + 1
    keep = ~is_spike[start:stop]
    values = y[start:stop][keep]
    n = int(values.size)
    if n < 2:
        raise NoSteadySegmentError("fewer than two non-spike samples in the plateau")
    variance = float(np.var(values, ddof=1))
    return SteadySegment(
        start=start,
        stop=stop,
        t_start=float(t[start]),
        t_end=float(t[stop - 1]),
        mean=float(np.mean(values)),
        variance=variance,
        n=n,
        var_of_mean=variance / n,
        n_spikes=int((~keep).sum()),
        noise_sigma=sigma,
    )


def set_speed_mask(
    t: np.ndarray,
    speed: np.ndarray,
    *,
    rel_tol: float = 0.02,
    abs_tol: float = 1e-3,
    window_s: float = 0.5,
) -> np.ndarray:
    """Mark the samples where an imposed speed is at its set value.

    The speed is smoothed by a moving mean over ``window_s`` (encoder noise); the set value is the median of
    the smoothed samples above half the largest ``|speed|`` (0 if the run never moves); a sample is at it when
    its smoothed speed is within ``max(rel_tol |set|, abs_tol)``.

    Parameters
    ----------
    t : (n,) array
        Time, s.
    speed : (n,) array
        Measured carriage speed (m/s, or rad/s for a rotating rig).
    rel_tol, abs_tol : float
        Tolerances (fraction, speed units).
    window_s : float
        Smoothing window, s.

    Returns
    -------
    (n,) bool array
    """
    speed = np.asarray(speed, dtype=float)
    if speed.size < 2:
        return np.ones(speed.size, dtype=bool)
    smooth_speed = moving_mean(speed, round(window_s * sample_rate(t)))
    peak = float(np.max(np.abs(smooth_speed)))
    if peak <= abs_tol:
        return np.asarray(np.abs(smooth_speed) <= abs_tol)
    moving = np.abs(smooth_speed) >= 0.5 * peak
    target = float(np.median(smooth_speed[moving]))
    return np.asarray(np.abs(smooth_speed - target) <= max(rel_tol * abs(target), abs_tol))


def drop_settling(t: np.ndarray, mask: np.ndarray, settle_s: float) -> np.ndarray:
    """Drop the first ``settle_s`` seconds of every contiguous run of True in ``mask``.

    Towing-tank practice: the flow around the hull needs a while after the carriage reaches its speed (wake
    build-up); a transient smaller than the noise cannot be seen in one run, so it is cut by time.

    Parameters
    ----------
    t : (n,) array
        Time, s.
    mask : (n,) bool array
    settle_s : float
        Settling time, s (0: unchanged).

    Returns
    -------
    (n,) bool array
    """
    t = np.asarray(t, dtype=float)
    out = np.asarray(mask, dtype=bool).copy()
    if settle_s <= 0.0 or not out.any():
        return out
    padded = np.concatenate([[False], out, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    for start, stop in zip(edges[0::2], edges[1::2], strict=True):
        out[start:stop] &= t[start:stop] >= t[start] + settle_s
    return out
