"""Aligning logs from different clocks on timestamps and resampling them onto one grid (spec 04, "Data logs").

Logged PWM commands (50 Hz) are piecewise constant: they are resampled with a zero-order hold (the command
in force at a grid time is the last one issued at or before it). Poses (200 Hz) are samples of a continuous
motion: they are interpolated linearly, angles after unwrapping. Time must be strictly increasing; anything
else is refused, never sorted silently.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from murkit.errors import DataError
from murkit.validation.kalman import unwrap_finite
from murkit.validation.messages import number

TIME_MATCH_TOL: float = 1e-9
"""Two time stamps closer than this (s) are the same instant (float round-off of grids built from a step)."""


def check_time(t: np.ndarray, *, key: str = "t", file: str | None = None, min_points: int = 2) -> np.ndarray:
    """Check that a time column is finite, strictly increasing and long enough.

    Parameters
    ----------
    t : (N,) array
        Time stamps, s.
    key : str
        Column name used in the error message.
    file : str, optional
        File name used in the error message.
    min_points : int
        Fewest samples accepted.

    Returns
    -------
    (N,) float array
        The time stamps.

    Raises
    ------
    DataError
        Naming the file and column, if the stamps are not finite, not strictly increasing or too few.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise DataError(f"time must be a 1-D column, got shape {t.shape}", file=file, key=key)
    if t.size < min_points:
        raise DataError(f"too few samples: {t.size} (need at least {min_points})", file=file, key=key)
    bad = ~np.isfinite(t)
    if np.any(bad):
        raise DataError(f"time is NaN or infinite at sample {int(np.argmax(bad))}", file=file, key=key)
    step = np.diff(t)
    if np.any(step <= 0.0):
        k = int(np.argmax(step <= 0.0)) + 1
        raise DataError(
            f"time is not strictly increasing at sample {k} ({number(t[k - 1], 's')} then {number(t[k], 's')})",
            file=file,
            key=key,
        )
    return t


def median_step(t: np.ndarray) -> float:
    """Median sampling step of a strictly increasing time column, s."""
    return float(np.median(np.diff(np.asarray(t, dtype=float))))


def common_grid(times: Iterable[np.ndarray], dt: float, *, file: str | None = None) -> np.ndarray:
    """Uniform grid of step ``dt`` over the interval that every stream covers.

    Parameters
    ----------
    times : iterable of (N_i,) arrays
        Strictly increasing time stamps of each stream, s (on one clock).
    dt : float
        Grid step, s.
    file : str, optional
        The file (or files) the streams come from, named in the error message.

    Returns
    -------
    (M,) array
        ``t0 + k dt`` for ``t0 = max_i t_i[0]`` up to ``min_i t_i[-1]``.

    Raises
    ------
    DataError
        If ``dt`` is not positive or the streams overlap for fewer than 2 grid points.
    """
    if not (np.isfinite(dt) and dt > 0.0):
        raise DataError(f"grid step must be positive, got {number(dt, 's')}", key="dt")
    spans = [(float(t[0]), float(t[-1])) for t in times]
    t0 = max(s[0] for s in spans)
    t1 = min(s[1] for s in spans)
    if t1 - t0 < dt * (1.0 - 1e-9):
        raise DataError(
            f"the streams overlap only on [{t0:.6g}, {t1:.6g}] s, less than one grid step of {dt:.6g} s",
            file=file,
            key="t",
        )
    n = int(np.floor((t1 - t0) / dt + 1e-9)) + 1
    return t0 + dt * np.arange(n)


