"""The ``controller:`` and ``faults:`` sections of a morphology scenario file, validated strictly.

The scenario loader (:mod:`murkit.scenario.morphology`) passes both sections through raw; this module owns
them. Unknown keys are errors, numbers must be numbers, and every refusal is a
:class:`~murkit.errors.ScenarioError` naming the file and the dotted key. Angles are given in degrees
(``_deg`` keys) and converted here, once.

```yaml
controller:
  type: lqr                 # lqr | mpc
  period: 0.05              # s
  reference: v1             # module whose assembly follows the path (default: first with thrusters)
  setpoint: {position: [0, 0, 1], yaw_deg: 0}       # or waypoints (not both); neither = hold station
  waypoints:
    - {position: [2, 0, 0], yaw_deg: 90, hold: 2}
  speed: 0.2                # m/s along the path
  yaw_rate_deg: 10          # deg/s
  gains: auto               # or {position: m, attitude_deg, velocity: m/s, rate_deg: deg/s,
                            #     integral_time: s, effort: 0..1}
  allocation: {method: qp, rate_limit: 200, weights: {v1: [1, 1, 1, 1, 1, 1]}}
  mpc: {horizon: 15}        # type mpc only
  detection: {enabled: true, threshold: 0.5, explained: 0.8, confirm: 0.2, filter_time: 0.1}
  blend_time: 3             # s
faults:
  - {at: 10, module: v1, thruster: 3, kind: dead}              # thruster: 1-based index or its name
  - {at: 12, module: v2, thruster: t5, kind: stuck, value: 1600}   # stuck PWM, us (omit: last command)
  - {at: 15, module: v2, thruster: 1, kind: weakened, value: 0.5}  # thrust factor
```
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationError

from murkit.assembly.config import ControllerConfig, DetectionOptions, Gains, ThrusterFault
from murkit.assembly.reference import Waypoint
from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.limits import MAX_ANGLE_DEG, MAX_DURATION_S, MAX_PARAMETER, MAX_SPEED
from murkit.formats.schema import AngleDeg, Duration, Position, SampleTime, StrictModel, dataclass_defaults
from murkit.formats.schema_errors import scenario_error_from_validation
from murkit.scenario.morphology import MorphologyScenario

Vec3 = Annotated[list[Position], Field(min_length=3, max_length=3)]
Positive = Annotated[float, Field(gt=0, le=MAX_PARAMETER)]
"""A positive setting (speeds, scales, thresholds, weights, rate limits), within the plausibility bound."""

_CONFIG = dataclass_defaults(ControllerConfig)
"""The controller's defaults: the keys of ``controller:`` left out take these (degrees converted)."""
_GAINS = dataclass_defaults(Gains)
_DETECTION = dataclass_defaults(DetectionOptions)
YAW_RATE_DEG = 10.0
"""Default heading rate of the file format, deg/s (docs/scenario-reference.md). It is the documented contract of
scenario files and differs from the API's ``ControllerConfig.yaw_rate`` (0.2 rad/s, 11.5 deg/s)."""


class WaypointSpec(StrictModel):
    """A waypoint or setpoint: position of the combined CoM in {n} (m), heading (deg), hold time (s)."""

    position: Vec3
    yaw_deg: AngleDeg | None = None
    hold: Duration = dataclass_defaults(Waypoint)["hold"]


class GainsSpec(StrictModel):
    """Bryson scales (acceptable errors) of the LQR weights; defaults those of :class:`~murkit.assembly.lqr.Gains`."""

    position: Positive = _GAINS["position"]
    attitude_deg: Positive = float(np.degrees(_GAINS["attitude"]))
    velocity: Positive = _GAINS["velocity"]
    rate_deg: Positive = float(np.degrees(_GAINS["rate"]))
    integral_time: Positive = _GAINS["integral_time"]
    effort: Annotated[float, Field(gt=0, le=1)] = _GAINS["effort"]

    def gains(self) -> Gains:
        """The :class:`~murkit.assembly.lqr.Gains` these scales give (angles in rad)."""
        return Gains(
            position=self.position,
            attitude=float(np.radians(self.attitude_deg)),
            velocity=self.velocity,
            rate=float(np.radians(self.rate_deg)),
            integral_time=self.integral_time,
            effort=self.effort,
        )


