"""The strict base of every file schema murkit reads, and its bounded field types.

One :class:`StrictModel` (unknown keys refused, no type coercion, every number finite, validated models frozen)
is the base of the scenario, docking, network, controller and sweep schemas; the field types carry the
plausibility bounds of :mod:`murkit.formats.limits`. Field errors are mapped to file keys by
:func:`murkit.formats.yaml_io.scenario_error_from_validation`.
"""

from __future__ import annotations

from typing import Annotated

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