def resample_zoh(t: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Zero-order hold: at each grid time, the last sample at or before it (spec 04, commands).

    Parameters
    ----------
    t : (N,) array
        Strictly increasing sample times, s.
    values : (N,) or (N, k) array
        Held values (e.g. PWM, us).
    grid : (M,) array
        Output times, s.

    Returns
    -------
    (M,) or (M, k) array
        Held values; NaN at grid times before the first sample.
    """
    values = np.asarray(values, dtype=float)
    idx = (
        np.searchsorted(np.asarray(t, dtype=float), np.asarray(grid, dtype=float) + TIME_MATCH_TOL, "right")
        - 1
    )
    out = values[np.clip(idx, 0, None)].copy()
    out[idx < 0] = np.nan
    return out


def resample_linear(
    t: np.ndarray, values: np.ndarray, grid: np.ndarray, *, angle: bool = False, max_gap: float | None = None
) -> np.ndarray:
    """Linear interpolation onto a grid (spec 04, poses); NaN samples are skipped.

    Parameters
    ----------
    t : (N,) array
        Strictly increasing sample times, s.
    values : (N,) array
        Samples (NaN at dropouts).
    grid : (M,) array
        Output times, s, inside ``[t[0], t[-1]]`` (outside: NaN).
    angle : bool
        The values are angles in rad: unwrap before interpolating (the result is continuous, not rewrapped).
    max_gap : float, optional
        Grid times inside a gap between valid samples longer than this (s) become NaN. Default: bridge
        all gaps.

    Returns
    -------
    (M,) array
        Interpolated values.
    """
    t = np.asarray(t, dtype=float)
    grid = np.asarray(grid, dtype=float)
    v = unwrap_finite(values) if angle else np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    if np.count_nonzero(ok) < 2:
        return np.full(grid.shape, np.nan)
    tv, vv = t[ok], v[ok]
    out: np.ndarray = np.interp(grid, tv, vv, left=np.nan, right=np.nan)
    out[(grid < tv[0] - TIME_MATCH_TOL) | (grid > tv[-1] + TIME_MATCH_TOL)] = np.nan
    out[np.abs(grid - tv[0]) <= TIME_MATCH_TOL] = vv[0]
    out[np.abs(grid - tv[-1]) <= TIME_MATCH_TOL] = vv[-1]
    if max_gap is not None:
        k = np.clip(np.searchsorted(tv, grid, "right"), 1, tv.size - 1)
        out[(tv[k] - tv[k - 1]) > max_gap] = np.nan
    return out


def align_commands_and_poses(
    t_cmd: np.ndarray,
    commands: Mapping[str, np.ndarray],
    t_pose: np.ndarray,
    poses: Mapping[str, np.ndarray],
    *,
    dt: float | None = None,
    cmd_clock_offset: float = 0.0,
    angle_columns: Iterable[str] = (),
    max_gap: float | None = None,
    file: str | None = None,
) -> dict[str, np.ndarray]:
    """Put commands (zero-order hold) and poses (linear) on one time grid (spec 04, "Data logs").

    Parameters
    ----------
    t_cmd : (N,) array
        Command time stamps on the command clock, s.
    commands : mapping of name to (N,) array
        Command columns (e.g. ``A.pwm1`` in us).
    t_pose : (M,) array
        Pose time stamps on the pose clock, s.
    poses : mapping of name to (M,) array
        Pose columns (positions m, angles rad).
    dt : float, optional
        Grid step, s. Default: the pose stream's median step.
    cmd_clock_offset : float
        Added to the command stamps to bring them onto the pose clock, s.
    angle_columns : iterable of str
        Pose columns that are angles (unwrapped before interpolation).
    max_gap : float, optional
        Pose gaps longer than this (s) give NaN instead of a bridge (see :func:`resample_linear`).
    file : str, optional
        The log (bag or file) the streams come from, named in every error message.

    Returns
    -------
    dict of str to (K,) array
        ``t`` (the grid, pose clock) and every command and pose column.

    Raises
    ------
    DataError
        If a time column is not strictly increasing, lengths disagree or the streams do not overlap.
    """
    tc = check_time(np.asarray(t_cmd, dtype=float) + cmd_clock_offset, key="t_cmd", file=file)
    tp = check_time(t_pose, key="t_pose", file=file)
    for name, col in commands.items():
        if np.shape(col) != tc.shape:
            raise DataError(
                f"has {np.size(col)} samples but the command time has {tc.size}", file=file, key=name
            )
    for name, col in poses.items():
        if np.shape(col) != tp.shape:
            raise DataError(
                f"has {np.size(col)} samples but the pose time has {tp.size}", file=file, key=name
            )
    grid = common_grid([tc, tp], median_step(tp) if dt is None else dt, file=file)
    angles = set(angle_columns)
    out: dict[str, np.ndarray] = {"t": grid}
    for name, col in commands.items():
        out[name] = resample_zoh(tc, col, grid)
    for name, col in poses.items():
        out[name] = resample_linear(tp, col, grid, angle=name in angles, max_gap=max_gap)
    return out
