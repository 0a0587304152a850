"""The self-contained HTML report of a result folder: summary, 3-D replay, time series, North–East plot.

One file, no network: plotly.js (from the installed ``plotly`` package), the replay script and the data are
inlined, and a Content-Security-Policy (``default-src 'none'``) forbids any fetch, so the page behaves the
same offline. A docking run with a target morphology also gets its formation timeline
(:mod:`murkit.report.formation`). The replay draws on a 2-D canvas with its own orthographic projection (``assets/replay.js``; no
WebGL, see ``docs/decisions/011-replay-renderer.md``), framed by :func:`murkit.report.geometry.replay_framing`;
the plots use SVG traces only.

Long runs are thinned for the page: at most :data:`HTML_MAX_SAMPLES` samples per series (evenly spread, first
and last kept); the CSV files keep every sample. Positions are NED (m); the replay draws them East-North-Up so
that up is up on the screen.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
import plotly.offline
import plotly.utils
from plotly.subplots import make_subplots

from murkit import __version__
from murkit.report.bands import percentile_groups
from murkit.report.formation import formation_figure, formation_tables
from murkit.report.geometry import (
    CONE_SNAPSHOTS,
    camera_cone_ne,
    cone_length,
    downsample_indices,
    replay_framing,
    snapshot_indices,
)
from murkit.report.overview import overview_html
from murkit.report.result_data import ModuleTrack, ResultData, load_result
from murkit.results import atomic_write_text

HTML_MAX_SAMPLES: int = 2000
"""Most samples per series written into the HTML (plots and replay frames); CSV files keep all of them."""

PALETTE: tuple[str, ...] = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
"""Module colours, the same in the plots and the replay."""

EVENT_COLOURS: dict[str, str] = {
    "connect": "#2ca02c",
    "disconnect": "#d62728",
    "docked": "#1f77b4",
    "fault": "#ff7f0e",
    "fault_detected": "#9467bd",
}
"""Event line colours by type (others grey)."""

MAX_PANELS: int = 12
"""Sweep band signals and metric histograms shown (the first ones in file order)."""

CONTENT_SECURITY_POLICY: str = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:; "
    "font-src data:"
)
"""The page may run its inline scripts and styles and nothing else: no fetch, no external file."""

_POSITION_DECIMALS = 5  # 10 µm: far below anything visible in the replay
_QUATERNION_DECIMALS = 6
_THRUST_DECIMALS = 3  # mN: the replay prints thrusts to 0.1 N


def _asset(name: str) -> str:
    return resources.files("murkit.report").joinpath("assets", name).read_text(encoding="utf-8")


def _colour(i: int) -> str:
    return PALETTE[i % len(PALETTE)]


def _layout(fig: go.Figure, height: int, title: str) -> go.Figure:
    fig.update_layout(
        template="plotly_white",
        height=height,
        title={"text": title, "x": 0.01},
        margin={"l": 60, "r": 20, "t": 50, "b": 40},
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 1.0, "xanchor": "right"},
        hovermode="x unified",
    )
    return fig


def _mark_events(fig: go.Figure, data: ResultData) -> None:
    for event in data.events:
        fig.add_vline(
            x=event.t, line_dash="dash", line_width=1, line_color=EVENT_COLOURS.get(event.type, "#888888"),
            row="all", col="all",
        )  # fmt: skip


def _state_figure(
    data: ResultData, idx: np.ndarray, rows: list[tuple[str, int, float]], title: str, cols: int = 1
) -> go.Figure:
    """Rows of (axis label with unit, column of the [p, euler, nu] block, scale)."""
    nrows = math.ceil(len(rows) / cols)
    fig = make_subplots(rows=nrows, cols=cols, shared_xaxes=True, vertical_spacing=0.04)
    t = data.t[idx]
    for i, track in enumerate(data.modules):
        block = np.hstack([track.p_nb_n, track.euler, track.nu])[idx]
        for j, (label, column, scale) in enumerate(rows):
            row, col = j % nrows + 1, j // nrows + 1
            fig.add_trace(
                go.Scatter(
                    x=t, y=block[:, column] * scale, mode="lines", name=track.name, legendgroup=track.name,
                    showlegend=j == 0, line={"color": _colour(i), "width": 1.5},
                ),
                row=row, col=col,
            )  # fmt: skip
            fig.update_yaxes(title_text=label, row=row, col=col)
    for col in range(1, cols + 1):
        fig.update_xaxes(title_text="t [s]", row=nrows, col=col)
    _mark_events(fig, data)
    return _layout(fig, 170 * nrows + 110, title)


def _north_east_figure(data: ResultData, idx: np.ndarray) -> go.Figure:
    fig = go.Figure()
    for i, track in enumerate(data.modules):
        p = track.p_nb_n[idx]
        fig.add_trace(
            go.Scatter(x=p[:, 1], y=p[:, 0], mode="lines", name=track.name, line={"color": _colour(i)})
        )
        fig.add_trace(
            go.Scatter(
                x=[p[0, 1], p[-1, 1]], y=[p[0, 0], p[-1, 0]], mode="markers", showlegend=False,
                marker={"color": _colour(i), "symbol": ["circle", "square"], "size": 8},
                hovertext=[f"{track.name} start", f"{track.name} end"], hoverinfo="text",
            )
        )  # fmt: skip
    for cam in data.cameras:
        vehicle = data.module(cam.vehicle)
        for n, k in enumerate(snapshot_indices(data.t.size, CONE_SNAPSHOTS)):
            cone = camera_cone_ne(
                vehicle.p_nb_n[k, :2], float(vehicle.euler[k, 2]), cam.mounting_angle, cam.half_angle,
                cone_length(data, cam, int(k)),
            )  # fmt: skip
            fig.add_trace(
                go.Scatter(
                    x=cone[:, 1], y=cone[:, 0], mode="lines", fill="toself",
                    fillcolor="rgba(255, 200, 0, 0.18)",
                    line={"color": "rgba(184, 134, 11, 0.8)", "width": 1},
                    name=f"{cam.vehicle}.{cam.name} view", legendgroup=f"cone-{cam.vehicle}.{cam.name}",
                    showlegend=n == 0,
                    hovertext=f"{cam.vehicle}.{cam.name} at t = {data.t[k]:.2f} s", hoverinfo="text",
                )
            )  # fmt: skip
    if data.objects:
        names = list(data.objects)
        fig.add_trace(
            go.Scatter(
                x=[data.objects[n][1] for n in names], y=[data.objects[n][0] for n in names], text=names,
                mode="markers+text", textposition="top right", name="objects",
                marker={"symbol": "diamond", "color": "black", "size": 9},
            )
        )  # fmt: skip
    fig.update_xaxes(title_text="East [m]")
    fig.update_yaxes(title_text="North [m]", scaleanchor="x", scaleratio=1.0)
    title = "North–East (map view; ● start, ■ end)"
    if data.cameras:
        title += f"; camera cones at {CONE_SNAPSHOTS} instants"
    _layout(fig, 560, title)
    fig.update_layout(hovermode="closest")
    return fig


def _bearings_figure(data: ResultData) -> go.Figure | None:
    table = data.bearings
    if table is None:
        return None
    cams = sorted({c[: -len(".bearing")] for c in table if c.endswith(".bearing")})
    if not cams:
        return None
    idx = downsample_indices(table["t"].size, HTML_MAX_SAMPLES)
    t = table["t"][idx]
    fig = make_subplots(rows=len(cams), cols=1, shared_xaxes=True, vertical_spacing=0.05)
    for r, cam in enumerate(cams, start=1):
        lo, hi = table.get(f"{cam}.limit_lo"), table.get(f"{cam}.limit_hi")
        if lo is not None and hi is not None:
            fig.add_trace(
                go.Scatter(x=t, y=np.degrees(lo[idx]), mode="lines", line={"width": 0}, showlegend=False,
                           hoverinfo="skip"), row=r, col=1,
            )  # fmt: skip
            fig.add_trace(
                go.Scatter(x=t, y=np.degrees(hi[idx]), mode="lines", line={"width": 0}, fill="tonexty",
                           fillcolor="rgba(44, 160, 44, 0.15)", name="field of view", showlegend=r == 1),
                row=r, col=1,
            )  # fmt: skip
        fig.add_trace(
            go.Scatter(x=t, y=np.degrees(table[f"{cam}.bearing"][idx]), mode="lines", name=f"{cam} bearing"),
            row=r,
            col=1,
        )
        fig.update_yaxes(title_text=f"{cam} [deg]", row=r, col=1)
    fig.update_xaxes(title_text="t [s]", row=len(cams), col=1)
    _mark_events(fig, data)
    return _layout(fig, 170 * len(cams) + 110, "Target bearing relative to the camera axis")


CONTROL_PANELS: tuple[tuple[str, tuple[str, ...], float, str], ...] = (
    ("tracking error", ("position_error",), 1.0, "position error [m]"),
    ("yaw error", ("yaw_error",), float(np.degrees(1.0)), "yaw error [deg]"),
    ("force", ("tau_X", "tau_Y", "tau_Z", "achieved_X", "achieved_Y", "achieved_Z"), 1.0, "force [N]"),
    ("moment", ("tau_K", "tau_M", "tau_N", "achieved_K", "achieved_M", "achieved_N"), 1.0, "moment [N m]"),
    ("detector", ("residual_X", "residual_Y", "residual_Z"), 1.0, "residual force [N]"),
)
"""Panels of the control figure: title, ``control.csv`` columns, scale to the axis unit, axis label. A panel
is drawn when its columns are in the file (``tau_*`` commanded, ``achieved_*`` after allocation)."""


def _control_figure(data: ResultData) -> go.Figure | None:
    table = data.control
    if table is None or table["t"].size == 0:
        return None
    panels = [p for p in CONTROL_PANELS if any(c in table for c in p[1])]
    if not panels:
        return None
    idx = downsample_indices(table["t"].size, HTML_MAX_SAMPLES)
    t = table["t"][idx]
    fig = make_subplots(rows=len(panels), cols=1, shared_xaxes=True, vertical_spacing=0.05)
    for r, (_, columns, scale, label) in enumerate(panels, start=1):
        for c in columns:
            if c in table:
                dash = "dot" if c.startswith("achieved_") else None
                fig.add_trace(
                    go.Scatter(x=t, y=table[c][idx] * scale, mode="lines", name=c,
                               line={"width": 1.2, "dash": dash}), row=r, col=1,
                )  # fmt: skip
        fig.update_yaxes(title_text=label, row=r, col=1)
    fig.update_xaxes(title_text="t [s]", row=len(panels), col=1)
    _mark_events(fig, data)
    return _layout(fig, 170 * len(panels) + 110, "Assembly controller (commanded solid, achieved dotted)")


def _thruster_figure(data: ResultData, idx: np.ndarray) -> go.Figure | None:
    tracks = [m for m in data.modules if m.pwm.shape[1] or m.thrust.shape[1]]
    if not tracks:
        return None
    fig = make_subplots(rows=len(tracks), cols=2, shared_xaxes=True, vertical_spacing=0.06)
    t = data.t[idx]
    for r, track in enumerate(tracks, start=1):
        for c, (values, kind) in enumerate(((track.pwm, "pwm"), (track.thrust, "thrust")), start=1):
            ids = track.pwm_ids if kind == "pwm" else track.thrust_ids
            for k in range(values.shape[1]):
                fig.add_trace(
                    go.Scatter(x=t, y=values[idx, k], mode="lines", name=f"{track.name}.{kind}{ids[k]}",
                               line={"width": 1}), row=r, col=c,
                )  # fmt: skip
        fig.update_yaxes(title_text=f"{track.name} PWM [µs]", row=r, col=1)
        fig.update_yaxes(title_text=f"{track.name} thrust [N]", row=r, col=2)
    _mark_events(fig, data)
    return _layout(fig, 220 * len(tracks) + 110, "Thrusters")


def _bands_figure(data: ResultData) -> go.Figure | None:
    if data.bands is None:
        return None
    groups = list(percentile_groups(data.bands).items())[:MAX_PANELS]
    if not groups:
        return None
    idx = downsample_indices(data.bands["t"].size, HTML_MAX_SAMPLES)
    t = data.bands["t"][idx]
    fig = make_subplots(rows=len(groups), cols=1, shared_xaxes=True, vertical_spacing=0.04)
    for r, (signal, pct) in enumerate(groups, start=1):
        keys = sorted(pct)
        if len(keys) >= 2:
            fig.add_trace(
                go.Scatter(x=t, y=pct[keys[0]][idx], mode="lines", line={"width": 0}, showlegend=False,
                           hoverinfo="skip"), row=r, col=1,
            )  # fmt: skip
            fig.add_trace(
                go.Scatter(x=t, y=pct[keys[-1]][idx], mode="lines", line={"width": 0}, fill="tonexty",
                           fillcolor="rgba(31, 119, 180, 0.2)", name=f"p{keys[0]:g}–p{keys[-1]:g}",
                           showlegend=r == 1), row=r, col=1,
            )  # fmt: skip
        mid = min(keys, key=lambda p: abs(p - 50.0))
        fig.add_trace(
            go.Scatter(x=t, y=pct[mid][idx], mode="lines", name=f"p{mid:g}", showlegend=r == 1,
                       line={"color": "#1f77b4"}), row=r, col=1,
        )  # fmt: skip
        fig.update_yaxes(title_text=signal, row=r, col=1)
    fig.update_xaxes(title_text="t [s]", row=len(groups), col=1)
    return _layout(fig, 150 * len(groups) + 110, "Sweep percentile bands")


def _metrics_figure(data: ResultData) -> go.Figure | None:
    if data.metrics is None:
        return None
    cols = [(k, v[np.isfinite(v)]) for k, v in data.metrics.items() if k != "sample"]
    cols = [(k, v) for k, v in cols if v.size][:MAX_PANELS]
    if not cols:
        return None
    ncol = min(3, len(cols))
    nrow = math.ceil(len(cols) / ncol)
    fig = make_subplots(rows=nrow, cols=ncol, subplot_titles=[k for k, _ in cols])
    for j, (name, values) in enumerate(cols):
        fig.add_trace(
            go.Histogram(x=values, name=name, showlegend=False), row=j // ncol + 1, col=j % ncol + 1
        )
    return _layout(fig, 260 * nrow + 80, "Sweep metrics")


def _metrics_table(data: ResultData) -> str:
    if data.metrics is None:
        return ""
    rows = []
    for name, values in data.metrics.items():
        v = values[np.isfinite(values)]
        if name == "sample" or v.size == 0:
            continue
        p5, p50, p95 = np.percentile(v, [5, 50, 95])
        cells = [
            f"{x:.4g}" for x in (float(np.mean(v)), float(np.std(v)), float(v.min()), p5, p50, p95, v.max())
        ]
        rows.append(
            f"<tr><td>{html.escape(name)}</td><td>{v.size}</td><td>" + "</td><td>".join(cells) + "</td></tr>"
        )
    head = "<tr><th>metric</th><th>n</th><th>mean</th><th>std</th><th>min</th><th>p5</th><th>p50</th>"
    return f"<table>{head}<th>p95</th><th>max</th></tr>{''.join(rows)}</table>"


def _summary_table(summary: dict[str, Any]) -> str:
    rows = []
    for key, value in summary.items():
        if isinstance(value, (dict, list)):
            text = json.dumps(value, separators=(", ", ": "))
        else:
            text = str(value)
        rows.append(f'<tr><th>{html.escape(str(key))}</th><td class="value">{html.escape(text)}</td></tr>')
    return "<table>" + "".join(rows) + "</table>" if rows else "<p class='note'>No summary.json.</p>"


def _thrust_rows(track: ModuleTrack, idx: np.ndarray) -> list[list[float | None]]:
    """Thrusts at the shown samples, N, rounded to :data:`_THRUST_DECIMALS`; ``None`` where the CSV is empty."""
    values = np.round(track.thrust[idx], _THRUST_DECIMALS)
    return [[float(v) if math.isfinite(v) else None for v in row] for row in values]


def _replay_payload(data: ResultData, idx: np.ndarray) -> dict[str, Any] | None:
    """The replay's data: frames, module poses (NED), sizes, thrusts, connections, cameras, framing."""
    if not data.modules:
        return None
    index = {m.name: i for i, m in enumerate(data.modules)}
    framing = replay_framing(data.modules, idx)
    return {
        "t": np.round(data.t[idx], 6).tolist(),
        "framing": {
            "follow_radius": round(framing.follow_radius, 6),
            "run_centre": np.round(framing.run_centre_n, _POSITION_DECIMALS).tolist(),
            "run_radius": round(framing.run_radius, 6),
        },
        "modules": [
            {
                "name": m.name,
                "size": list(m.size),
                "colour": _colour(i),
                "p": np.round(m.p_nb_n[idx], _POSITION_DECIMALS).tolist(),
                "q": np.round(m.q_nb[idx], _QUATERNION_DECIMALS).tolist(),
                "thrust_ids": list(m.thrust_ids),
                "thrust": _thrust_rows(m, idx) if m.thrust.shape[1] else [],
            }
            for i, m in enumerate(data.modules)
        ],
        "connections": [
            {
                "between": list(c.between),
                "point_a": list(c.point_a),
                "point_b": list(c.point_b),
                "t_on": c.t_on,
                "t_off": c.t_off,
            }
            for c in data.connections
        ],
        "events": [{"t": e.t, "type": e.type, "between": list(e.between)} for e in data.events],
        "cameras": [
            {
                "module": index[c.vehicle],
                "name": c.name,
                "mounting_angle": c.mounting_angle,
                "half_angle": c.half_angle,
                "length": [round(cone_length(data, c, int(k)), 4) for k in idx],
            }
            for c in data.cameras
        ],
        "objects": [{"name": n, "n": ne[0], "e": ne[1]} for n, ne in data.objects.items()],
    }


