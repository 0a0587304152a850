"""The schema of docking scenario files (spec 00, "Scenario files"; spec 05; Table P7): a model per section.

Every model is a :class:`~murkit.formats.schema.StrictModel` (unknown keys and wrong types refused, nothing
coerced, numbers finite and within :mod:`murkit.formats.limits`). The defaults of optional keys are read from the
dataclasses the sections become (:mod:`murkit.docking.setup`), degrees converted, so they cannot drift apart;
the keys the file requires (the Table P7 tuning, the planar models) have no file default. Checks across keys
are the loader's, :mod:`murkit.scenario.docking`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from murkit.docking.setup import BlueRovPlantOptions, DmpcSettings, DockingScenario, HoldGains, VehicleSpec
from murkit.formats.limits import (
    MAX_ANGLE_DEG,
    MAX_COUNT,
    MAX_DENSITY,
    MAX_GAIN,
    MAX_HORIZON,
    MAX_PARAMETER,
    MAX_POSITION_M,
    MAX_SPEED,
)
from murkit.formats.schema import AngleDeg, Gain, Position, SampleTime, Speed, StrictModel, dataclass_defaults

_DMPC = dataclass_defaults(DmpcSettings)
_VEHICLE = dataclass_defaults(VehicleSpec)
_HOLD = dataclass_defaults(HoldGains)
_BLUEROV = dataclass_defaults(BlueRovPlantOptions)
_SCENARIO = dataclass_defaults(DockingScenario)

_Param = Annotated[float, Field(le=MAX_PARAMETER)]
_Length = Annotated[float, Field(gt=0.0, le=MAX_POSITION_M)]
Vec2 = Annotated[list[Position], Field(min_length=2, max_length=2)]
Speed3 = Annotated[list[Speed], Field(min_length=3, max_length=3)]
Param3 = Annotated[list[_Param], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", max_length=64)]


def _positive(values: Sequence[float], what: str, *, allow_zero: bool = False) -> None:
    for v in values:
        if not math.isfinite(v) or (v < 0.0 if allow_zero else v <= 0.0):
            raise ValueError(f"{what} must be {'non-negative' if allow_zero else 'positive'} finite numbers")


class PlanarModelFile(StrictModel):
    """``vehicles.<name>.model``: the planar model of spec 05 (diagonal M and D)."""

    M_diag: Param3
    D_diag: Param3
    u_max: Param3

    @model_validator(mode="after")
    def _check(self) -> PlanarModelFile:
        _positive(self.M_diag, "M_diag")
        _positive(self.D_diag, "D_diag", allow_zero=True)
        _positive(self.u_max, "u_max")
        return self


class InitialFile(StrictModel):
    """``vehicles.<name>.initial``: position (N, E; m), heading (``yaw`` rad or ``yaw_deg``), velocity."""

    position: Vec2
    yaw: Annotated[float, Field(ge=-math.radians(MAX_ANGLE_DEG), le=math.radians(MAX_ANGLE_DEG))] | None = (
        None
    )
    yaw_deg: AngleDeg | None = None
    velocity: Speed3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])

    @model_validator(mode="after")
    def _check(self) -> InitialFile:
        if (self.yaw is None) == (self.yaw_deg is None):
            raise ValueError("give exactly one of 'yaw' (rad) or 'yaw_deg'")
        return self

    @property
    def yaw_rad(self) -> float:
        """Initial heading, rad."""
        return self.yaw if self.yaw is not None else math.radians(self.yaw_deg or 0.0)


class WeightsFile(StrictModel):
    """Diagonals of the stage-cost weights P (pose error), W (velocity), R (input)."""

    P: Param3
    W: Param3
    R: Param3

    @model_validator(mode="after")
    def _check(self) -> WeightsFile:
        _positive(self.P, "P", allow_zero=True)
        _positive(self.W, "W", allow_zero=True)
        _positive(self.R, "R")
        return self


class CameraFile(StrictModel):
    """``vehicles.<name>.cameras.<camera>``."""

    mounting_angle_deg: Annotated[float, Field(ge=-360.0, le=360.0)]
    half_angle_deg: Annotated[float, Field(gt=0.0, lt=90.0)]
    target: str


class DistanceLimitFile(StrictModel):
    """``vehicles.<name>.distance_limits[i]``: stay within ``d_max`` (m) of an object."""

    object: str
    d_max: _Length


class PortFile(StrictModel):
    """``vehicles.<name>.ports.<port>``: a docking port (body frame position, m; facing, deg from x to starboard)."""

    position: Vec2
    facing_deg: AngleDeg


class VehicleFile(StrictModel):
    """``vehicles.<name>``."""

    model: PlanarModelFile
    initial: InitialFile
    weights: WeightsFile | None = None
    cameras: dict[Name, CameraFile] = Field(default_factory=dict)
    distance_limits: list[DistanceLimitFile] = Field(default_factory=list)
    dock_point: Vec2 = Field(default_factory=lambda: [float(v) for v in _VEHICLE["dock_point"]])
    size: Param3 = Field(default_factory=lambda: [float(v) for v in _VEHICLE["size"]])
    ports: dict[Name, PortFile] = Field(default_factory=dict)
    hull_radius: _Length | None = _VEHICLE["hull_radius"]

    @model_validator(mode="after")
    def _check(self) -> VehicleFile:
        _positive(self.size, "size")
        return self


class SolverFile(StrictModel):
    """``controller.solver``: the local-problem solver and its options (see ``DmpcSettings.solver``).

    ``ipopt`` (stage-wise, expanded, primal–dual warm start), ``fatrop`` (stage structure handed over),
    ``sqp`` (the default: ``sqpmethod`` + a QP solver on the stage structure; ``max_iter`` is the SQP
    iterations per round, 1 = real-time iteration) or ``ipopt-opti-faithful`` (the source's configuration:
    Opti, IPOPT defaults, warm start from the previous sample only; ``expand``, ``warm_start``, ``max_iter``
    and ``options`` do not apply to it). ``max_iter`` left out: the solver's entry of
    :data:`~murkit.docking.setup.DEFAULT_MAX_ITER` (1 for ``sqp``, 200 for IPOPT and fatrop).
    ``final_max_iter`` (``sqp`` only): SQP iterations of each sample's final round, whose plan is applied;
    left out: :data:`~murkit.docking.setup.DEFAULT_FINAL_MAX_ITER` for ``sqp``.
    ``options``: passed to the solver (IPOPT or fatrop sub-options, ``sqpmethod`` options such as ``qpsol``
    and ``qpsol_options``); CasADi refuses unknown ones when the controller is built.
    """

    name: Literal["ipopt", "fatrop", "sqp", "ipopt-opti-faithful"] = _DMPC["solver"]
    expand: bool = _DMPC["expand"]
    warm_start: bool = _DMPC["warm_start"]
    max_iter: Annotated[int, Field(ge=1, le=MAX_COUNT)] = _DMPC["solver_options"]["max_iter"]
    final_max_iter: Annotated[int, Field(ge=1, le=MAX_COUNT)] | None = None
    round_qp: Literal["exact", "gauss-newton"] = _DMPC["round_qp"]
    options: dict[str, Any] = Field(default_factory=dict)


class ControllerFile(StrictModel):
    """``controller``: tuning of the docking MPC (Table P7)."""

    dt: SampleTime
    horizon: Annotated[int, Field(ge=1, le=MAX_HORIZON)]
    rounds: Annotated[int, Field(ge=1, le=MAX_HORIZON)]
    kappa: Annotated[float, Field(gt=0.0, le=MAX_GAIN)]
    gamma: Annotated[float, Field(gt=0.0, le=MAX_GAIN)]
    weights: WeightsFile
    discretisation: Literal["euler", "midpoint", "heun3", "rk4"] = _DMPC["tableau"].name
    cone_margin_deg: Annotated[float, Field(ge=0.0, lt=90.0)] = math.degrees(_DMPC["cone_margin"])
    shift_multipliers: bool = _DMPC["shift_multipliers"]
    solver: SolverFile = Field(default_factory=SolverFile)
    multiplier_update: Literal["subgradient", "nesterov"] = _DMPC["multiplier_update"]
    consensus: Literal["closed-form", "states"] = _DMPC["consensus"]
    time_budget: SampleTime | None = _DMPC["time_budget"]
    stop_gap: Annotated[float, Field(ge=0.0, le=MAX_POSITION_M)] | None = _DMPC["stop_gap"]
    stop_step: Annotated[float, Field(ge=0.0, le=MAX_PARAMETER)] = _DMPC["stop_step"]
    clearance: Annotated[float, Field(ge=0.0, le=MAX_POSITION_M)] = _SCENARIO["clearance"]


class CaptureFile(StrictModel):
    """``capture[i]``: docking detection tolerances of one pair."""

    between: Annotated[list[str], Field(min_length=2, max_length=2)]
    position_tol: _Length = 0.05
    heading_tol_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 5.0
    speed_tol: Annotated[float, Field(gt=0.0, le=MAX_SPEED)] = 0.05


class TargetCaptureFile(StrictModel):
    """``target.capture``: docking detection tolerances of every pair of the target."""

    position_tol: _Length = 0.05
    heading_tol_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 5.0
    speed_tol: Annotated[float, Field(gt=0.0, le=MAX_SPEED)] = 0.05


PortRef = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*\.[A-Za-z][A-Za-z0-9_]*$", max_length=129)]


class TargetFile(StrictModel):
    """``target``: the morphology to assemble, as port pairs ``[vehicle.port, vehicle.port]`` (issue 18)."""

    pairs: Annotated[list[Annotated[list[PortRef], Field(min_length=2, max_length=2)]], Field(min_length=1)]
    capture: TargetCaptureFile = Field(default_factory=TargetCaptureFile)
    weld: bool = _SCENARIO["weld"]
    sequence: Literal["simultaneous", "tree"] = _SCENARIO["sequence"]


class HoldGainsFile(StrictModel):
    """``simulation.bluerov.gains``: the vehicles' own depth and attitude hold."""

    k_z: Gain = _HOLD["k_z"]
    d_z: Gain = _HOLD["d_z"]
    k_att: Gain = _HOLD["k_att"]
    d_att: Gain = _HOLD["d_att"]


