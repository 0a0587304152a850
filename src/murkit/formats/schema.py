"""The strict base of every file schema murkit reads, and its bounded field types.

One :class:`StrictModel` (unknown keys refused, no type coercion, every number finite, validated models frozen)
is the base of the scenario, docking, network, controller and sweep schemas; the field types carry the
plausibility bounds of :mod:`murkit.formats.limits`. Field errors are mapped to file keys by
:func:`murkit.formats.schema_errors.scenario_error_from_validation`. A schema's defaults are read from the dataclass
it becomes with :func:`dataclass_defaults`, so the file format and the API cannot drift apart.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from murkit.formats.limits import (
    MAX_ANGLE_DEG,
    MAX_DURATION_S,
    MAX_GAIN,
    MAX_POSITION_M,
    MAX_SAMPLE_TIME_S,
    MAX_SPEED,
)


class StrictModel(BaseModel):
    """Base of murkit's file schemas: unknown keys and coerced types refused, numbers finite, values frozen."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


def dataclass_defaults(cls: type[Any]) -> dict[str, Any]:
    """The defaults of a dataclass's fields, by name (a ``default_factory`` is called once).

    Parameters
    ----------
    cls : dataclass type
        The domain object a file section becomes (e.g. ``SimOptions``).

    Returns
    -------
    dict of str to object
        Every field that has a default; fields without one are left out.

    Raises
    ------
    TypeError
        ``cls`` is not a dataclass.
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


# Field types of the schemas (pydantic), one per kind of quantity:
Position = Annotated[float, Field(ge=-MAX_POSITION_M, le=MAX_POSITION_M)]
"""A coordinate, m."""
Speed = Annotated[float, Field(ge=-MAX_SPEED, le=MAX_SPEED)]
"""A velocity entry, m/s or rad/s."""
AngleDeg = Annotated[float, Field(ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)]
"""An angle, degrees."""
Gain = Annotated[float, Field(ge=0.0, le=MAX_GAIN)]
"""A non-negative gain."""
Duration = Annotated[float, Field(ge=0.0, le=MAX_DURATION_S)]
"""A time or time span, s (from 0)."""
SampleTime = Annotated[float, Field(gt=0.0, le=MAX_SAMPLE_TIME_S)]
"""A controller sample time, period or time budget, s."""
