"""The formation timeline of a target morphology in the report (issue 18: "the report draws it").

A docking run with a target (``murkit dock`` on such a scenario, ``murkit demo --vehicles 4``) writes in
``summary.json`` which pair captured when (``formation``: ``t`` null for a pair still open, ``welded`` when
the plant welded it), the smallest gap between the hulls of every two vehicles (``hull_gaps``, m, negative
for an overlap) and the smallest such gap between vehicles that are not a pair (``min_clearance``, m). This
module reads them and draws:

* the distance between the origins of each pair's two vehicles against time (from ``trajectory.csv``), each
  capture marked, so one sees which pair closed when;
* the parts as they form: every vehicle is a part of its own at the start; at each capture the parts of the
  pair's two vehicles join (connected components of the captured pairs), one bar per vehicle coloured by
  the part it belongs to;
* a table of the captures in time order with the parts after each, and a table of the hull gaps.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from murkit.errors import DataError
from murkit.multibody.morphology import connected_groups
from murkit.report.result_data import ResultData
from murkit.results import printable

PART_COLOURS: tuple[str, ...] = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
"""Colours of the parts panel: a part takes the colour of its first member's place among the vehicles (the
report's module colours), so a vehicle keeps its colour until it joins a part led by another."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Capture:
    """One pair of the target and when it was captured.

    Parameters
    ----------
    pair : str
        The pair's label (``"v1.back-v2.front"``).
    between : tuple of two str
        Its two vehicles.
    t : float or None
        Capture time, s; None while the pair is open.
    welded : bool
        Whether the plant welded it on capture.
    """

    pair: str
    between: tuple[str, str]
    t: float | None
    welded: bool


def _fail(data: ResultData, message: str, key: str) -> DataError:
    return DataError(printable(message), file=printable(str(data.folder / "summary.json")), key=key)


def captures(data: ResultData) -> tuple[Capture, ...]:
    """The ``formation`` entries of the folder's summary, captured pairs first in time order.

    Returns
    -------
    tuple of Capture
        Empty when the summary has no ``formation`` (a run without a target).

    Raises
    ------
    DataError
        If an entry is malformed (naming ``summary.json`` and the entry's key).
    """
    rows = data.summary.get("formation")
    if rows is None:
        return ()
    if not isinstance(rows, list):
        raise _fail(data, f"expected a list of pairs, got {type(rows).__name__}", "formation")
    out = []
    for i, row in enumerate(rows):
        key = f"formation[{i}]"
        if not isinstance(row, dict):
            raise _fail(data, f"expected a mapping, got {type(row).__name__}", key)
        between = row.get("between")
        if not (isinstance(between, list) and len(between) == 2 and all(isinstance(v, str) for v in between)):
            raise _fail(data, f"expected two vehicle names, got {between!r}", f"{key}.between")
        t = row.get("t")
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t)):
            raise _fail(data, f"expected a time in s or null, got {t!r}", f"{key}.t")
        label = row.get("pair")
        out.append(
            Capture(
                pair=label if isinstance(label, str) else "-".join(between),
                between=(between[0], between[1]),
                t=None if t is None else float(t),
                welded=bool(row.get("welded", False)),
            )
        )
    return tuple(sorted(out, key=lambda c: (c.t is None, c.t or 0.0)))


def parts_timeline(
    rows: tuple[Capture, ...], vehicles: tuple[str, ...], t0: float = 0.0
) -> list[tuple[float, tuple[tuple[str, ...], ...]]]:
    """The parts (connected components of the captured pairs) from ``t0`` and after each capture time.

    Parameters
    ----------
    rows : tuple of Capture
        :func:`captures`.
    vehicles : tuple of str
        Every vehicle, in file order (each one a part of its own at ``t0``).
    t0 : float
        Start of the run, s.

    Returns
    -------
    list of (t, parts)
        ``t`` in s; ``parts`` sorted by their first member's place in ``vehicles``, members in that order.
        Captures at the same time make one entry.
    """
    order = {v: i for i, v in enumerate(vehicles)}
    for c in rows:
        for v in c.between:
            order.setdefault(v, len(order))
    names = sorted(order, key=order.__getitem__)
    captured: list[tuple[str, str]] = []

    def parts() -> tuple[tuple[str, ...], ...]:
        return tuple(tuple(g) for g in connected_groups(names, captured))

    out = [(t0, parts())]
    for c in rows:
        if c.t is None:
            continue
        captured.append((c.between[0], c.between[1]))
        if out[-1][0] == c.t:
            out[-1] = (c.t, parts())
        else:
            out.append((c.t, parts()))
    return out


def _pair_distances(fig: go.Figure, data: ResultData, rows: tuple[Capture, ...]) -> None:
    names = set(data.module_names)
    for i, c in enumerate(rows):
        if not set(c.between) <= names:
            continue
        pa, pb = (data.module(v).p_nb_n for v in c.between)
        d = np.hypot(pa[:, 0] - pb[:, 0], pa[:, 1] - pb[:, 1])
        colour = PART_COLOURS[i % len(PART_COLOURS)]
        fig.add_trace(go.Scatter(x=data.t, y=d, mode="lines", name=c.pair, legendgroup=c.pair,
                                 line={"color": colour, "width": 1.5}), row=1, col=1)  # fmt: skip
        if c.t is not None:
            k = int(np.clip(np.searchsorted(data.t, c.t), 0, data.t.size - 1))
            fig.add_trace(
                go.Scatter(x=[c.t], y=[d[k]], mode="markers", legendgroup=c.pair, showlegend=False,
                           marker={"color": colour, "symbol": "x", "size": 10},
                           hovertext=f"{c.pair} {'welded' if c.welded else 'captured'} at {c.t:.2f} s",
                           hoverinfo="text"), row=1, col=1,
            )  # fmt: skip
    fig.update_yaxes(title_text="origin distance [m]", row=1, col=1)