class AllocationSpec(StrictModel):
    """``allocation:``: method, QP rate limit (N/s) and per-thruster preference weights per module."""

    method: Literal["qp", "pinv"] = _CONFIG["allocator"]
    rate_limit: Positive | None = _CONFIG["rate_limit"]
    weights: dict[str, list[Positive]] | None = None


class MpcSpec(StrictModel):
    """``mpc:``: prediction horizon in controller periods."""

    horizon: Annotated[int, Field(ge=1, le=200)] = _CONFIG["horizon"]


class DetectionSpec(StrictModel):
    """``detection:``: residual test settings; defaults those of the controller and its DetectionOptions."""

    enabled: bool = _CONFIG["detect"]
    threshold: Positive = _DETECTION["threshold"]
    explained: Annotated[float, Field(gt=0, le=1)] = _DETECTION["explained"]
    confirm: Duration = _DETECTION["confirm"]
    filter_time: Duration = _DETECTION["filter_time"]

    def options(self) -> DetectionOptions:
        """The :class:`~murkit.assembly.thruster_faults.DetectionOptions` of these settings."""
        return DetectionOptions(
            threshold=self.threshold,
            explained=self.explained,
            confirm=self.confirm,
            filter_time=self.filter_time,
        )


class ControllerSpec(StrictModel):
    """The ``controller:`` section."""

    type: Literal["lqr", "mpc"]
    period: SampleTime = _CONFIG["period"]
    reference: str | None = _CONFIG["reference"]
    setpoint: WaypointSpec | None = None
    waypoints: list[WaypointSpec] | None = None
    speed: Annotated[float, Field(gt=0, le=MAX_SPEED)] = _CONFIG["speed"]
    yaw_rate_deg: Annotated[float, Field(gt=0, le=MAX_ANGLE_DEG)] = YAW_RATE_DEG
    gains: Any = "auto"  # "auto" or a GainsSpec mapping, validated by _gains
    allocation: AllocationSpec = Field(default_factory=AllocationSpec)
    mpc: MpcSpec | None = None
    detection: DetectionSpec = Field(default_factory=DetectionSpec)
    blend_time: Annotated[float, Field(gt=0, le=MAX_DURATION_S)] = _CONFIG["blend_time"]


class FaultSpec(StrictModel):
    """One entry of ``faults:``."""

    at: Annotated[float, Field(ge=0)]
    module: str
    thruster: Any  # 1-based index or thruster name, validated by _fault_thruster
    kind: Literal["dead", "stuck", "weakened"]
    value: float | None = None


def _validate(model: type[BaseModel], raw: Any, file: str | None, prefix: str) -> Any:
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        raise scenario_error_from_validation(err, file=file).with_context(key_prefix=prefix) from None


def _check_reference(spec: ControllerSpec, scenario: MorphologyScenario) -> None:
    """Some module has thrusters, and the reference module (when named) is one of them."""
    file, morphology = scenario.file, scenario.morphology
    if not any(m.thrusters for m in morphology.modules):
        raise ScenarioError(
            "no module has thrusters: the controller would have nothing to drive (the run would be open loop)",
            file=file,
            key="controller",
        )
    if spec.reference is None:
        return
    if spec.reference not in morphology.names:
        raise ScenarioError(
            f"unknown module '{spec.reference}' (modules: {', '.join(morphology.names)})",
            file=file,
            key="controller.reference",
        )
    if not morphology.module(spec.reference).thrusters:
        raise ScenarioError(
            f"module '{spec.reference}' has no thrusters", file=file, key="controller.reference"
        )


def _check_path(spec: ControllerSpec, file: str | None) -> None:
    """At most one of setpoint and waypoints, waypoints not empty, MPC settings only for ``type: mpc``."""
    if spec.setpoint is not None and spec.waypoints is not None:
        raise ScenarioError("give either 'setpoint' or 'waypoints', not both", file=file, key="controller")
    if spec.waypoints is not None and not spec.waypoints:
        raise ScenarioError("'waypoints' needs at least one waypoint", file=file, key="controller.waypoints")
    if spec.mpc is not None and spec.type != "mpc":
        raise ScenarioError("'mpc' settings need 'type: mpc'", file=file, key="controller.mpc")


