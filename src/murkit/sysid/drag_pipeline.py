"""The drag identification steps of spec 03 (steps 1-4) chained, as ``murkit identify drag`` runs them.

Per run, the steady segment of the total force ``f_D`` where the carriage is at its set speed
(:mod:`murkit.sysid.steady`), minus the bracket drag at the segment's mean speed
(:mod:`murkit.sysid.bookkeeping`); runs at one speed fused (:mod:`murkit.sysid.fusion`); the drag law fitted
on the fused points (:mod:`murkit.sysid.drag_fit`). Runs without a steady segment are skipped and reported;
fused points can be excluded by hand (by speed) or by the outlier rule. The runs at one speed are fused with
their run-to-run scatter pooled across speeds, and their scatter about the fused points enters the fit's
scale (:mod:`murkit.sysid.replicates`). A fit that cannot be physical is refused, with the likely unit
mistake named (:mod:`murkit.sysid.drag_checks`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NoReturn

import numpy as np

from murkit.sysid.bookkeeping import BracketDrag, hull_drag
from murkit.sysid.data import TowRun
from murkit.sysid.defaults import (
    DEFAULT_OUTLIER_ALPHA,
    DEFAULT_R2_FLOOR,
    ROTATIONAL_AXES,
    TRANSLATIONAL_AXES,
)
from murkit.sysid.drag_checks import (
    UNIT_MISTAKES,
    DragFitError,
    axis_kind,
    physical_problems,
    refusal_message,
)
from murkit.sysid.drag_fit import DragFit, fit_drag
from murkit.sysid.fusion import FusedPoint, RunPoint
from murkit.sysid.replicates import PooledFusion, pool_runs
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
    relative_scatter : float
        Run-to-run scatter as a fraction of the drag, pooled across speeds
        (:func:`murkit.sysid.replicates.relative_scatter`; 0 without repeated runs).
    """

    axis: str
    records: tuple[SegmentRecord, ...]
    points: tuple[FusedPoint, ...]
    fit: DragFit
    bracket: BracketDrag
    relative_scatter: float = 0.0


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


def fit_drag_runs(
    points: Sequence[RunPoint],
    *,
    axis: str,
    exclude_speeds: Sequence[float] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
) -> tuple[PooledFusion, DragFit]:
    """Fuse runs with their scatter pooled across speeds and fit the drag law (steps 2 and 4).

    Parameters
    ----------
    points : sequence of RunPoint
        One per usable run: speed (m/s or rad/s), steady hull drag (N or N m) and the variance of that mean.
    axis : str
        For messages.
    exclude_speeds : sequence of float
        Fused points at these speeds are excluded by hand.
    outlier_alpha : float or None
        Outlier rule level (``None``: off).

    Returns
    -------
    fusion : PooledFusion
        The fused points (:func:`murkit.sysid.replicates.pool_runs`).
    fit : DragFit
        The fit on them, with the runs' scatter about them pooled into its scale (the pure error).

    Raises
    ------
    ValueError
        Fewer than 3 runs, or an excluded speed that matches no point.
    """
    if len(points) < 3:
        raise ValueError(f"{axis}: {len(points)} runs with a steady segment; the drag fit needs at least 3")
    fusion = pool_runs(points)
    fused = fusion.points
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
        pure_error=(fusion.pure_error_ss, fusion.pure_error_dof),
    )
    return fusion, fit


def _fit_axis(
    runs: Sequence[TowRun],
    axis: str,
    bracket: BracketDrag,
    steady: SteadyOptions,
    exclude_speeds: Sequence[float],
    outlier_alpha: float | None,
) -> DragAxisResult:
    """Steps 1-4 without the physical checks."""
    records = drag_run_records(runs, bracket=bracket, steady=steady)
    pts = [
        RunPoint(label=r.label, speed=float(r.speed), mean=float(r.value), variance=float(r.variance))
        for r in records
        if r.used and r.speed is not None and r.value is not None and r.variance is not None
    ]
    fusion, fit = fit_drag_runs(pts, axis=axis, exclude_speeds=exclude_speeds, outlier_alpha=outlier_alpha)
    return DragAxisResult(
        axis=axis,
        records=tuple(records),
        points=fusion.points,
        fit=fit,
        bracket=bracket,
        relative_scatter=fusion.relative_scatter,
    )


