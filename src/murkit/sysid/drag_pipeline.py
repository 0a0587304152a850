"""The drag identification steps of spec 03 (steps 1-4) chained, as ``murkit identify drag`` runs them.

Per run, the steady segment of the total force ``f_D`` where the carriage is at its set speed
(:mod:`murkit.sysid.steady`), minus the bracket drag at the segment's mean speed
(:mod:`murkit.sysid.bookkeeping`); runs at one speed fused (:mod:`murkit.sysid.fusion`); the drag law fitted
on the fused points (:mod:`murkit.sysid.drag_fit`). Runs without a steady segment are skipped and reported;
fused points can be excluded by hand (by speed) or by the outlier rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.sysid.bookkeeping import BracketDrag, hull_drag
from murkit.sysid.data import TowRun
from murkit.sysid.defaults import DEFAULT_OUTLIER_ALPHA, ROTATIONAL_AXES, TRANSLATIONAL_AXES
from murkit.sysid.drag_fit import DragFit, fit_drag
from murkit.sysid.fusion import FusedPoint, RunPoint, fuse_runs
from murkit.sysid.segments import DEFAULT_STEADY, SegmentRecord, SteadyOptions
from murkit.sysid.steady import NoSteadySegmentError, drop_settling, set_speed_mask

EXCLUDE_SPEED_TOLERANCE = 0.01
"""A hand exclusion ``--exclude-speed U`` matches fused points within ``max(1 %, 0.01) `` of ``U``."""


@dataclass(frozen=True, kw_only=True, slots=True)
class DragAxisResult:
    """Drag identification of one axis.

    Attributes
    ----------
    axis : str
        ``surge`` ... ``yaw``.
    records : tuple of SegmentRecord
        Every run, used or skipped.
    points : tuple of FusedPoint
        Fused points (the fit's data, in order).
    fit : DragFit
    bracket : BracketDrag
        The bracket drag that was subtracted.
    """

    axis: str
    records: tuple[SegmentRecord, ...]
    points: tuple[FusedPoint, ...]
    fit: DragFit
    bracket: BracketDrag


def default_bracket(axis: str) -> BracketDrag:
    """Table P6 bracket drag on translational axes; none on rotational axes (a rotating rig)."""
    if axis in ROTATIONAL_AXES:
        return BracketDrag(quadratic=0.0, linear=0.0)
    return BracketDrag()


def drag_run_records(
    runs: Sequence[TowRun], *, bracket: BracketDrag, steady: SteadyOptions = DEFAULT_STEADY
) -> list[SegmentRecord]:
    """Steady segment and bookkeeping of every run (module docstring, drag).

    Parameters
    ----------
    runs : sequence of TowRun
    bracket : BracketDrag
        Subtracted at the segment's mean speed.
    steady : SteadyOptions

    Returns
    -------
    list of SegmentRecord
    """
    out = []
    for run in runs:
        mask = drop_settling(run.t, set_speed_mask(run.t, run.speed), steady.settle_s)
        if not mask.any():
            reason = f"the carriage holds its set speed for less than the settling time {steady.settle_s:g} s"
            out.append(SegmentRecord(label=run.label, used=False, reason=reason))
            continue
        try:
            seg = steady.find(run.t, run.force, mask)
        except NoSteadySegmentError as err:
            out.append(SegmentRecord(label=run.label, used=False, reason=str(err)))
            continue
        speed = float(np.mean(run.speed[seg.start : seg.stop]))
        out.append(
            SegmentRecord(
                label=run.label,
                used=True,
                segment=seg,
                speed=speed,
                value=float(hull_drag(seg.mean, speed, bracket)),
                variance=seg.var_of_mean,
            )
        )
    return out


def identify_drag(
    runs: Sequence[TowRun],
    *,
    axis: str,
    bracket: BracketDrag | None = None,
    steady: SteadyOptions = DEFAULT_STEADY,
    exclude_speeds: Sequence[float] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
) -> DragAxisResult:
    """Run steps 1-4 for one axis (module docstring).

    Parameters
    ----------
    runs : sequence of TowRun
    axis : str
        ``surge`` ... ``yaw`` (rotational axes: speed in rad/s, torque in N m, no bracket by default).
    bracket : BracketDrag, optional
        Default :func:`default_bracket`.
    steady : SteadyOptions
    exclude_speeds : sequence of float
        Fused points at these speeds are excluded by hand.
    outlier_alpha : float or None
        Outlier rule level (``None``: off).

    Returns
    -------
    DragAxisResult

    Raises
    ------
    ValueError
        Too few usable points, or an excluded speed that matches no point.
    """
    if axis not in TRANSLATIONAL_AXES + ROTATIONAL_AXES:
        raise ValueError(f"unknown axis '{axis}'")
    br = default_bracket(axis) if bracket is None else bracket
    records = drag_run_records(runs, bracket=br, steady=steady)
    pts = [
        RunPoint(label=r.label, speed=float(r.speed), mean=float(r.value), variance=float(r.variance))
        for r in records
        if r.used and r.speed is not None and r.value is not None and r.variance is not None
    ]
    if len(pts) < 3:
        raise ValueError(f"{axis}: {len(pts)} runs with a steady segment; the drag fit needs at least 3")
    fused = fuse_runs(pts)
    speeds = np.array([p.speed for p in fused])
    exclude: list[int] = []
    for u in exclude_speeds:
        hit = np.flatnonzero(
            np.abs(speeds - u) <= max(EXCLUDE_SPEED_TOLERANCE * abs(u), EXCLUDE_SPEED_TOLERANCE)
        )
        if hit.size == 0:
            raise ValueError(
                f"{axis}: no fused point at speed {u:g} to exclude (points: {np.round(speeds, 4)})"
            )
        exclude.extend(int(i) for i in hit)
    fit = fit_drag(
        speeds,
        np.array([p.mean for p in fused]),
        variances=np.array([p.variance for p in fused]),
        exclude=exclude,
        outlier_alpha=outlier_alpha,
    )
    return DragAxisResult(axis=axis, records=tuple(records), points=tuple(fused), fit=fit, bracket=br)
