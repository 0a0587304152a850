"""PNG figures of a result folder for papers (matplotlib, no pyplot state).

:func:`write_figures` writes into ``DIR/figures/``: ``positions.png`` (N, E, D per module), ``attitude.png``
(roll, pitch, yaw in deg), ``velocities.png`` (u, v, w in m/s; p, q, r in deg/s), ``north_east.png`` (the
trajectories as a map, East right and North up, with camera cones when the summary lists cameras), and when
the data exist ``bearings.png`` (camera bearings with their limits), ``thrusters.png`` (PWM and thrust),
``bands.png`` (sweep percentile bands) and ``metrics.png`` (sweep metric histograms). Angles are converted to
degrees here, at the edge (style: SI inside). Figures are built on ``matplotlib.figure.Figure`` directly, so
neither pyplot's global state nor the user's backend setting is touched.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Collection
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from murkit.errors import MurkitInputError
from murkit.report.bands import percentile_groups
from murkit.report.geometry import CONE_SNAPSHOTS, camera_cone_ne, cone_length, snapshot_indices
from murkit.report.light_axis import light_axes
from murkit.report.result_data import ResultData, load_result
from murkit.results import atomic_write_bytes
from murkit.results.decimate import DISPLAY_MAX_ROWS

FIGURE_DPI: int = 150
"""Resolution of the PNG files."""

EVENT_COLOURS: dict[str, str] = {"connect": "tab:green", "disconnect": "tab:red", "docked": "tab:blue"}
"""Colour of the vertical event lines by event type (others grey)."""

_DEG = 180.0 / np.pi  # rad -> deg, for the axes only

_STATE_FIGURES: dict[str, tuple[str, list[tuple[str, str, int, float]]]] = {
    "positions": ("Position (NED)", [("N", "m", 0, 1.0), ("E", "m", 1, 1.0), ("D", "m", 2, 1.0)]),
    "attitude": ("Attitude", [("roll", "deg", 3, _DEG), ("pitch", "deg", 4, _DEG), ("yaw", "deg", 5, _DEG)]),
    "velocities": (
        "Body velocity",
        [("u", "m/s", 6, 1.0), ("v", "m/s", 7, 1.0), ("w", "m/s", 8, 1.0),
         ("p", "deg/s", 9, _DEG), ("q", "deg/s", 10, _DEG), ("r", "deg/s", 11, _DEG)],
    ),
}  # fmt: skip
"""Time series of the stacked ``[p_nb_n, euler, nu]`` block: title, rows of (label, unit, column, scale)."""

_TRAJECTORY_FIGURES = frozenset({"positions", "attitude", "velocities", "north_east"})

FIGURE_MAX_ROWS: int = DISPLAY_MAX_ROWS
"""Most rows of a time table drawn per line (:data:`murkit.results.decimate.DISPLAY_MAX_ROWS`): the same cap
as the HTML's, so ``murkit report`` reads the folder once for both."""

FIGURE_TABLES: tuple[str, ...] = ("bearings", "bands", "metrics")
"""The tables besides ``trajectory.csv`` that the figures draw (:func:`load_result` reads only these)."""

MAX_BAND_PANELS: int = 12
"""Sweep band signals drawn in ``bands.png`` (the first ones in file order)."""


PNG_COMPRESS_LEVEL: int = 1
"""zlib level of the PNG files: several times faster to encode than the default 6, for files about a third
larger (decision 020)."""


def _figure(width: float, height: float, *, rows: int = 1, cols: int = 1) -> Figure:
    """A figure with fixed margins for ``rows`` x ``cols`` panels (inches).

    Matplotlib's constrained layout measured every label of every panel and was 40 % of a figure's cost;
    the murkit figures have one layout each (labels of known length on the left and below, a title or a
    legend on top), so fixed margins in inches, converted to fractions of this figure, do the same job.
    """
    fig = Figure(figsize=(width, height), dpi=FIGURE_DPI)
    left, right, bottom, top = 0.85, 0.15, 0.5, 0.35
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        hspace=0.25 * rows / max(height - bottom - top, 0.1),
        wspace=0.9 * cols / max(width - left - right, 0.1),
    )
    return fig