def _title(data: ResultData) -> str:
    for key in ("name", "scenario", "scenario_name"):
        value = data.summary.get(key)
        if isinstance(value, str) and value:
            return value
    return data.folder.resolve().name


def _section(title: str, inner: str) -> str:
    return f"<section><h2>{html.escape(title)}</h2>{inner}</section>"


def _script_safe(text: str) -> str:
    """Text placed inside ``<script>``: no ``</script`` may end the element early."""
    return text.replace("</script", "<\\/script").replace("</SCRIPT", "<\\/SCRIPT")


def _replay_html(data: ResultData, idx: np.ndarray, max_samples: int) -> str:
    """The replay's canvas, controls and legend."""
    rows = max(data.trajectory_rows, data.t.size)
    thinning = (
        f"{idx.size} of {rows} samples shown (cap {max_samples}, evenly spread)"
        if rows > idx.size
        else f"all {rows} samples shown"
    )
    return (
        '<canvas id="replay-canvas" width="960" height="540"></canvas>'
        '<div class="controls"><button id="replay-play" type="button">Play</button>'
        '<input id="replay-slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">'
        '<span id="replay-time"></span><label>speed <select id="replay-speed">'
        + "".join(f'<option value="{s:g}">{s:g}×</option>' for s in (0.25, 0.5, 1, 2, 5, 10, 20, 50, 100))
        + "</select></label>"
        '<label>view <select id="replay-view"><option value="follow">follow the vehicles</option>'
        '<option value="run">whole run</option></select></label></div>'
        '<div id="replay-events" title="events"></div><ul id="replay-event-list"></ul>'
        "<p class='note'>Each module's hull is a box of its preset size at its pose, with body axes (x red, "
        "y green, z blue, body z down) and its trail; orange lines are the active rigid connections between "
        "the connection points; yellow fans are the camera fields of view in the horizontal plane. "
        "<b>Follow</b> keeps the centroid of the module origins in the middle at a zoom that holds every "
        "hull of the run; <b>whole run</b> frames all hulls over the run. Drag to orbit, wheel to zoom, "
        "double-click to reset. The grid lies under the vehicles and its spacing, shown on the scale bar, "
        "follows the zoom; the view is orthographic, so the bar measures any length parallel to the screen. Thrusts are "
        "numbered as in trajectory.csv. The data are NED; the replay draws them East-North-Up (z flipped, "
        "up is up) so the scene is not upside down. Event marks: green connect, red disconnect, blue "
        f"docked. {thinning}.</p>"
    )


