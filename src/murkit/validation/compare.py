"""Scoring a simulated run against a measured one (spec 04, "Similarity of two time series").

Both runs are given as result-folder columns (spec 00). For each requested signal, both series are resampled
linearly onto one uniform grid over the interval both runs cover (angles unwrapped, and the measured angle
shifted by a whole number of turns to start next to the simulated one), then scored with the DTW mean warped
distance ``mu`` (optionally inside a window), Pearson R (or "undefined"), the MSE and peak-to-peak measures.

Signals are column names ``<module>.<field>``; ``<module>.speed`` is the derived planar speed
``sqrt(u^2 + v^2)``. DTW is neither scale- nor rotation-invariant, so by default headings, speeds and rates
are compared, not raw positions (spec 04). A measured run that has a tracked pose (``x``, ``y``, ``yaw``) but
no velocities gets ``u``, ``v``, ``r`` estimated with the RTS smoother of :mod:`murkit.validation.kalman`, and
simulated output can be moved to the tracker's marker first (:mod:`murkit.validation.markers`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from murkit.errors import DataError
from murkit.validation.align import check_time, common_grid, median_step, resample_linear
from murkit.validation.kalman import HEADING_NOISE, POSITION_NOISE, KinematicNoise, estimate_planar_motion
from murkit.validation.markers import marker_columns
from murkit.validation.messages import number, printable
from murkit.validation.readers import column_unit
from murkit.validation.similarity import (
    DtwResult,
    PeakToPeak,
    PearsonResult,
    dtw,
    dtw_cells,
    mse,
    peak_to_peak,
    pearson,
)

SPEED_FIELD: str = "speed"
"""Derived planar speed ``sqrt(u^2 + v^2)``, m/s."""

ANGLE_FIELDS: tuple[str, ...] = ("roll", "pitch", "yaw")
"""Fields that are angles (unwrapped before resampling)."""

DEFAULT_FIELDS: tuple[str, ...] = ("roll", "pitch", "yaw", "u", "v", "w", SPEED_FIELD, "p", "q", "r")
"""Fields compared when no signals are named: attitudes, speeds and rates, never raw positions (spec 04)."""

ESTIMATED_FIELDS: tuple[str, ...] = ("u", "v", "r")
"""Fields that can be estimated from a tracked planar pose ``x, y, yaw``."""

MIN_GRID_POINTS: int = 3
"""Fewest common grid points a comparison needs."""

DEFAULT_WINDOW_S: float = 2.0
"""DTW warping window used when none is given, s (Sakoe–Chiba band ``|t_i - t_j| <= 2 s``). A simulated and
a measured run of the same manoeuvre are out of step by a fraction of a second to a second (thruster lag,
a start detected late); a band of 2 s admits that and keeps the work linear in the run's length (40,000
samples at 5 ms: 32 million cells instead of 1.6 billion). Runs shorter than the band are compared without
one (``window`` is then None). ``window_s=None`` asks for the unconstrained DTW explicitly."""

PROGRESS_CELLS: int = 20_000_000
"""Comparisons whose DTW evaluates more cost-matrix cells than this (a second or more) show a progress bar
when asked to (``progress=True``; the command line does on a terminal)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SignalComparison:
    """Scores of one signal (spec 04).

    Parameters
    ----------
    signal : str
        Column name ``<module>.<field>``.
    unit : str
        Unit of the signal (``mu`` has it; the MSE has its square).
    dtw : DtwResult
        DTW distance, mean warped distance ``mu`` and path.
    pearson : PearsonResult
        Pearson R or "undefined".
    mse : float
        Mean squared error without warping, unit^2.
    peak_to_peak_sim, peak_to_peak_measured : PeakToPeak
        Peak-to-peak heights and periods of each series.
    sim, measured : (M,) arrays
        The two series on the common grid.
    """

    signal: str
    unit: str
    dtw: DtwResult
    pearson: PearsonResult
    mse: float
    peak_to_peak_sim: PeakToPeak
    peak_to_peak_measured: PeakToPeak
    sim: np.ndarray
    measured: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready scores (no series; ``pearson_r`` is null when undefined, with the reason)."""

        def p2p(p: PeakToPeak) -> dict[str, Any]:
            return {
                "oscillating": p.oscillating,
                "n_maxima": int(p.peak_times.size),
                "mean_amplitude": p.mean_amplitude,
                "mean_period_s": p.mean_period,
            }

        return {
            "unit": self.unit,
            "dtw_mean_distance": self.dtw.mean_distance,
            "dtw_distance": self.dtw.distance,
            "dtw_path_length": self.dtw.path_length,
            "pearson_r": self.pearson.r,
            "pearson": str(self.pearson)
            if self.pearson.defined
            else f"undefined: {self.pearson.undefined_reason}",
            "mse": self.mse,
            "rmse": float(np.sqrt(self.mse)),
            "peak_to_peak": {"sim": p2p(self.peak_to_peak_sim), "measured": p2p(self.peak_to_peak_measured)},
        }


@dataclass(frozen=True, kw_only=True, slots=True)
class Comparison:
    """Result of :func:`compare_runs`.

    Parameters
    ----------
    t : (M,) array
        Common time grid, s (the simulated run's clock).
    dt : float
        Grid step, s.
    window : int or None
        DTW window ``eps`` in grid samples (None: unconstrained).
    signals : tuple of SignalComparison
        Per-signal scores, in the requested order.
    estimated : tuple of str
        Measured columns that were estimated from the tracked pose.
    measured_time_shift : float
        Added to the measured time stamps, s.
    marker_offsets : dict of str to (3,) tuple
        Marker offsets (body frame, m) the simulated modules were moved by.
    """

    t: np.ndarray
    dt: float
    window: int | None
    signals: tuple[SignalComparison, ...]
    estimated: tuple[str, ...]
    measured_time_shift: float
    marker_offsets: dict[str, tuple[float, float, float]]

    def signal(self, name: str) -> SignalComparison:
        """Return the scores of one signal by name."""
        for s in self.signals:
            if s.signal == name:
                return s
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary of the comparison (``comparison.json``)."""
        return {
            "grid": {
                "t_start": float(self.t[0]),
                "t_end": float(self.t[-1]),
                "dt": self.dt,
                "n": int(self.t.size),
            },
            "dtw_window_samples": self.window,
            "dtw_window_s": None if self.window is None else self.window * self.dt,
            "measured_time_shift_s": self.measured_time_shift,
            "estimated_from_poses": list(self.estimated),
            "marker_offsets_m": {k: list(v) for k, v in self.marker_offsets.items()},
            "signals": {s.signal: s.to_dict() for s in self.signals},
        }


def _split(signal: str) -> tuple[str, str]:
    if "." not in signal:
        raise DataError("a signal is named '<module>.<field>' (e.g. A.yaw, A.speed)", key=signal)
    module, field = signal.rsplit(".", 1)
    return module, field


def _modules(columns: Mapping[str, np.ndarray]) -> list[str]:
    seen: dict[str, None] = {}
    for c in columns:
        if "." in c:
            seen.setdefault(c.rsplit(".", 1)[0], None)
    return list(seen)


def _can_estimate(columns: Mapping[str, np.ndarray], module: str) -> bool:
    return all(f"{module}.{f}" in columns for f in ("x", "y", "yaw"))


def _available(columns: Mapping[str, np.ndarray], estimate: bool) -> set[str]:
    names = set(columns)
    for m in _modules(columns):
        if estimate and _can_estimate(columns, m):
            names.update(f"{m}.{f}" for f in ESTIMATED_FIELDS)
        if f"{m}.u" in names and f"{m}.v" in names:
            names.add(f"{m}.{SPEED_FIELD}")
    return names


def default_signals(
    sim: Mapping[str, np.ndarray], measured: Mapping[str, np.ndarray], *, estimate_velocities: bool = True
) -> list[str]:
    """Signals compared when none are named: :data:`DEFAULT_FIELDS` present (or derivable) in both runs.

    Parameters
    ----------
    sim, measured : mapping of column name to (N,) array
        The two runs' columns.
    estimate_velocities : bool
        Count velocities the measured run's pose can give (see :func:`compare_runs`).

    Returns
    -------
    list of str
        Signal names, in the simulated run's module order and :data:`DEFAULT_FIELDS` order.
    """
    both = _available(sim, False) & _available(measured, estimate_velocities)
    return [f"{m}.{f}" for m in _modules(sim) for f in DEFAULT_FIELDS if f"{m}.{f}" in both]


def _with_estimates(
    columns: Mapping[str, np.ndarray],
    needed: Sequence[str],
    position_noise: KinematicNoise,
    heading_noise: KinematicNoise,
) -> tuple[dict[str, np.ndarray], list[str]]:
    out = dict(columns)
    estimated: list[str] = []
    for m in _modules(columns):
        want = set()
        for f in ESTIMATED_FIELDS:
            name = f"{m}.{f}"
            if name not in columns and (name in needed or (f != "r" and f"{m}.{SPEED_FIELD}" in needed)):
                want.add(f)
        if not want or not _can_estimate(columns, m):
            continue
        est = estimate_planar_motion(
            out["t"], out[f"{m}.x"], out[f"{m}.y"], out[f"{m}.yaw"],
            position_noise=position_noise, heading_noise=heading_noise,
        )  # fmt: skip
        for f in ESTIMATED_FIELDS:
            if f in want:
                out[f"{m}.{f}"] = est[f]
                estimated.append(f"{m}.{f}")
    return out, estimated


def signal_values(columns: Mapping[str, np.ndarray], signal: str, *, file: str | None = None) -> np.ndarray:
    """Values of a signal: a column, or the derived planar speed ``sqrt(u^2 + v^2)`` for ``<module>.speed``.

    Parameters
    ----------
    columns : mapping of column name to (N,) array
        A run's columns.
    signal : str
        ``<module>.<field>``.
    file : str, optional
        Name of the run's file, for the error message.

    Returns
    -------
    (N,) array
        The signal, in its unit (:func:`murkit.validation.readers.column_unit`).

    Raises
    ------
    DataError
        Naming the file and the signal if the column (or ``u``/``v`` for a speed) is missing.
    """
    if signal in columns:
        return np.asarray(columns[signal], dtype=float)
    module, field = _split(signal)
    if field == SPEED_FIELD:
        u, v = f"{module}.u", f"{module}.v"
        if u in columns and v in columns:
            speed: np.ndarray = np.hypot(
                np.asarray(columns[u], dtype=float), np.asarray(columns[v], dtype=float)
            )
            return speed
        raise DataError(f"the speed needs columns '{u}' and '{v}'", file=file, key=signal)
    raise DataError("no such column in this run", file=file, key=signal)


def _score(
    n: str,
    sim: tuple[np.ndarray, np.ndarray, str | None],
    measured: tuple[np.ndarray, np.ndarray, str | None],
    grid: np.ndarray,
    eps: int | None,
) -> SignalComparison:
    """Scores of one signal on the common grid; ``sim`` and ``measured`` are (time, values, file name)."""
    (t_sim, v_sim, sim_file), (t_meas, v_meas, measured_file) = sim, measured
    angle = _split(n)[1] in ANGLE_FIELDS
    a = resample_linear(t_sim, v_sim, grid, angle=angle)
    b = resample_linear(t_meas, v_meas, grid, angle=angle)
    if angle:
        b = b - 2.0 * np.pi * np.round((b[0] - a[0]) / (2.0 * np.pi))
    for label, s, file in (("simulated", a, sim_file), ("measured", b, measured_file)):
        if not np.all(np.isfinite(s)):
            raise DataError(f"the {label} signal is NaN on part of the common grid", file=file, key=n)
    return SignalComparison(
        signal=n,
        unit=column_unit(n),
        dtw=dtw(a, b, window=eps),
        pearson=pearson(a, b),
        mse=mse(a, b),
        peak_to_peak_sim=peak_to_peak(grid, a),
        peak_to_peak_measured=peak_to_peak(grid, b),
        sim=a,
        measured=b,
    )


def _overlap_grid(
    t_sim: np.ndarray, t_meas: np.ndarray, step: float, sim_file: str | None, measured_file: str | None
) -> np.ndarray:
    """The common grid of both runs; when they do not overlap, the error names both files and their spans."""
    try:
        return common_grid([t_sim, t_meas], step)
    except DataError as err:
        if err.key != "t":
            raise
        spans = "; ".join(
            f"{label} {name or 'run'}: t from {float(t[0]):.6g} to {float(t[-1]):.6g} s"
            for label, name, t in (("simulated", sim_file, t_sim), ("measured", measured_file, t_meas))
        )
        raise DataError(
            f"{err.message} ({spans}); check the time columns or shift the measured run (--align-start)",
            file=measured_file,
            key="t",
        ) from None


def _window_samples(window_s: float | None, step: float, points: int) -> int | None:
    """The DTW window ``eps`` in grid samples, or None when unconstrained (or as wide as the grid)."""
    if window_s is None:
        return None
    if not (np.isfinite(window_s) and window_s >= 0.0):
        raise DataError(f"the DTW window must be >= 0 s, got {number(window_s, 's')}", key="window")
    eps = round(window_s / step)
    return None if eps >= points - 1 else eps


def compare_runs(
    sim: Mapping[str, np.ndarray],
    measured: Mapping[str, np.ndarray],
    signals: Sequence[str] | None = None,
    *,
    dt: float | None = None,
    window_s: float | None = DEFAULT_WINDOW_S,
    measured_time_shift: float = 0.0,
    marker_offsets: Mapping[str, Sequence[float]] | None = None,
    estimate_velocities: bool = True,
    position_noise: KinematicNoise = POSITION_NOISE,
    heading_noise: KinematicNoise = HEADING_NOISE,
    sim_file: str | None = None,
    measured_file: str | None = None,
    progress: bool = False,
) -> Comparison:
    """Score a simulated run against a measured one, signal by signal (spec 04).

    Parameters
    ----------
    sim : mapping of column name to (N,) array
        Simulated run (result-folder columns, spec 00), with ``t`` in s.
    measured : mapping of column name to (K,) array
        Measured run, same column names; NaN pose samples (dropouts) are bridged.
    signals : sequence of str, optional
        Signals ``<module>.<field>`` (``<module>.speed`` derived). Default: :func:`default_signals`.
    dt : float, optional
        Common grid step, s. Default: the coarser of the two runs' median steps.
    window_s : float or None
        DTW window, s, converted to ``eps = round(window_s / dt)`` grid samples (:data:`DEFAULT_WINDOW_S`;
        None: unconstrained, quadratic in the run's length, in bounded memory). A window as long as the
        grid is no window: the result's ``window`` is then None.
    measured_time_shift : float
        Added to the measured time stamps to put them on the simulated run's clock, s.
    marker_offsets : mapping of module name to (3,) sequence, optional
        Move these simulated modules to their tracker marker (body-frame offset ``p_Q``, m) first.
    estimate_velocities : bool
        Estimate missing measured ``u``, ``v``, ``r`` from ``x``, ``y``, ``yaw`` (RTS smoother).
    position_noise, heading_noise : KinematicNoise
        Noise models of that estimation.
    sim_file, measured_file : str, optional
        File names used in error messages.
    progress : bool
        Show a progress bar (tqdm, on stderr) over the signals when the DTW work exceeds
        :data:`PROGRESS_CELLS`.

    Returns
    -------
    Comparison
        Per-signal scores and the series on the common grid.

    Raises
    ------
    DataError
        Naming the file and signal for a missing column, NaN on the grid, or runs that do not overlap.
    """
    for cols, file in ((sim, sim_file), (measured, measured_file)):
        if "t" not in cols:
            raise DataError("required column is missing", file=file, key="t")
    t_sim = check_time(sim["t"], file=sim_file, min_points=2)
    t_meas = check_time(
        np.asarray(measured["t"], dtype=float) + measured_time_shift, file=measured_file, min_points=2
    )
    offsets = {k: tuple(float(c) for c in v) for k, v in (marker_offsets or {}).items()}
    sim_cols: dict[str, np.ndarray] = dict(sim)
    for module, r_bq_b in offsets.items():
        if f"{module}.x" not in sim_cols:
            raise DataError(
                "marker offset given for a module the simulated run does not have", file=sim_file, key=module
            )
        if len(r_bq_b) != 3:
            raise DataError(f"a marker offset has 3 components, got {len(r_bq_b)}", key=module)
        sim_cols = marker_columns(sim_cols, module, r_bq_b)
    names = (
        list(signals)
        if signals
        else default_signals(sim_cols, measured, estimate_velocities=estimate_velocities)
    )
    if not names:
        raise DataError(
            "the two runs have no attitude, speed or rate column in common; name the signals to compare",
            file=measured_file,
        )
    if len(set(names)) != len(names):
        raise DataError("a signal is named twice", key=next(n for n in names if names.count(n) > 1))
    meas_cols: dict[str, np.ndarray] = dict(measured)
    estimated: list[str] = []
    if estimate_velocities:
        meas_cols, estimated = _with_estimates(meas_cols, names, position_noise, heading_noise)
    series_sim = {n: signal_values(sim_cols, n, file=sim_file) for n in names}
    series_meas = {n: signal_values(meas_cols, n, file=measured_file) for n in names}
    # the median step, rounded to 12 digits so that 0.01 read from a file is not 0.009999999999999787
    step = float(f"{max(median_step(t_sim), median_step(t_meas)):.12g}") if dt is None else float(dt)
    grid = _overlap_grid(t_sim, t_meas, step, sim_file, measured_file)
    if grid.size < MIN_GRID_POINTS:
        raise DataError(
            f"the runs overlap for only {grid.size} grid points (need {MIN_GRID_POINTS}); check the time "
            "columns or shift the measured run",
            file=measured_file,
            key="t",
        )
    eps = _window_samples(window_s, step, grid.size)
    results = []
    long = len(names) * dtw_cells(grid.size, grid.size, eps) > PROGRESS_CELLS
    with tqdm(total=len(names), desc="DTW", unit="signal", disable=not (progress and long)) as bar:
        for n in names:
            bar.set_postfix_str(printable(n))
            sim_n = (t_sim, series_sim[n], sim_file)
            results.append(_score(n, sim_n, (t_meas, series_meas[n], measured_file), grid, eps))
            bar.update()
    return Comparison(
        t=grid,
        dt=step,
        window=eps,
        signals=tuple(results),
        estimated=tuple(estimated),
        measured_time_shift=float(measured_time_shift),
        marker_offsets={k: (v[0], v[1], v[2]) for k, v in offsets.items()},
    )


def format_table(comparison: Comparison) -> str:
    """Format the comparison as a plain-text table for the terminal.

    Parameters
    ----------
    comparison : Comparison
        Result of :func:`compare_runs`.

    Returns
    -------
    str
        One row per signal: unit, DTW ``mu``, Pearson R (or "undefined"), MSE and mean peak-to-peak heights.
    """

    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.4g}"

    head = ["signal", "unit", "DTW mu", "Pearson R", "MSE", "p2p sim", "p2p meas"]
    rows = [
        [
            printable(s.signal),
            s.unit,
            num(s.dtw.mean_distance),
            str(s.pearson),
            num(s.mse),
            num(s.peak_to_peak_sim.mean_amplitude),
            num(s.peak_to_peak_measured.mean_amplitude),
        ]
        for s in comparison.signals
    ]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in [head, *rows]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    window = "none" if comparison.window is None else f"{comparison.window} samples"
    footer = (
        f"grid: {comparison.t.size} points, dt = {comparison.dt:.4g} s, "
        f"t = {comparison.t[0]:.4g}..{comparison.t[-1]:.4g} s; DTW window: {window}"
    )
    notes = [footer]
    if comparison.estimated:
        estimated = ", ".join(printable(n) for n in comparison.estimated)
        notes.append(f"estimated from the measured poses (RTS smoother): {estimated}")
    undefined = [s for s in comparison.signals if not s.pearson.defined]
    for s in undefined:
        notes.append(f"Pearson R of {printable(s.signal)} is undefined: {s.pearson.undefined_reason}")
    return "\n".join([*lines, "", *notes])
