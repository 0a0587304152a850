"""The schema of morphology scenario files (spec 00, "Scenario files"): one strict model per section.

Every model is a :class:`~murkit.formats.schema.StrictModel` (unknown keys refused, no coercion, numbers finite
and within the plausibility bounds of :mod:`murkit.formats.limits`); its errors are mapped to file keys by
:func:`murkit.formats.schema_errors.scenario_error_from_validation`. Defaults are read from the dataclasses the sections
become (``SimOptions``, ``ConstraintOptions``, ``Environment``, ``ModuleInput``), so they cannot drift apart.
Checks that need more than one section (module names in connections, events and inputs, PWM ranges, poses)
are the loader's, :mod:`murkit.scenario.morphology`.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from murkit.formats.limits import (
    MAX_DENSITY,
    MAX_DURATION_S,
    MAX_GRAVITY,
    MAX_POSITION_M,
    MAX_STEPS,
    MAX_WRENCH,
)
from murkit.formats.schema import AngleDeg, Duration, Gain, Position, Speed, StrictModel, dataclass_defaults
from murkit.params.vehicle import Environment
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import SimOptions
from murkit.sim.system import ConstraintOptions

MODULE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]{0,63}$")
"""Module names: letters, digits, ``_`` and ``-``, at most 64 characters (they become ``<name>.<field>``
columns and file names, so no dots, spaces or separators)."""

_Wrench = Annotated[float, Field(ge=-MAX_WRENCH, le=MAX_WRENCH)]
_QuatEntry = Annotated[float, Field(ge=-1.5, le=1.5)]
Vec3 = Annotated[list[Position], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[_QuatEntry], Field(min_length=4, max_length=4)]
Speed3 = Annotated[list[Speed], Field(min_length=3, max_length=3)]
Speed6 = Annotated[list[Speed], Field(min_length=6, max_length=6)]
Wrench6 = Annotated[list[_Wrench], Field(min_length=6, max_length=6)]
Angle3 = Annotated[list[AngleDeg], Field(min_length=3, max_length=3)]
Pair = Annotated[list[Annotated[str, Field(max_length=64)]], Field(min_length=2, max_length=2)]
Time = Duration

POINT_PREFIX = "point_"
"""Prefix of a connection's point keys (``point_<module>``); no module name is empty, so no point key is it."""


_ENV = dataclass_defaults(Environment)
"""The environment's defaults (``environment:`` keys left out take these)."""


class EnvironmentSpec(StrictModel):
    """``environment:``: gravity, water density, current, and an optional water surface and sea floor.

    Gravity m/s^2, density kg/m^3, constant current in {n} m/s; ``surface_z`` and ``floor_z`` are depths in m
    (NED, z down); left out: water everywhere and no floor.
    """

    g: Annotated[float, Field(gt=0, le=MAX_GRAVITY)] = _ENV["g"]
    rho: Annotated[float, Field(gt=0, le=MAX_DENSITY)] = _ENV["rho"]
    current: Speed3 = Field(default_factory=lambda: [float(c) for c in _ENV["current_n"]])
    surface_z: Position | None = _ENV["surface_z"]
    floor_z: Position | None = _ENV["floor_z"]

    @model_validator(mode="after")
    def _floor_below_surface(self) -> EnvironmentSpec:
        if self.surface_z is not None and self.floor_z is not None and self.floor_z <= self.surface_z:
            raise ValueError(
                f"floor_z ({self.floor_z} m) must be deeper than surface_z ({self.surface_z} m): z points down"
            )
        return self

    def environment(self) -> Environment:
        """The :class:`~murkit.params.vehicle.Environment` these keys give."""
        return Environment(
            g=self.g,
            rho=self.rho,
            current_n=np.asarray(self.current, dtype=float),
            surface_z=self.surface_z,
            floor_z=self.floor_z,
        )


MAX_BATTERY_V = 1000.0
"""Largest supply voltage a scenario may give, V (a battery, not a grid: a larger number is a unit mistake)."""
_Volt = Annotated[float, Field(gt=0, le=MAX_BATTERY_V)]


def _battery_kind(v: Any) -> str:
    return "table" if isinstance(v, list) else "constant"


BatteryVoltage = Annotated[
    Annotated[_Volt, Tag("constant")]
    | Annotated[Annotated[list[list[float]], Field(min_length=1)], Tag("table")],
    Discriminator(_battery_kind),
]
"""``battery_voltage:`` a constant (V) or a table ``[[t_s, V], ...]`` (rows checked by :mod:`murkit.scenario.battery`)."""


class ModuleSpec(StrictModel):
    """One entry of ``modules:``."""

    preset: Annotated[str, Field(min_length=1, max_length=4096)] | None = None
    params: dict[str, Any] | None = None
    overrides: dict[str, Any] | None = None
    position: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    quaternion: Vec4 | None = None
    euler_deg: Angle3 | None = None
    velocity: Speed6 = Field(default_factory=lambda: [0.0] * 6)
    battery_voltage: BatteryVoltage | None = None


class PwmTableSpec(StrictModel):
    """A PWM time table: rows ``[t, pwm_1, ..., pwm_n]`` (s, us)."""

    table: Annotated[list[list[float]], Field(min_length=1)]
    interpolation: Literal["hold", "linear"] = dataclass_defaults(ModuleInput)["interpolation"]


def _pwm_kind(v: Any) -> str:
    return "PwmTableSpec" if isinstance(v, dict) else "list[float]"