class BlueRovFile(StrictModel):
    """``simulation.bluerov``: the 6-DOF plant (preset, hold depth, step, inner-loop period, water, gains)."""

    preset: Annotated[str, Field(min_length=1)] = _BLUEROV["preset"]
    depth: Position = _BLUEROV["depth"]
    dt: SampleTime = _BLUEROV["dt"]
    hold_period: SampleTime = _BLUEROV["hold_period"]
    rho: Annotated[float, Field(gt=0.0, le=MAX_DENSITY)] = _BLUEROV["rho"]
    gains: HoldGainsFile = Field(default_factory=HoldGainsFile)


class SimulationFile(StrictModel):
    """``simulation``: run length and the plant (``planar`` or ``bluerov-6dof``)."""

    samples: Annotated[int, Field(ge=1, le=MAX_COUNT)]
    plant_substeps: Annotated[int, Field(ge=1, le=MAX_HORIZON)] = _SCENARIO["plant_substeps"]
    stop_at_capture: bool = _SCENARIO["stop_at_capture"]
    plant: Literal["planar", "bluerov-6dof"] = _SCENARIO["plant"]
    bluerov: BlueRovFile | None = None


class DockingScenarioFile(StrictModel):
    """The whole docking scenario file."""

    murkit: Literal[1]
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=100)]
    description: str | None = None
    vehicles: Annotated[dict[Name, VehicleFile], Field(min_length=1)]
    objects: dict[Name, Vec2] = Field(default_factory=dict)
    links: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = Field(default_factory=list)
    controller: ControllerFile
    capture: list[CaptureFile] = Field(default_factory=list)
    target: TargetFile | None = None
    simulation: SimulationFile
