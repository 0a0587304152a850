"""The report's first screen: the results of a run in words, units and sensible rounding.

Rows appear only where the folder has the value (no empty rows): status, simulated and wall time, real-time
factor, docking (when and between which modules), the largest weld residuals, the energy balance with every
term (and why it cannot close in a current), tracking errors, faults and their detection, camera bearings, and
for sweeps the sample count; for a target morphology, the pairs captured and the smallest hull clearance
(:mod:`murkit.report.formation`). Everything else stays in the folded full summary.
"""

from __future__ import annotations

import html
import math
from typing import Any

from murkit.report.formation import formation_rows
from murkit.report.result_data import ResultData

ENERGY_TERMS: tuple[tuple[str, str], ...] = (
    ("initial_J", "initial"),
    ("final_J", "final"),
    ("kinetic_J", "kinetic (final)"),
    ("potential_J", "potential (final)"),
    ("thruster_work_J", "thruster work"),
    ("external_work_J", "work of external wrenches"),
    ("dissipated_J", "dissipated by damping"),
    ("projections_J", "removed by weld projections"),
    ("error_J", "balance error"),
)
"""``summary.json`` ``energy`` keys in the order the first screen lists them."""

BALANCE_NOTE_THRESHOLD: float = 0.01
"""Relative balance error above which the first screen says why the balance does not close."""


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def quantity(value: float, unit: str, digits: int = 3) -> str:
    """A value with ``digits`` significant digits (plain notation from 1e-3 to 1e6) and its unit."""
    if value == 0.0:
        text = "0"
    elif 1e-3 <= abs(value) < 1e6:
        decimals = max(0, digits - 1 - math.floor(math.log10(abs(value))))
        text = f"{value:.{decimals}f}"
    else:
        text = f"{value:.{digits - 1}e}"
    return f"{text} {unit}".strip()


def _get(summary: dict[str, Any], *path: str) -> Any:
    node: Any = summary
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _timing(s: dict[str, Any]) -> list[tuple[str, str]]:
    rows = []
    t_reached, duration = _num(s.get("t_reached")), _num(s.get("duration"))
    if t_reached is not None and duration is not None and t_reached < duration:
        rows.append(("simulated", f"{quantity(t_reached, 's')} of {quantity(duration, 's')}"))
    elif duration is not None:
        rows.append(("simulated", quantity(duration, "s")))
    wall = _num(s.get("wall_time"))
    if wall is not None:
        rows.append(("wall time", quantity(wall, "s")))
    rtf = _num(s.get("real_time_factor"))
    if rtf is not None:
        rows.append(("real-time factor", f"{quantity(rtf, '')}× (simulated s per wall s)"))
    return rows


def _docking(data: ResultData) -> list[tuple[str, str]]:
    s = data.summary
    docked = [e for e in data.events if e.type == "docked"]
    when = s.get("docking_time")
    t_all = _num(when)
    if "formation" in s:  # a target: docked when the last pair closed (the formation row says which did)
        if t_all is not None:
            return [("docked at", f"{quantity(t_all, 's')} (every pair of the target)")]
        return [("docked", "not every pair of the target")]
    if docked:
        e = docked[0]
        return [("docked at", f"{quantity(e.t, 's')} ({' and '.join(e.between)})")]
    if isinstance(when, str):
        return [("docked", when)]
    t_docked = _num(when)
    if t_docked is not None:
        return [("docked at", quantity(t_docked, "s"))]
    return []


def _residuals(s: dict[str, Any]) -> list[tuple[str, str]]:
    res = s.get("max_constraint_residuals")
    if not isinstance(res, dict):
        return []
    parts = []
    for key, unit, label in (("position_m", "m", "position"), ("angle_rad", "rad", "angle")):
        v = _num(res.get(key))
        if v is not None:
            parts.append(f"{label} {quantity(v, unit, 2)}")
    return [("largest weld residual", ", ".join(parts))] if parts else []


def _energy(s: dict[str, Any]) -> list[tuple[str, str]]:
    energy = s.get("energy")
    if not isinstance(energy, dict):
        return []
    parts = [
        f"{label} {quantity(v, 'J')}"
        for key, label in ENERGY_TERMS
        if (v := _num(energy.get(key))) is not None
    ]
    rows = [("energy balance", "; ".join(parts))]
    relative = _num(energy.get("relative_error"))
    if relative is not None and abs(relative) > BALANCE_NOTE_THRESHOLD:
        rows.append(
            (
                "why it does not close",
                f"the error is {quantity(100 * abs(relative), '%', 2)} of the energy exchanged; in a current "
                "the water does work on the hull through the damping of the relative velocity, which the "
                "balance does not count, so such an error is not a numerical one",
            )
        )
    return rows


def _tracking(s: dict[str, Any]) -> list[tuple[str, str]]:
    rows = []
    v = _num(s.get("tracking_error_max_m"))
    if v is not None:
        rows.append(("largest tracking error", quantity(v, "m")))
    rms = _num(_get(s, "control", "tracking", "rms"))
    if rms is not None:
        rows.append(("RMS tracking error", quantity(rms, "m")))
    for key, label in (("before_fault", "before the fault"), ("after_fault", "after the fault")):
        mx = _num(_get(s, "tracking_error", key, "max"))
        if mx is not None:
            rows.append((f"tracking error {label}", f"max {quantity(mx, 'm')}"))
    return rows


def _faults(data: ResultData) -> list[tuple[str, str]]:
    rows = []
    for e in data.events:
        if e.type not in ("fault", "fault_detected"):
            continue
        d = dict(e.details)
        what = f"thruster {d.get('thruster', '?')} of {d.get('module', '?')}"
        if e.type == "fault":
            rows.append(("fault", f"{what} {d.get('kind', '')} at {quantity(e.t, 's')}".replace("  ", " ")))
        else:
            rows.append(("fault detected", f"{what} at {quantity(e.t, 's')}"))
    return rows


def _cones(s: dict[str, Any]) -> list[tuple[str, str]]:
    v = _num(s.get("max_cone_violation"))
    return [("largest camera-cone violation", quantity(v, "rad"))] if v is not None else []


def overview_rows(data: ResultData) -> list[tuple[str, str]]:
    """The first screen's (label, value text) rows, in reading order; empty values left out."""
    s = data.summary
    rows: list[tuple[str, str]] = []
    status = s.get("status")
    if isinstance(status, str):
        message = s.get("message")
        rows.append(("status", status + (f": {message}" if isinstance(message, str) else "")))
    rows += (
        _timing(s)
        + _docking(data)
        + formation_rows(data)
        + _residuals(s)
        + _energy(s)
        + _tracking(s)
        + _faults(data)
        + _cones(s)
    )
    samples = _num(s.get("samples"))
    if data.kind == "sweep" and samples is not None:
        rows.append(("samples", f"{int(samples)}"))
    return rows


def overview_html(data: ResultData) -> str:
    """The first screen as an HTML table (``id="results"``), or a note when the folder says nothing."""
    rows = overview_rows(data)
    table = (
        '<table id="results">'
        + "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
        + "</table>"
        if rows
        else "<p class='note'>summary.json holds none of the usual results.</p>"
    )
    if not data.modules:
        table += "<p class='note'>No 3-D replay: this folder holds no trajectory.csv, so there is nothing to replay.</p>"
    return table