class InputSpec(StrictModel):
    """One entry of ``inputs:``: a constant body wrench and/or PWM per thruster."""

    wrench: Wrench6 | None = None
    pwm: (
        Annotated[
            Annotated[list[float], Tag("list[float]")] | Annotated[PwmTableSpec, Tag("PwmTableSpec")],
            Discriminator(_pwm_kind),
        ]
        | None
    ) = None


class EventSpec(StrictModel):
    """One entry of ``events:``: ``{at: s, connect: [A, B]}`` or ``{at: s, disconnect: [A, B]}``.

    A connect may give ``point: [N, E, D]`` (the common point in {n}, m) or ``ports: [A's, B's]`` (the point is
    A's port); default the midpoint of the two CoMs.
    """

    at: Time
    connect: Pair | None = None
    disconnect: Pair | None = None
    point: Vec3 | None = None
    ports: Pair | None = None


_SIM = dataclass_defaults(SimOptions)
"""The simulator's option defaults: the file format's defaults of ``simulation:`` are these, not copies."""
_FORM = dataclass_defaults(ConstraintOptions)
"""The defaults of how connections are imposed (``constraint_form``, ``orientation``, ``uk_method``)."""


class SimulationSpec(StrictModel):
    """``simulation:``: the run length and :class:`~murkit.sim.simulation.SimOptions` (defaults from it)."""

    duration: Annotated[float, Field(gt=0, le=MAX_DURATION_S)]
    dt: Annotated[float, Field(gt=0, le=MAX_DURATION_S)] = _SIM["dt"]
    integrator: Literal["rk4", "adaptive"] = _SIM["integrator"]
    rtol: Annotated[float, Field(gt=0, le=1.0)] = _SIM["rtol"]
    atol: Annotated[float, Field(gt=0, le=1.0)] = _SIM["atol"]
    drift: Literal["projection", "baumgarte", "none"] = _SIM["drift"]
    baumgarte: Annotated[list[Gain], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: list(_SIM["baumgarte"])
    )
    constraint_form: Literal["body", "ned"] = _FORM["form"]
    orientation: Literal["minimal", "quaternion"] = _FORM["orientation"]
    uk_method: Literal["auto", "udwadia-kalaba", "cholesky", "pinv", "composite"] = _FORM["method"]
    output_every: Annotated[int, Field(ge=1, le=MAX_STEPS)] = _SIM["output_every"]
    project_every: Annotated[int, Field(ge=1, le=MAX_STEPS)] = _SIM["project_every"]
    backend: Literal["compiled", "numpy"] = _SIM["backend"]
    codegen: Literal["auto", "always", "never"] = _SIM["codegen"]
    output_format: Literal["csv", "parquet"] = _SIM["output_format"]
    residual_bound: Annotated[
        list[Annotated[float, Field(gt=0, le=MAX_POSITION_M)]], Field(min_length=2, max_length=2)
    ] = Field(default_factory=lambda: list(_SIM["residual_bound"]))

    def options(self) -> SimOptions:
        """The :class:`~murkit.sim.simulation.SimOptions` these keys give (the others at their defaults)."""
        return SimOptions(
            dt=self.dt,
            integrator=self.integrator,
            rtol=self.rtol,
            atol=self.atol,
            drift=self.drift,
            baumgarte=(self.baumgarte[0], self.baumgarte[1]),
            constraints=ConstraintOptions(
                form=self.constraint_form, orientation=self.orientation, method=self.uk_method
            ),
            output_every=self.output_every,
            project_every=self.project_every,
            backend=self.backend,
            codegen=self.codegen,
            output_format=self.output_format,
            residual_bound=(self.residual_bound[0], self.residual_bound[1]),
        )


class ConnectionSpec(StrictModel):
    """One entry of ``connections:``: ``between: [A, B]`` and ``ports: [A's, B's]`` or ``point_A``, ``point_B``.

    The point keys are named after the modules they belong to, so they are collected into :attr:`points`
    (keyed as written, e.g. ``point_A``) before validation; which names are allowed is checked against
    ``between`` by the loader. Every other key is refused as unknown.
    """

    between: Pair
    ports: Pair | None = None
    points: dict[str, Vec3] = Field(default_factory=dict, alias="point_")  # = POINT_PREFIX

    @model_validator(mode="before")
    @classmethod
    def _collect_points(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data  # refused by the schema as not a mapping
        points = {k: v for k, v in data.items() if isinstance(k, str) and k.startswith(POINT_PREFIX)}
        rest = {k: v for k, v in data.items() if k not in points}
        return {**rest, POINT_PREFIX: points}


class ScenarioSpec(StrictModel):
    """The whole morphology scenario file."""

    murkit: Literal[1]
    name: Annotated[str, Field(min_length=1, max_length=100)]
    environment: EnvironmentSpec = Field(default_factory=EnvironmentSpec)
    modules: dict[str, ModuleSpec] = Field(min_length=1)
    connections: list[ConnectionSpec] = Field(default_factory=list)
    events: list[EventSpec] = Field(default_factory=list)
    inputs: dict[str, InputSpec] = Field(default_factory=dict)
    simulation: SimulationSpec
    # Sections validated by the feature that owns them (strictly, with file and key in every error):
    uncertainties: dict[str, Any] | list[Any] | None = None  # Monte-Carlo sweeps (murkit.sweep)
    controller: dict[str, Any] | None = None  # closed-loop control of the morphology (murkit.assembly)
    faults: list[Any] | None = None  # thruster fault events (murkit.assembly)

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v: str) -> str:
        if any(c in v for c in "/\\") or v in (".", ".."):
            raise ValueError("name must not contain path separators (it names the result folder)")
        if not v.isprintable() or v != v.strip():
            raise ValueError("name must be printable text without leading or trailing spaces")
        return v