def _parts_panel(
    fig: go.Figure,
    timeline: list[tuple[float, tuple[tuple[str, ...], ...]]],
    t1: float,
    vehicles: tuple[str, ...],
) -> None:
    ends = [t for t, _ in timeline[1:]] + [t1]
    place = {v: i for i, v in enumerate(vehicles)}
    for (t, parts), t_end in zip(timeline, ends, strict=True):
        for part in parts:
            j = place.get(part[0], 0)
            label = "+".join(part)
            for v in part:
                fig.add_trace(
                    go.Scatter(x=[t, t_end], y=[v, v], mode="lines", showlegend=False,
                               line={"color": PART_COLOURS[j % len(PART_COLOURS)], "width": 10},
                               hovertext=f"{v} in part {label} from {t:.2f} s", hoverinfo="text"),
                    row=2, col=1,
                )  # fmt: skip
    fig.update_yaxes(title_text="part of", type="category", row=2, col=1)
    fig.update_xaxes(title_text="t [s]", row=2, col=1)


def formation_figure(data: ResultData) -> go.Figure | None:
    """The formation timeline (module docstring), or None for a run without a target or a trajectory."""
    rows = captures(data)
    if not rows or not data.modules or data.t.size == 0:
        return None
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08, row_heights=[0.6, 0.4])
    _pair_distances(fig, data, rows)
    timeline = parts_timeline(rows, data.module_names, float(data.t[0]))
    _parts_panel(fig, timeline, float(data.t[-1]), data.module_names)
    for c in rows:
        if c.t is not None:
            fig.add_vline(x=c.t, line_dash="dash", line_width=1, line_color="#1f77b4", row="all", col="all")
    fig.update_layout(
        template="plotly_white",
        height=560,
        title={"text": "Formation timeline (× capture)", "x": 0.01},
        margin={"l": 60, "r": 20, "t": 50, "b": 40},
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 1.0, "xanchor": "right"},
        hovermode="closest",
    )  # fmt: skip
    return fig


def _parts_text(parts: tuple[tuple[str, ...], ...]) -> str:
    return ", ".join("+".join(p) for p in parts)


def formation_tables(data: ResultData) -> str:
    """The captures in time order with the parts after each (``id="formation-table"``) and the hull gaps."""
    rows = captures(data)
    if not rows:
        return ""
    timeline = dict(parts_timeline(rows, data.module_names, float(data.t[0]) if data.t.size else 0.0))
    cells = []
    for c in rows:
        when = f"{c.t:.2f} s" if c.t is not None else "open"
        state = ("welded" if c.welded else "captured") if c.t is not None else "not captured"
        after = _parts_text(timeline[c.t]) if c.t is not None else ""
        cells.append(f"<tr><td>{html.escape(when)}</td><td>{html.escape(c.pair)}</td>"
                     f"<td>{state}</td><td>{html.escape(after)}</td></tr>")  # fmt: skip
    out = ("<p class='note'>Top: the distance between the origins of each pair's two vehicles, × where the "
           "pair was captured (dashed lines: the captures). Bottom: the part each vehicle belongs to; at a "
           "capture the parts of the pair's two vehicles join, and the part takes the colour of its first "
           "vehicle.</p>"
           '<table id="formation-table"><tr><th>t</th><th>pair</th><th>state</th><th>parts after</th></tr>'
           + "".join(cells) + "</table>")  # fmt: skip
    gaps = data.summary.get("hull_gaps")
    if isinstance(gaps, dict) and gaps:
        paired = {frozenset(c.between) for c in rows}
        lines = []
        for key, gap in gaps.items():
            if isinstance(gap, bool) or not isinstance(gap, (int, float)):
                continue
            kind = "pair (docks hull to hull)" if frozenset(str(key).split("~")) in paired else "not a pair"
            lines.append(
                f"<tr><td>{html.escape(str(key))}</td><td>{kind}</td><td>{round(gap, 4) + 0.0:.4f} m</td></tr>"
            )
        out += ('<table id="hull-gaps"><tr><th>vehicles</th><th></th><th>smallest hull gap</th></tr>'
                + "".join(lines) + "</table>")  # fmt: skip
    return out


def formation_rows(data: ResultData) -> list[tuple[str, str]]:
    """The first screen's formation rows: pairs captured, when the last one closed, the smallest clearance."""
    rows = captures(data)
    out: list[tuple[str, str]] = []
    if rows:
        done = [c for c in rows if c.t is not None]
        text = f"{len(done)} of {len(rows)} pairs captured"
        if done:
            text += f", the first at {done[0].t:.2f} s, the last at {done[-1].t:.2f} s"
        out.append(("formation", text))
    clearance = data.summary.get("min_clearance")
    if isinstance(clearance, (int, float)) and not isinstance(clearance, bool) and math.isfinite(clearance):
        required = data.summary.get("clearance")
        extra = f" (required {required:g} m)" if isinstance(required, (int, float)) else ""
        out.append(
            ("smallest clearance", f"{clearance:.3f} m between hulls of vehicles that are not pairs{extra}")
        )
    return out