def identify_drag(
    runs: Sequence[TowRun],
    *,
    axis: str,
    bracket: BracketDrag | None = None,
    steady: SteadyOptions = DEFAULT_STEADY,
    exclude_speeds: Sequence[float] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    r2_floor: float | None = DEFAULT_R2_FLOOR,
) -> DragAxisResult:
    """Run steps 1-4 for one axis (module docstring) and refuse a fit that cannot be physical.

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
    r2_floor : float or None
        Smallest accepted ``R^2`` (``None``: not checked).

    Returns
    -------
    DragAxisResult

    Raises
    ------
    DragFitError
        The fit cannot be physical (:mod:`murkit.sysid.drag_checks`); the message names the likely unit
        mistake where converting the data undoes it.
    ValueError
        Too few usable points, or an excluded speed that matches no point.
    """
    if axis not in TRANSLATIONAL_AXES + ROTATIONAL_AXES:
        raise ValueError(f"unknown axis '{axis}'")
    br = default_bracket(axis) if bracket is None else bracket
    res = _fit_axis(runs, axis, br, steady, exclude_speeds, outlier_alpha)
    problems = physical_problems(res.fit, res.points, axis=axis, r2_floor=r2_floor)
    if problems:
        _refuse(runs, res, problems, br, steady, exclude_speeds, outlier_alpha, r2_floor)
    return res


def _refuse(
    runs: Sequence[TowRun],
    res: DragAxisResult,
    problems: Sequence[str],
    bracket: BracketDrag,
    steady: SteadyOptions,
    exclude_speeds: Sequence[float],
    outlier_alpha: float | None,
    r2_floor: float | None,
) -> NoReturn:
    """Try the unit mistakes of :mod:`murkit.sysid.drag_checks` and raise the refusal naming the likely one."""
    files = sorted({r.file for r in runs})
    force_cols = next((r.force_columns for r in runs if r.force_columns), ("force",))
    for mistake in UNIT_MISTAKES[axis_kind(res.axis)]:
        f = mistake.factor
        if mistake.quantity == "force":
            fixed = [dataclasses.replace(r, force=r.force * f) for r in runs]
            excl, cols = list(exclude_speeds), force_cols
        else:
            fixed = [dataclasses.replace(r, speed=r.speed * f) for r in runs]
            excl, cols = [u * f for u in exclude_speeds], ("speed",)
        try:
            alt = _fit_axis(fixed, res.axis, bracket, steady, excl, outlier_alpha)
        except ValueError:
            continue
        if physical_problems(alt.fit, alt.points, axis=res.axis, r2_floor=r2_floor):
            continue
        c = alt.fit.fit
        detail = (
            f"with column {', '.join(cols)} multiplied by {f:.6g} the fit is physical: c1 = {c.params[0]:.4g}, "
            f"c2 = {c.params[1]:.4g}, R^2 = {c.r2:.4f}; convert the file to SI units (murkit reads N, N m, "
            "m/s, rad/s)"
        )
        if mistake.quantity == "force" and (bracket.quadratic or bracket.linear):
            detail += (
                f"; if they are in {'N m' if axis_kind(res.axis) == 'rotational' else 'N'}, the bracket drag "
                f"subtracted, {bracket.quadratic:g} |u| u + {bracket.linear:g} u, exceeds them (--bracket, "
                "--no-bracket)"
            )
        message = refusal_message(res.axis, problems, mistake.cause, detail)
        raise DragFitError(message, files=files, columns=cols)
    detail = (
        "No unit mistake (kgf, cm/s, deg/s) explains it; check the bracket drag (--bracket, --no-bracket), "
        "the sign convention (drag counted positive along the speed), the axis, or exclude a bad speed "
        "(--exclude-speed)"
    )
    raise DragFitError(refusal_message(res.axis, problems, None, detail), files=files)