def render_report(data: ResultData, *, max_samples: int = HTML_MAX_SAMPLES) -> str:
    """Render the report of a loaded result folder as one HTML document.

    Parameters
    ----------
    data : ResultData
        From :func:`murkit.report.result_data.load_result`.
    max_samples : int
        Most samples per series in the page (at least 2).

    Returns
    -------
    str
        A complete, self-contained HTML document.
    """
    max_samples = max(int(max_samples), 2)
    idx = downsample_indices(data.t.size, max_samples)
    figures: list[tuple[str, str, go.Figure | None]] = []
    deg = float(np.degrees(1.0))
    if data.modules:
        figures += [
            ("fig-positions", "Position", _state_figure(
                data, idx, [("N [m]", 0, 1.0), ("E [m]", 1, 1.0), ("D [m]", 2, 1.0)], "Position (NED)")),
            ("fig-attitude", "Attitude", _state_figure(
                data, idx, [("roll [deg]", 3, deg), ("pitch [deg]", 4, deg), ("yaw [deg]", 5, deg)],
                "Attitude")),
            ("fig-velocity", "Body velocity", _state_figure(
                data, idx, [("u [m/s]", 6, 1.0), ("v [m/s]", 7, 1.0), ("w [m/s]", 8, 1.0),
                            ("p [deg/s]", 9, deg), ("q [deg/s]", 10, deg), ("r [deg/s]", 11, deg)],
                "Body velocity", cols=2)),
            ("fig-north-east", "North–East", _north_east_figure(data, idx)),
            ("fig-thrusters", "Thrusters", _thruster_figure(data, idx)),
        ]  # fmt: skip
    figures += [
        ("fig-formation", "Formation", formation_figure(data)),
        ("fig-control", "Control", _control_figure(data)),
        ("fig-bearings", "Camera bearings", _bearings_figure(data)),
        ("fig-bands", "Sweep bands", _bands_figure(data)),
        ("fig-metrics", "Sweep metrics", _metrics_figure(data)),
    ]
    shown = [(fid, title, fig) for fid, title, fig in figures if fig is not None]
    payload = {
        "replay": _replay_payload(data, idx),
        "figures": [{"id": fid, "figure": fig.to_plotly_json()} for fid, _, fig in shown],
    }
    data_json = json.dumps(payload, cls=plotly.utils.PlotlyJSONEncoder, separators=(",", ":"))
    data_json = data_json.replace("<", "\\u003c")  # JSON-safe; nothing inside can close the <script>

    body = [_section("Results", overview_html(data))]
    if data.modules:
        body.append(_section("3-D replay", _replay_html(data, idx, max_samples)))
    tables = {"fig-formation": formation_tables(data)}  # shown under their figure
    for fid, title, _ in shown:
        body.append(_section(title, f'<div id="{fid}" class="plot"></div>' + tables.get(fid, "")))
    if data.metrics is not None:
        body.append(_section("Sweep metric statistics", _metrics_table(data)))
    body.append(
        "<section><details id='full-summary'><summary>Full summary (summary.json)</summary>"
        + _summary_table(data.summary)
        + "</details></section>"
    )
    generated = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = _title(data)
    modules = f"modules {html.escape(', '.join(data.module_names))}, " if data.modules else ""
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>murkit report: {html.escape(title)}</title>"
        f"<style>{_asset('report.css')}</style></head><body>"
        f"<header><h1>murkit report: {html.escape(title)}</h1><p>{html.escape(data.kind)} run, "
        f"{modules}{html.escape(str(data.folder))}; generated {generated} by murkit "
        f"{__version__}. Dashed lines on the plots mark events (green connect, red disconnect, blue docked, "
        "orange thruster fault, purple fault detected)."
        "</p></header><main>" + "".join(body) + "</main>"
        f'<script type="application/json" id="murkit-data">{data_json}</script>'
        f"<script>{_script_safe(plotly.offline.get_plotlyjs())}</script>"
        f"<script>{_script_safe(_asset('report.js'))}</script>"
        f"<script>{_script_safe(_asset('replay.js'))}</script>"
        "</body></html>\n"
    )


def write_report(result_dir: str | Path, path: str | Path | None = None) -> Path:
    """Write the self-contained HTML report of a result folder.

    Parameters
    ----------
    result_dir : str or Path
        A murkit result folder (``trajectory.csv`` and ``summary.json``, or a sweep's tables).
    path : str or Path, optional
        Output file; default ``result_dir/report.html`` (replaced if present).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    MurkitInputError
        If the folder is not a readable result folder.
    """
    data = load_result(result_dir, max_rows=HTML_MAX_SAMPLES)
    out = Path(path) if path is not None else data.folder / "report.html"
    atomic_write_text(out, render_report(data))
    return out
