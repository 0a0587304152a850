"""What a controlled run reports: tracking errors, fault detection times, rebuilds, and ``control.csv``.

Tracking error is the distance (m) between the combined CoM of the assembly that follows the path and its
reference, from the controller's log (one row per control period). With faults, the report gives the error
over the ``window`` seconds before the first fault's onset and from the onset to the end of the run, and per
fault the detection delay (detection time minus scheduled onset).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from murkit.assembly.controller import AssemblyController
from murkit.results import write_csv

#: Length of the window before the first fault over which the "before" tracking error is taken, s.
BEFORE_WINDOW = 5.0


def _stats(t: np.ndarray, e: np.ndarray, lo: float, hi: float) -> dict[str, Any]:
    sel = (t >= lo) & (t < hi)
    if not np.any(sel):
        return {"window": [lo, hi], "max": None, "rms": None}
    return {
        "window": [float(lo), float(hi)],
        "max": float(np.max(e[sel])),
        "rms": float(np.sqrt(np.mean(e[sel] ** 2))),
    }


def control_summary(controller: AssemblyController, t_end: float) -> dict[str, Any]:
    """Summary keys of a controlled run (JSON-ready).

    Returns keys ``control`` (type, period, reference, waypoints, rebuilds, tracking over the whole run),
    ``faults`` and ``fault_detection`` (when faults were scheduled), ``tracking_error`` (before / after the
    first fault), and flat scalars for the report's summary table: ``fault_detection_time_s`` (first fault),
    ``tracking_error_before_fault_m``, ``tracking_error_after_fault_m`` (max) and ``tracking_error_max_m``.
    """
    cfg = controller.config
    log = controller.log
    t = np.array([r["t"] for r in log]) if log else np.zeros(0)
    e = np.array([r["position_error"] for r in log]) if log else np.zeros(0)
    out: dict[str, Any] = {
        "control": {
            "type": cfg.kind,
            "period": cfg.period,
            "reference": controller.reference,
            "allocation": cfg.allocator,
            "waypoints": [
                {"position": w.position.tolist(), "yaw": w.yaw, "hold": w.hold} for w in cfg.waypoints
            ],
            "rebuilds": controller.rebuilds,
            "detections": [
                {"t": d.t, "module": d.module, "thruster": d.thruster + 1, "loss_N": d.loss}
                for d in controller.detections
            ],
            "tracking": _stats(t, e, 0.0, t_end + 1.0),
        },
        "tracking_error_max_m": float(np.max(e)) if e.size else None,
    }
    if controller.faults is None or not controller.faults.faults:
        return out
    faults = controller.faults.log()
    detections = []
    for k, f in enumerate(controller.faults.faults):
        det = next(
            (d for d in controller.detections if (d.module, d.thruster) == (f.module, f.thruster)), None
        )
        detections.append(
            {
                "module": f.module,
                "thruster": f.thruster + 1,
                "kind": f.kind,
                "at": f.at,
                "effective": faults[k]["effective"],
                "detected": det is not None,
                "t_detected": det.t if det else None,
                "detection_time": (det.t - f.at) if det else None,
                "estimated_loss_N": det.loss if det else None,
                "commanded_thrust_N": det.commanded if det else None,
            }
        )
    false_alarms = [
        {"t": d.t, "module": d.module, "thruster": d.thruster + 1}
        for d in controller.detections
        if not any((d.module, d.thruster) == (f.module, f.thruster) for f in controller.faults.faults)
    ]
    t0 = min(f.at for f in controller.faults.faults)
    before = _stats(t, e, max(0.0, t0 - BEFORE_WINDOW), t0)
    after = _stats(t, e, t0, t_end + 1.0)
    out.update(
        {
            "faults": faults,
            "fault_detection": detections,
            "false_alarms": false_alarms,
            "tracking_error": {"before_fault": before, "after_fault": after},
            "fault_detection_time_s": detections[0]["detection_time"],
            "tracking_error_before_fault_m": before["max"],
            "tracking_error_after_fault_m": after["max"],
        }
    )
    return out


def fault_events(controller: AssemblyController) -> list[dict[str, Any]]:
    """Timeline markers for ``summary.json`` ``events``: ``fault`` at each onset, ``fault_detected`` at each detection."""
    out: list[dict[str, Any]] = []
    if controller.faults is not None:
        for f in controller.faults.faults:
            out.append(
                {"t": f.at, "type": "fault", "module": f.module, "thruster": f.thruster + 1, "kind": f.kind}
            )
    for d in controller.detections:
        out.append({"t": d.t, "type": "fault_detected", "module": d.module, "thruster": d.thruster + 1})
    return out


def write_control_csv(path: Path, controller: AssemblyController, t_offset: float = 0.0) -> Path:
    """Write ``control.csv``: one row per control period of the path-following assembly.

    Columns: t, reference, pose, position and yaw error, desired and achieved wrench, detector residual and
    flags; SI units, rad. ``t_offset`` (s) is added to the time column.
    """
    log = controller.log
    if not log:
        cols = ["t"]
        write_csv(path, cols, np.zeros((0, 1)))
        return path
    cols = list(log[0].keys())
    rows = np.array([[r[c] for c in cols] for r in log], dtype=float)
    rows[:, 0] += t_offset
    write_csv(path, cols, rows)
    return path
