"""The identification steps of spec 03 chained, as ``murkit identify`` runs them.

The drag chain (steps 1-4) lives in :mod:`murkit.sysid.drag_pipeline`, the thruster chain on time series
(step 5) in :mod:`murkit.sysid.thruster_pipeline`, the steady-segment settings and records both use in
:mod:`murkit.sysid.segments`; this module gathers their public names.
"""

from __future__ import annotations

from murkit.sysid.drag_pipeline import (
    EXCLUDE_SPEED_TOLERANCE,
    DragAxisResult,
    default_bracket,
    drag_run_records,
    identify_drag,
)
from murkit.sysid.segments import SegmentRecord, SteadyOptions
from murkit.sysid.thruster_pipeline import (
    DEAD_ZONE_REASON,
    HULL_FD_STEP,
    HullDrag,
    KtPoint,
    ThrusterResult,
    bollard_step_records,
    identify_thruster,
    tow_step_records,
)

__all__ = [
    "DEAD_ZONE_REASON",
    "EXCLUDE_SPEED_TOLERANCE",
    "HULL_FD_STEP",
    "DragAxisResult",
    "HullDrag",
    "KtPoint",
    "SegmentRecord",
    "SteadyOptions",
    "ThrusterResult",
    "bollard_step_records",
    "default_bracket",
    "drag_run_records",
    "identify_drag",
    "identify_thruster",
    "tow_step_records",
]
