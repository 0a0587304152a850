"""Similarity of two time series: DTW, Pearson R, MSE and peak-to-peak measures (spec 04).

Dynamic time warping (spec 04, "Similarity of two time series") uses the local cost
``delta(i, j) = (x_i - y_j)^2`` and the accumulated cost
``gamma(i, j) = delta(i, j) + min(gamma(i-1, j), gamma(i-1, j-1), gamma(i, j-1))`` over a monotone, continuous
path from ``(0, 0)`` to ``(n-1, m-1)``, optionally inside the window ``|i - j| <= eps``. The computation is
``dtaidistance.dtw.warping_path_fast`` (C implementation; its Hirschberg low-memory variant for long series),
which returns the optimal path. dtaidistance's own distance is ``sqrt(gamma(n-1, m-1))``, the square root of
the summed squared costs along that path; murkit reports the same value as ``distance``, recomputed from the
path (the low-memory variant does not return it). It grows with the path length and is *not* the source's
mean distance. The source's ``mu`` is obtained from the optimal path
itself: ``mu = (1/L) sum_{(i, j) in path} |x_i - y_j|``, the mean absolute difference of the warped pairs, in
the signal's unit.

dtaidistance's ``window=w`` admits ``|i - j| < w`` (for equal lengths), so spec 04's ``eps`` is passed as
``w = eps + 1``; ``eps = 0`` is the plain pointwise comparison. For unequal lengths dtaidistance widens the
band by ``|n - m|`` on the longer series' side so that the end corner stays reachable. The work is the number
of cells inside the window (:func:`dtw_cells`): ``n m`` without one, about ``n (2 eps + 1)`` with one, so a
window fixed in samples makes DTW linear in the series' length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dtaidistance import dtw as _dtw
from scipy.signal import find_peaks

from murkit.errors import DataError

LOWMEM_CELLS: int = 1 << 25
"""Above this many cost-matrix cells inside the window (256 MB of doubles), DTW uses dtaidistance's
low-memory path search (Hirschberg: memory linear in the series, about five times the time), so the memory
of a comparison is bounded whatever the series' length and window. The default 2 s window at 5 ms over
40,000 samples (32 million cells) stays below it, on the fast path."""

ZERO_VARIANCE_RTOL: float = 1e-12
"""A signal whose spread is below this fraction of its magnitude has no variance (floating-point constant)."""

DEFAULT_PROMINENCE_FRACTION: float = 0.25
"""Default minimum prominence of a peak, as a fraction of the signal's range: rejects the noise ripple of
velocities estimated from a tracker (a few % of the range), keeps oscillations of a quarter of the range."""


def _series(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise DataError(f"expected a non-empty 1-D series, got shape {a.shape}", key=name)
    if not np.all(np.isfinite(a)):
        raise DataError(
            f"series has NaN or infinite values (first at index {int(np.argmax(~np.isfinite(a)))})", key=name
        )
    return a


@dataclass(frozen=True, kw_only=True, slots=True)
class DtwResult:
    """Result of :func:`dtw`.

    Parameters
    ----------
    distance : float
        ``sqrt(gamma(n-1, m-1))``: root of the summed squared costs along the optimal path (dtaidistance's
        value), signal unit.
    mean_distance : float
        The source's ``mu``: mean ``|x_i - y_j|`` over the optimal path, signal unit.
    path : (L, 2) int array
        Optimal warping path, pairs ``(i, j)`` from ``(0, 0)`` to ``(n-1, m-1)``.
    window : int or None
        The window ``eps`` in samples (None: unconstrained).
    """

    distance: float
    mean_distance: float
    path: np.ndarray
    window: int | None

    @property
    def path_length(self) -> int:
        """Number of pairs ``L`` on the path."""
        return int(self.path.shape[0])


def dtw_cells(n: int, m: int, window: int | None) -> int:
    """Cost-matrix cells DTW evaluates for series of ``n`` and ``m`` samples inside the window ``eps``.

    Parameters
    ----------
    n, m : int
        Series lengths.
    window : int or None
        ``eps`` in samples (None: every cell).

    Returns
    -------
    int
        ``n m`` without a window, else ``n`` times the band width ``min(m, 2 eps + 1 + |n - m|)``.
    """
    if window is None:
        return n * m
    return n * min(m, 2 * int(window) + 1 + abs(n - m))


def dtw(x: np.ndarray, y: np.ndarray, *, window: int | None = None) -> DtwResult:
    """Dynamic time warping of two series with the mean warped distance ``mu`` (spec 04).

    Parameters
    ----------
    x : (n,) array
        First series (e.g. simulated), any unit.
    y : (m,) array
        Second series (e.g. measured), same unit.
    window : int, optional
        Warping window ``eps`` in samples, ``|i - j| <= eps`` (>= 0). None: no window.

    Returns
    -------
    DtwResult
        Distance, ``mu`` and the path.

    Raises
    ------
    DataError
        If a series is empty or has NaN, or the window is negative.
    """
    a = _series(x, "x")
    b = _series(y, "y")
    kwargs: dict[str, object] = {}
    if window is not None:
        if window < 0:
            raise DataError(f"the DTW window must be >= 0 samples, got {window}", key="window")
        kwargs["window"] = int(window) + 1
    lowmem = dtw_cells(a.size, b.size, window) > LOWMEM_CELLS
    path_list = _dtw.warping_path_fast(a, b, use_lowmem=lowmem, **kwargs)
    path = np.asarray(path_list, dtype=int).reshape(-1, 2)
    diff = a[path[:, 0]] - b[path[:, 1]]
    # gamma(n-1, m-1) is the sum of the local costs along the optimal path
    distance = float(np.sqrt(np.sum(diff**2)))
    return DtwResult(distance=distance, mean_distance=float(np.mean(np.abs(diff))), path=path, window=window)


@dataclass(frozen=True, kw_only=True, slots=True)
class PearsonResult:
    """Pearson correlation of two signals, or the reason it is undefined (spec 04).

    Parameters
    ----------
    r : float or None
        The correlation coefficient in [-1, 1]; None when undefined.
    undefined_reason : str or None
        Why ``r`` is undefined (a signal has no variance); None when defined.
    """

    r: float | None
    undefined_reason: str | None = None

    @property
    def defined(self) -> bool:
        """Whether ``r`` is defined."""
        return self.r is not None

    def __str__(self) -> str:
        return f"{self.r:.4f}" if self.r is not None else "undefined"


def _has_no_variance(a: np.ndarray) -> bool:
    spread = float(np.max(a) - np.min(a))
    return spread <= ZERO_VARIANCE_RTOL * max(1.0, float(np.max(np.abs(a))))


def pearson(x: np.ndarray, y: np.ndarray) -> PearsonResult:
    """Pearson correlation ``R = sum(dx dy) / sqrt(sum(dx^2) sum(dy^2))`` of paired samples (spec 04).

    Parameters
    ----------
    x, y : (n,) arrays
        Paired samples (same grid), same length.

    Returns
    -------
    PearsonResult
        ``r``, or undefined (``r`` is None, with the reason) when a signal has no variance.

    Raises
    ------
    DataError
        If the lengths differ or a series has NaN.
    """
    a = _series(x, "x")
    b = _series(y, "y")
    if a.size != b.size:
        raise DataError(f"Pearson R needs paired samples, got {a.size} and {b.size}", key="y")
    if a.size < 2:
        return PearsonResult(r=None, undefined_reason="fewer than 2 samples")
    constant = [name for name, s in (("first", a), ("second", b)) if _has_no_variance(s)]
    if constant:
        return PearsonResult(r=None, undefined_reason=f"the {' and '.join(constant)} signal has no variance")
    da, db = a - a.mean(), b - b.mean()
    r = float(np.dot(da, db) / np.sqrt(np.dot(da, da) * np.dot(db, db)))
    return PearsonResult(r=float(np.clip(r, -1.0, 1.0)))


def mse(x: np.ndarray, y: np.ndarray) -> float:
    """Mean squared error ``(1/n) sum (x_k - y_k)^2`` without warping (spec 04), signal unit squared.

    Parameters
    ----------
    x, y : (n,) arrays
        Paired samples on one grid.

    Returns
    -------
    float
        The MSE.
    """
    a = _series(x, "x")
    b = _series(y, "y")
    if a.size != b.size:
        raise DataError(f"MSE needs paired samples, got {a.size} and {b.size}", key="y")
    return float(np.mean((a - b) ** 2))


@dataclass(frozen=True, kw_only=True, slots=True)
class PeakToPeak:
    """Peak-to-peak measures of an oscillating signal (spec 04).

    Parameters
    ----------
    amplitudes : (K,) array
        Heights between successive extrema (a maximum and the adjacent minimum), signal unit.
    periods : (J,) array
        Time between successive maxima, s.
    peak_times : (P,) array
        Times of the maxima, s.
    """

    amplitudes: np.ndarray
    periods: np.ndarray
    peak_times: np.ndarray

    @property
    def mean_amplitude(self) -> float | None:
        """Mean peak-to-peak height, signal unit (None without a max/min pair)."""
        return float(np.mean(self.amplitudes)) if self.amplitudes.size else None

    @property
    def mean_period(self) -> float | None:
        """Mean time between successive maxima, s (None with fewer than two maxima)."""
        return float(np.mean(self.periods)) if self.periods.size else None

    @property
    def oscillating(self) -> bool:
        """Whether at least one maximum-minimum pair was found."""
        return bool(self.amplitudes.size)


def peak_to_peak(t: np.ndarray, x: np.ndarray, *, min_prominence: float | None = None) -> PeakToPeak:
    """Peak-to-peak heights and periods of an oscillating signal (spec 04, "plain error measures").

    Maxima and minima are found with ``scipy.signal.find_peaks`` and a minimum prominence; the extrema are
    merged in time order and alternated (of two consecutive maxima the higher is kept, of two minima the
    lower), then ``amplitudes = |x(e_{k+1}) - x(e_k)|`` and ``periods = diff(t(maxima))``.

    Parameters
    ----------
    t : (n,) array
        Sample times, s.
    x : (n,) array
        Signal.
    min_prominence : float, optional
        Smallest prominence of an extremum, signal unit. Default: 25 % of the signal's range.

    Returns
    -------
    PeakToPeak
        Heights, periods and peak times (empty arrays when the signal does not oscillate).
    """
    a = _series(x, "x")
    tt = np.asarray(t, dtype=float)
    span = float(np.max(a) - np.min(a)) if a.size else 0.0
    prom = DEFAULT_PROMINENCE_FRACTION * span if min_prominence is None else float(min_prominence)
    empty = np.zeros(0)
    if span == 0.0 or a.size < 3:
        return PeakToPeak(amplitudes=empty, periods=empty, peak_times=empty)
    maxima, _ = find_peaks(a, prominence=prom)
    minima, _ = find_peaks(-a, prominence=prom)
    events = sorted([(int(i), 1) for i in maxima] + [(int(i), -1) for i in minima])
    alternating: list[tuple[int, int]] = []
    for idx, sign in events:
        if alternating and alternating[-1][1] == sign:
            prev = alternating[-1][0]
            if sign * a[idx] > sign * a[prev]:
                alternating[-1] = (idx, sign)
            continue
        alternating.append((idx, sign))
    values = np.array([a[i] for i, _ in alternating])
    peaks = np.array([i for i, s in alternating if s == 1], dtype=int)
    amplitudes = np.abs(np.diff(values)) if values.size >= 2 else empty
    return PeakToPeak(amplitudes=amplitudes, periods=np.diff(tt[peaks]), peak_times=tt[peaks])