def _check_schedule(spec: ControllerSpec, scenario: MorphologyScenario) -> None:
    """The period is a whole number of steps, and no PWM input competes with the controller's commands."""
    file, dt = scenario.file, scenario.options.dt
    if spec.period < dt:
        raise ScenarioError(
            f"'period' ({spec.period} s) is shorter than the step dt ({dt} s)",
            file=file,
            key="controller.period",
        )
    steps = spec.period / dt
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise ScenarioError(
            f"'period' ({spec.period} s) is not a whole number of steps dt = {dt} s (the controller runs at "
            f"step boundaries: {round(steps) * dt:g} s would be used instead); choose a multiple of dt",
            file=file,
            key="controller.period",
        )
    for name, inp in scenario.inputs.items():
        if inp.pwm_values is not None:
            raise ScenarioError(
                "the controller drives the thrusters: remove the PWM inputs (a 'wrench' input "
                "stays as a disturbance)",
                file=file,
                key=f"inputs.{name}.pwm",
            )


def _allocation_weights(alloc: AllocationSpec, scenario: MorphologyScenario) -> dict[str, list[float]]:
    """The QP's preference weights per module: QP only, known modules, one weight per thruster."""
    file = scenario.file
    if alloc.method != "qp":
        for option in ("rate_limit", "weights"):
            if getattr(alloc, option) is not None:
                raise ScenarioError(
                    f"'{option}' applies to 'method: qp' only (the pseudo-inverse has no bounds or weights)",
                    file=file,
                    key=f"controller.allocation.{option}",
                )
    weights: dict[str, list[float]] = {}
    for name, values in (alloc.weights or {}).items():
        key = f"controller.allocation.weights.{name}"
        if name not in scenario.morphology.names:
            raise ScenarioError(f"unknown module '{name}'", file=file, key=key)
        n = len(scenario.morphology.module(name).thrusters)
        if len(values) != n:
            raise ScenarioError(
                f"module '{name}' has {n} thrusters but {len(values)} weights were given", file=file, key=key
            )
        weights[name] = list(values)
    return weights


def _gains(value: Any, file: str | None) -> Gains:
    """The LQR's Bryson scales: ``auto`` (Gains' own defaults) or a mapping of :class:`GainsSpec` keys."""
    if value == "auto":
        return Gains()
    if isinstance(value, dict):
        spec: GainsSpec = _validate(GainsSpec, value, file, "controller.gains")
        return spec.gains()
    raise ScenarioError(
        f"'gains' must be 'auto' or a mapping of Bryson scales (got {value!r})",
        file=file,
        key="controller.gains",
    )


def _waypoints(spec: ControllerSpec) -> tuple[Waypoint, ...]:
    """The path: the setpoint as a one-waypoint path, the waypoints, or none (hold station); yaw in rad."""
    wps = [spec.setpoint] if spec.setpoint is not None else list(spec.waypoints or [])
    return tuple(
        Waypoint(
            position=np.asarray(w.position, dtype=float),
            yaw=None if w.yaw_deg is None else float(np.radians(w.yaw_deg)),
            hold=w.hold,
        )
        for w in wps
    )


def controller_from_section(raw: Any, scenario: MorphologyScenario) -> ControllerConfig:
    """Validate a raw ``controller:`` section against the scenario and build the ControllerConfig."""
    file = scenario.file
    if not isinstance(raw, dict):
        raise ScenarioError(
            "'controller' must be a mapping (type, setpoint or waypoints, ...)", file=file, key="controller"
        )
    spec: ControllerSpec = _validate(ControllerSpec, raw, file, "controller")
    _check_reference(spec, scenario)
    _check_path(spec, file)
    _check_schedule(spec, scenario)
    weights = _allocation_weights(spec.allocation, scenario)
    gains = _gains(spec.gains, file)
    try:
        return ControllerConfig(
            kind=spec.type,
            period=spec.period,
            reference=spec.reference,
            waypoints=_waypoints(spec),
            speed=spec.speed,
            yaw_rate=float(np.radians(spec.yaw_rate_deg)),
            gains=gains,
            allocator=spec.allocation.method,
            rate_limit=spec.allocation.rate_limit,
            weights=weights,
            horizon=(spec.mpc or MpcSpec()).horizon,
            detect=spec.detection.enabled,
            detection=spec.detection.options(),
            blend_time=spec.blend_time,
        )
    except MurkitInputError as err:
        raise ScenarioError(err.message, file=file, key=err.key or "controller") from None


