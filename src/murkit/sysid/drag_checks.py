"""Drag fits that cannot be physical, and the unit mistake that most likely made them (issue 16 item 6).

A hull's drag opposes its motion and grows with speed, so a fitted law ``f_D(u) = c1 |u| u + c2 u``
(:mod:`murkit.sysid.drag_fit`) is refused when:

- a fused drag point opposes its speed's sign by more than :data:`NEGATIVE_POINT_SIGMA` of its own standard
  deviation (from its runs' noise and scatter, :mod:`murkit.sysid.replicates`, not from the fit): the towing
  rig measured less than the bracket's drag, or a sign convention is reversed;
- ``R^2`` of the included points is below the floor (:data:`murkit.sysid.defaults.DEFAULT_R2_FLOOR`): the
  points do not follow the law;
- every coefficient ended on its bound ``0`` (no drag at all); one coefficient at zero is a physical reduced
  law (a purely quadratic surge) and is only reported as such;
- the largest speed is above :data:`MAX_PLAUSIBLE_SPEED` (m/s, or rad/s on a rotating rig): no towing tank
  moves a small ROV that fast.

When a fit is refused, the common unit mistakes are tried (:data:`UNIT_MISTAKES`: forces in kilogram-force,
speeds in cm/s, rotating-rig torques in kgf m, rates in deg/s): the data are converted as if the mistake had
been made and refitted; a conversion that makes the fit physical is named as the likely cause, with the file
and column.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.sysid.defaults import ROTATIONAL_AXES
from murkit.sysid.drag_fit import DragFit
from murkit.sysid.fusion import FusedPoint

NEGATIVE_POINT_SIGMA = 3.0
"""A drag point opposing its speed by more than this many of its standard deviations is not noise."""
MAX_PLAUSIBLE_SPEED = {"translational": 10.0, "rotational": 20.0}
"""Largest plausible tow speed of a small ROV, m/s (a BlueROV2 tops out near 1.5 m/s), and largest plausible
rate of a rotating rig, rad/s (about 3 turns per second)."""
STANDARD_GRAVITY = 9.80665
"""One kilogram-force in newtons."""


@dataclass(frozen=True, kw_only=True, slots=True)
class UnitMistake:
    """A unit mistake the diagnosis tries (module docstring).

    Attributes
    ----------
    quantity : str
        ``"force"`` or ``"speed"``: which column it is in.
    factor : float
        What the column is multiplied by to undo it (kgf -> N: ``g``; cm/s -> m/s: 0.01).
    cause : str
        How the cause is named to the user.
    """

    quantity: str
    factor: float
    cause: str


UNIT_MISTAKES = {
    "translational": (
        UnitMistake(quantity="force", factor=STANDARD_GRAVITY, cause="the forces look like kilogram-force"),
        UnitMistake(quantity="speed", factor=0.01, cause="the speeds look like cm/s"),
    ),
    "rotational": (
        UnitMistake(quantity="force", factor=STANDARD_GRAVITY, cause="the torques look like kgf m"),
        UnitMistake(quantity="speed", factor=math.pi / 180.0, cause="the rates look like deg/s"),
    ),
}
"""The mistakes tried per kind of axis, in order."""


class DragFitError(ValueError):
    """A drag fit that cannot be physical (the message gives the diagnosis and the likely cause).

    Parameters
    ----------
    message : str
    files : sequence of str
        The data files of the axis.
    columns : sequence of str
        The columns the likely cause sits in (empty when no cause was found).
    """

    def __init__(self, message: str, *, files: Sequence[str] = (), columns: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.files = tuple(files)
        self.columns = tuple(columns)


def axis_kind(axis: str) -> str:
    """``"rotational"`` or ``"translational"``."""
    return "rotational" if axis in ROTATIONAL_AXES else "translational"


def physical_problems(
    fit: DragFit, points: Sequence[FusedPoint], *, axis: str, r2_floor: float | None
) -> list[str]:
    """Why a drag fit cannot be physical (module docstring); empty when it can.

    Parameters
    ----------
    fit : DragFit
    points : sequence of FusedPoint
        The fit's data, in order (speed m/s or rad/s, drag N or N m).
    axis : str
    r2_floor : float or None
        Smallest accepted ``R^2`` (``None``: not checked).

    Returns
    -------
    list of str
        One sentence per problem.
    """
    lsq = fit.fit
    kind = axis_kind(axis)
    unit = "rad/s" if kind == "rotational" else "m/s"
    what = "torque" if kind == "rotational" else "drag"
    out = []
    speeds = np.array([p.speed for p in points])
    fastest = float(np.max(np.abs(speeds)))
    if fastest > MAX_PLAUSIBLE_SPEED[kind]:
        out.append(
            f"speeds up to {fastest:.4g} {unit}, above the plausible {MAX_PLAUSIBLE_SPEED[kind]:g} {unit}"
        )
    sd = np.sqrt(np.array([p.variance for p in points]))
    signed = np.array([p.mean for p in points]) * np.sign(speeds)
    negative = np.flatnonzero(lsq.included & (signed < -NEGATIVE_POINT_SIGMA * sd) & (speeds != 0.0))
    if negative.size:
        listed = ", ".join(f"{points[i].mean:.3g} at {points[i].speed:.3g}" for i in negative[:5])
        out.append(
            f"{negative.size} of {int(lsq.included.sum())} fused {what} points oppose their speed "
            f"({listed}{', ...' if negative.size > 5 else ''})"
        )
    if r2_floor is not None and not lsq.r2 >= r2_floor:
        out.append(f"R^2 = {lsq.r2:.3g} is below the floor {r2_floor:g}")
    if bool(np.all(lsq.at_bound)):
        out.append("both coefficients ended on their bound 0 (no drag at all)")
    return out


def refusal_message(axis: str, problems: Sequence[str], cause: str | None, detail: str) -> str:
    """The one paragraph a refused drag fit prints.

    Parameters
    ----------
    axis : str
    problems : sequence of str
        From :func:`physical_problems`.
    cause : str or None
        The unit mistake found, or None.
    detail : str
        What the converted data give, or the other likely causes.

    Returns
    -------
    str
    """
    head = f"{axis}: the drag fit cannot be physical: {'; '.join(problems)}"
    if cause is None:
        return f"{head}. {detail}; no preset was written"
    return f"{head}. Likely cause: {cause} ({detail}); no preset was written"