def render(fig: Figure) -> FigureCanvasAgg:
    """Draw a figure on an Agg canvas at :data:`FIGURE_DPI` (the raster is ``canvas.buffer_rgba()``)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # type: ignore[no-untyped-call]
    return canvas


def png_bytes(canvas: FigureCanvasAgg) -> bytes:
    """The PNG file of a drawn canvas: its raster, lossless, by Pillow (what matplotlib's ``savefig`` uses).

    An opaque raster is written as RGB (the same pixels; a tenth smaller and about 18 % faster to encode than
    RGBA, session 8), one with any transparency as RGBA.
    """
    from PIL import Image

    rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[no-untyped-call]
    image = Image.fromarray(rgba, "RGBA")
    if rgba[..., 3].min() == 255:  # opaque (the figures' white face): RGB holds the same pixels, 18 % faster
        image = image.convert("RGB")
    out = io.BytesIO()
    image.save(out, format="png", compress_level=PNG_COMPRESS_LEVEL, dpi=(FIGURE_DPI, FIGURE_DPI))
    return out.getvalue()


def _mark_events(ax: Axes, data: ResultData) -> None:
    for event in data.events:
        ax.axvline(event.t, color=EVENT_COLOURS.get(event.type, "0.5"), linestyle="--", linewidth=0.8)


def _grid(panels: int) -> tuple[Figure, np.ndarray]:
    """The empty figure of a time grid: ``panels`` stacked axes sharing the time axis."""
    fig = _figure(7.0, 1.9 * panels + 0.6, rows=panels)
    return fig, fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]


_BLANK_GRIDS: dict[str, list[tuple[Figure, np.ndarray]]] = {}
"""Empty time grids made ahead by :func:`prepare_figures`, by figure name (each used once)."""


def prepare_figures(names: Collection[str]) -> None:
    """Make the empty panels of the time-grid figures among ``names`` now, for the next :func:`build_figure`.

    A figure process calls it while the run it will draw is still going on (:mod:`murkit.report.figure_worker`):
    the panels of a time grid do not depend on the data, and making six of them costs about as much as
    drawing their lines. A figure built from a prepared grid is the one built from scratch, pixel for pixel.

    Parameters
    ----------
    names : collection of str
        Figure names (:data:`FIGURE_NAMES`); those that are not time grids are ignored.
    """
    for name in names:
        if name in _STATE_FIGURES and not _BLANK_GRIDS.get(name):
            _BLANK_GRIDS[name] = [_grid(len(_STATE_FIGURES[name][1]))]


def _time_grid(data: ResultData, *, rows: list[tuple[str, str, int, float]], title: str, name: str) -> Figure:
    """Rows of (column label, unit, index into the block, scale) for each module's stacked state."""
    prepared = _BLANK_GRIDS.get(name)
    fig, axes = prepared.pop() if prepared else _grid(len(rows))
    blocks = [np.hstack([track.p_nb_n, track.euler, track.nu]) for track in data.modules]
    for ax, (label, unit, index, scale) in zip(axes, rows, strict=True):
        for track, block in zip(data.modules, blocks, strict=True):
            ax.plot(data.t, block[:, index] * scale, label=track.name, linewidth=1.0)
        _mark_events(ax, data)
        ax.set_ylabel(f"{label} [{unit}]")
        light_axes(ax, x_labels=ax is axes[-1])
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    return fig


def _north_east(data: ResultData) -> Figure:
    fig = _figure(6.5, 6.0)
    ax = fig.subplots()
    for track in data.modules:
        (line,) = ax.plot(track.p_nb_n[:, 1], track.p_nb_n[:, 0], label=track.name, linewidth=1.2)
        ax.plot(track.p_nb_n[0, 1], track.p_nb_n[0, 0], "o", color=line.get_color(), markersize=5)
        ax.plot(track.p_nb_n[-1, 1], track.p_nb_n[-1, 0], "s", color=line.get_color(), markersize=5)
    for cam in data.cameras:
        vehicle = data.module(cam.vehicle)
        for k in snapshot_indices(data.t.size, CONE_SNAPSHOTS):
            cone = camera_cone_ne(
                vehicle.p_nb_n[k, :2],
                float(vehicle.euler[k, 2]),
                cam.mounting_angle,
                cam.half_angle,
                cone_length(data, cam, int(k)),
            )
            ax.fill(
                cone[:, 1], cone[:, 0], color="gold", alpha=0.25, linewidth=0.6, edgecolor="darkgoldenrod"
            )
    for name, (n, e) in data.objects.items():
        ax.plot(e, n, "kD", markersize=5)
        ax.annotate(name, (e, n), textcoords="offset points", xytext=(4, 4), fontsize="small")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    light_axes(ax)
    ax.legend(loc="best", fontsize="small")
    title = "North–East (o start, □ end)"
    if data.cameras:
        title += f"; camera cones at {CONE_SNAPSHOTS} instants"
    ax.set_title(title)
    return fig


def _bearings(data: ResultData) -> Figure | None:
    table = data.bearings
    if table is None:
        return None
    cams = sorted({c[: -len(".bearing")] for c in table if c.endswith(".bearing")})
    if not cams:
        return None
    fig = _figure(7.0, 1.9 * len(cams) + 0.6, rows=len(cams))
    axes = fig.subplots(len(cams), 1, sharex=True, squeeze=False)[:, 0]
    for ax, cam in zip(axes, cams, strict=True):
        t = table["t"]
        ax.plot(t, np.degrees(table[f"{cam}.bearing"]), label="bearing", linewidth=1.0)
        lo, hi = table.get(f"{cam}.limit_lo"), table.get(f"{cam}.limit_hi")
        if lo is not None and hi is not None:
            ax.fill_between(
                t, np.degrees(lo), np.degrees(hi), color="tab:green", alpha=0.15, label="field of view"
            )
        _mark_events(ax, data)
        ax.set_ylabel(f"{cam} [deg]")
        light_axes(ax, x_labels=ax is axes[-1])
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title("Target bearing relative to the camera axis")
    axes[-1].set_xlabel("t [s]")
    return fig


def _thrusters(data: ResultData) -> Figure | None:
    # modules with a PWM or thrust value to show (a module driven by a wrench has only empty cells there)
    tracks = [m for m in data.modules if np.isfinite(m.pwm).any() or np.isfinite(m.thrust).any()]
    if not tracks:
        return None
    fig = _figure(7.0, 2.2 * len(tracks) + 0.6, rows=len(tracks), cols=2)
    axes = fig.subplots(len(tracks), 2, sharex=True, squeeze=False)
    for row, track in zip(axes, tracks, strict=True):
        for k in range(track.pwm.shape[1]):
            row[0].plot(data.t, track.pwm[:, k], linewidth=0.8, label=f"pwm{track.pwm_ids[k]}")
        for k in range(track.thrust.shape[1]):
            row[1].plot(data.t, track.thrust[:, k], linewidth=0.8, label=f"thrust{track.thrust_ids[k]}")
        row[0].set_ylabel(f"{track.name} PWM [µs]")
        row[1].set_ylabel(f"{track.name} thrust [N]")
        for ax in row:
            _mark_events(ax, data)
            light_axes(ax, x_labels=row is axes[-1])
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    return fig


def _bands(data: ResultData) -> Figure | None:
    if data.bands is None:
        return None
    groups = list(percentile_groups(data.bands).items())[:MAX_BAND_PANELS]
    if not groups:
        return None
    t = data.bands["t"]
    fig = _figure(7.0, 1.7 * len(groups) + 0.6, rows=len(groups))
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (signal, pct) in zip(axes, groups, strict=True):
        keys = sorted(pct)
        if len(keys) >= 2:
            ax.fill_between(t, pct[keys[0]], pct[keys[-1]], alpha=0.25, label=f"p{keys[0]:g}–p{keys[-1]:g}")
        mid = min(keys, key=lambda p: abs(p - 50.0))
        ax.plot(t, pct[mid], linewidth=1.0, label=f"p{mid:g}")
        ax.set_ylabel(signal)
        light_axes(ax, x_labels=ax is axes[-1])
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title("Sweep percentile bands")
    axes[-1].set_xlabel("t [s]")
    return fig


def _metrics(data: ResultData) -> Figure | None:
    if data.metrics is None:
        return None
    cols = [(k, v[np.isfinite(v)]) for k, v in data.metrics.items() if k != "sample"]
    cols = [(k, v) for k, v in cols if v.size][:MAX_BAND_PANELS]
    if not cols:
        return None
    ncol = min(3, len(cols))
    nrow = -(-len(cols) // ncol)
    fig = _figure(3.0 * ncol, 2.4 * nrow, rows=nrow, cols=ncol)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, (name, values) in zip(axes, cols, strict=False):
        ax.hist(values, bins=min(30, max(5, values.size // 3)))
        ax.set_title(name, fontsize="small")
        light_axes(ax, grid=False)
    for ax in axes[len(cols) :]:
        ax.set_visible(False)
    return fig


FIGURE_NAMES: tuple[str, ...] = (
    "positions", "attitude", "velocities", "north_east", "bearings", "thrusters", "bands", "metrics",
)  # fmt: skip
"""Every figure :func:`write_figures` can write, in order (each only when its data exist)."""


def write_figures(
    result_dir: str | Path,
    only: Collection[str] | None = None,
    *,
    max_rows: int = FIGURE_MAX_ROWS,
    data: ResultData | None = None,
) -> list[Path]:
    """Write the PNG figures of a result folder into ``result_dir/figures/``.

    Parameters
    ----------
    result_dir : str or Path
        A murkit result folder (see :func:`murkit.report.result_data.load_result`).
    only : collection of str, optional
        Names from :data:`FIGURE_NAMES` to write (default: all whose data exist).
    max_rows : int
        Most rows of each time table drawn (:data:`FIGURE_MAX_ROWS`; longer tables are reduced to min/max
        buckets, so no peak is lost).
    data : ResultData, optional
        The folder already loaded (``load_result(result_dir, max_rows=...)``); default: read it here.

    Returns
    -------
    list of Path
        The files written, in the order listed in the module docstring.

    Raises
    ------
    MurkitInputError
        If the folder is not a readable result folder.
    """
    wanted = set(FIGURE_NAMES if only is None else only)
    unknown = wanted - set(FIGURE_NAMES)
    if unknown:
        raise MurkitInputError(f"unknown figure(s) {sorted(unknown)}; choose from {', '.join(FIGURE_NAMES)}")
    if data is None:
        data = load_result(result_dir, max_rows=max_rows, tables=FIGURE_TABLES)
    out = data.folder / "figures"
    out.mkdir(exist_ok=True)
    written: list[Path] = []
    for name in FIGURE_NAMES:
        fig = build_figure(name, data) if name in wanted else None
        if fig is not None:
            path = out / f"{name}.png"
            atomic_write_bytes(path, png_bytes(render(fig)))
            written.append(path)
    return written


def build_figure(name: str, data: ResultData) -> Figure | None:
    """The figure ``name`` of :data:`FIGURE_NAMES` with its artists, not drawn yet; None without its data.

    Parameters
    ----------
    name : str
        One of :data:`FIGURE_NAMES`.
    data : ResultData
        The folder's contents (:func:`murkit.report.result_data.load_result`).

    Returns
    -------
    Figure or None
        Draw it with :func:`render`, encode it with :func:`png_bytes`.
    """
    if name in _TRAJECTORY_FIGURES and not data.modules:
        return None
    if name in _STATE_FIGURES:
        title, rows = _STATE_FIGURES[name]
        return _time_grid(data, rows=rows, title=title, name=name)
    makers: dict[str, Callable[[ResultData], Figure | None]] = {
        "north_east": _north_east, "bearings": _bearings, "thrusters": _thrusters, "bands": _bands,
        "metrics": _metrics,
    }  # fmt: skip
    return makers[name](data)