def _fault_thruster(key: str, spec: FaultSpec, scenario: MorphologyScenario) -> int:
    """The 0-based index of a fault's thruster, given as a 1-based index or a thruster name."""
    file = scenario.file
    thrusters = scenario.morphology.module(spec.module).thrusters
    if isinstance(spec.thruster, bool) or not isinstance(spec.thruster, (int, str)):
        raise ScenarioError(
            f"'thruster' must be a 1-based index or a thruster name (got {spec.thruster!r})",
            file=file,
            key=f"{key}.thruster",
        )
    if isinstance(spec.thruster, str):
        labels = [th.name for th in thrusters]
        if spec.thruster not in labels:
            raise ScenarioError(
                f"module '{spec.module}' has no thruster '{spec.thruster}' (its thrusters: "
                f"{', '.join(labels) or 'none'})",
                file=file,
                key=f"{key}.thruster",
            )
        return labels.index(spec.thruster)
    if not 1 <= spec.thruster <= len(thrusters):
        raise ScenarioError(
            f"module '{spec.module}' has {len(thrusters)} thrusters; no thruster {spec.thruster} (1-based)",
            file=file,
            key=f"{key}.thruster",
        )
    return int(spec.thruster) - 1


def faults_from_section(raw: Any, scenario: MorphologyScenario) -> tuple[ThrusterFault, ...]:
    """Validate a raw ``faults:`` list against the scenario's modules and duration."""
    file = scenario.file
    if not isinstance(raw, list):
        raise ScenarioError(
            "'faults' must be a list of {at, module, thruster, kind, value}", file=file, key="faults"
        )
    out = []
    seen: dict[tuple[str, int, float], int] = {}
    names = scenario.morphology.names
    for i, entry in enumerate(raw):
        key = f"faults[{i}]"
        spec: FaultSpec = _validate(FaultSpec, entry, file, key)
        if spec.module not in names:
            raise ScenarioError(
                f"unknown module '{spec.module}' (modules: {', '.join(names)})",
                file=file,
                key=f"{key}.module",
            )
        index = _fault_thruster(key, spec, scenario)
        if spec.at > scenario.duration:
            raise ScenarioError(
                f"fault at {spec.at} s is after the end of the run ({scenario.duration} s)",
                file=file,
                key=f"{key}.at",
            )
        onset = (spec.module, index, spec.at)
        if onset in seen:
            raise ScenarioError(
                f"thruster {index + 1} of '{spec.module}' already has a fault starting at {spec.at} s "
                f"(faults[{seen[onset]}]): which one applies would be undefined",
                file=file,
                key=key,
            )
        seen[onset] = i
        try:
            out.append(
                ThrusterFault(
                    at=spec.at, module=spec.module, thruster=index, kind=spec.kind, value=spec.value
                )
            )
        except MurkitInputError as err:
            raise ScenarioError(err.message, file=file, key=f"{key}.{err.key}" if err.key else key) from None
    return tuple(out)


def control_from_scenario(
    scenario: MorphologyScenario,
) -> tuple[ControllerConfig | None, tuple[ThrusterFault, ...]]:
    """The scenario's controller (None when absent) and faults (empty when absent), validated.

    Raises
    ------
    ScenarioError
        Any problem in either section, or faults without a controller (the fault layer sits between the
        controller's commands and the thrusters).
    """
    raw_c = scenario.extras.get("controller")
    raw_f = scenario.extras.get("faults")
    config = None if raw_c is None else controller_from_section(raw_c, scenario)
    faults = () if raw_f is None else faults_from_section(raw_f, scenario)
    if faults and config is None:
        raise ScenarioError(
            "faults need a 'controller:' section (the fault layer sits between the "
            "controller's commands and the thrusters)",
            file=scenario.file,
            key="faults",
        )
    return config, faults
