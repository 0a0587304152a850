"""Docking scenario files: schema, validation and loading (spec 00, "Scenario files"; spec 05; Table P7).

A docking scenario names its vehicles (planar models, initial states, cameras with their targets, distance
limits), fixed objects, the communication links, the controller tuning, the capture tolerances and the run
length. Every key is validated strictly (unknown keys and wrong types are errors, nothing is coerced), and
every problem becomes a :class:`murkit.errors.ScenarioError` naming the file and the dotted key. Angles in the
file are in degrees where the key says ``_deg``; the loaded
:class:`~murkit.docking.setup.DockingScenario` is SI (rad) throughout. Example:
``examples/docking-p7.yaml``.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from murkit.control.discretisation import TABLEAUX
from murkit.docking.setup import (
    BlueRovPlantOptions,
    CameraSpec,
    CaptureSpec,
    DistanceLimit,
    DmpcSettings,
    DockingScenario,
    HoldGains,
    VehicleSpec,
)
from murkit.errors import ScenarioError
from murkit.formats.limits import (
    MAX_ANGLE_DEG,
    MAX_COUNT,
    MAX_DENSITY,
    MAX_DURATION_S,
    MAX_GAIN,
    MAX_HORIZON,
    MAX_PARAMETER,
    MAX_POSITION_M,
    MAX_SPEED,
)
from murkit.formats.schema import AngleDeg, Gain, Position, SampleTime, Speed, StrictModel
from murkit.formats.yaml_io import (
    load_yaml,
    parse_yaml_text,
    require_versioned_mapping,
    scenario_error_from_validation,
)

FORMAT_VERSION = 1
"""The scenario format version this loader reads (the ``murkit:`` key)."""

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


class VehicleFile(StrictModel):
    """``vehicles.<name>``."""

    model: PlanarModelFile
    initial: InitialFile
    weights: WeightsFile | None = None
    cameras: dict[Name, CameraFile] = Field(default_factory=dict)
    distance_limits: list[DistanceLimitFile] = Field(default_factory=list)
    dock_point: Vec2 = Field(default_factory=lambda: [0.0, 0.0])
    size: Param3 = Field(default_factory=lambda: [0.46, 0.34, 0.25])

    @model_validator(mode="after")
    def _check(self) -> VehicleFile:
        _positive(self.size, "size")
        return self


class SolverFile(StrictModel):
    """``controller.solver``: the local-problem solver and its options (see ``DmpcSettings.solver``).

    ``ipopt`` (stage-wise, expanded, primal–dual warm start), ``fatrop`` (stage structure handed over),
    ``sqp`` (``sqpmethod`` + HPIPM; ``max_iter`` is the SQP iterations per round, 1 = real-time iteration)
    or ``ipopt-opti-faithful`` (the source's configuration: Opti, IPOPT defaults, warm start from the
    previous sample only; ``expand``, ``warm_start``, ``max_iter`` and ``options`` do not apply to it).
    ``final_max_iter`` (``sqp`` only): SQP iterations of each sample's final round, whose plan is applied.
    ``options``: passed to the solver (IPOPT or fatrop sub-options, ``sqpmethod`` options such as ``qpsol``
    and ``qpsol_options``); CasADi refuses unknown ones when the controller is built.
    """

    name: Literal["ipopt", "fatrop", "sqp", "ipopt-opti-faithful"] = "ipopt"
    expand: bool = True
    warm_start: bool = True
    max_iter: Annotated[int, Field(ge=1, le=MAX_COUNT)] = 200
    final_max_iter: Annotated[int, Field(ge=1, le=MAX_COUNT)] | None = None
    options: dict[str, Any] = Field(default_factory=dict)


class ControllerFile(StrictModel):
    """``controller``: tuning of the docking MPC (Table P7)."""

    dt: SampleTime
    horizon: Annotated[int, Field(ge=1, le=MAX_HORIZON)]
    rounds: Annotated[int, Field(ge=1, le=MAX_HORIZON)]
    kappa: Annotated[float, Field(gt=0.0, le=MAX_GAIN)]
    gamma: Annotated[float, Field(gt=0.0, le=MAX_GAIN)]
    weights: WeightsFile
    discretisation: Literal["euler", "midpoint", "heun3", "rk4"] = "rk4"
    cone_margin_deg: Annotated[float, Field(ge=0.0, lt=90.0)] = 0.0
    shift_multipliers: bool = True
    solver: SolverFile = Field(default_factory=SolverFile)
    multiplier_update: Literal["subgradient", "nesterov"] = "subgradient"
    consensus: Literal["closed-form", "states"] = "closed-form"
    time_budget: SampleTime | None = None


class CaptureFile(StrictModel):
    """``capture[i]``: docking detection tolerances of one pair."""

    between: Annotated[list[str], Field(min_length=2, max_length=2)]
    position_tol: _Length = 0.05
    heading_tol_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 5.0
    speed_tol: Annotated[float, Field(gt=0.0, le=MAX_SPEED)] = 0.05


class HoldGainsFile(StrictModel):
    """``simulation.bluerov.gains``: the vehicles' own depth and attitude hold."""

    k_z: Gain = 100.0
    d_z: Gain = 100.0
    k_att: Gain = 4.0
    d_att: Gain = 2.0


class BlueRovFile(StrictModel):
    """``simulation.bluerov``: the 6-DOF plant (preset, hold depth, step, inner-loop period, water, gains)."""

    preset: Annotated[str, Field(min_length=1)] = "bluerov-tank"
    depth: Position = 1.0
    dt: SampleTime = 0.005
    hold_period: SampleTime = 0.01
    rho: Annotated[float, Field(gt=0.0, le=MAX_DENSITY)] = 1000.0
    gains: HoldGainsFile = Field(default_factory=HoldGainsFile)


class SimulationFile(StrictModel):
    """``simulation``: run length and the plant (``planar`` or ``bluerov-6dof``)."""

    samples: Annotated[int, Field(ge=1, le=MAX_COUNT)]
    plant_substeps: Annotated[int, Field(ge=1, le=MAX_HORIZON)] = 1
    stop_at_capture: bool = False
    plant: Literal["planar", "bluerov-6dof"] = "planar"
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
    simulation: SimulationFile


def _cross_check(doc: DockingScenarioFile, file: str | None) -> None:
    """Check across keys, each error naming the offending key."""
    vehicles = set(doc.vehicles)
    for name in doc.objects:
        if name in vehicles:
            raise ScenarioError(
                f"'{name}' names both a vehicle and an object", file=file, key=f"objects.{name}"
            )
    linked: set[frozenset[str]] = set()
    for i, (a, b) in enumerate(doc.links):
        for j, end in enumerate((a, b)):
            if end not in vehicles:
                raise ScenarioError(f"unknown vehicle {end!r}", file=file, key=f"links[{i}][{j}]")
        if a == b:
            raise ScenarioError("a link must join two different vehicles", file=file, key=f"links[{i}]")
        if frozenset((a, b)) in linked:
            raise ScenarioError(f"link {a}-{b} is given twice", file=file, key=f"links[{i}]")
        linked.add(frozenset((a, b)))
    for vname, veh in doc.vehicles.items():
        for cname, cam in veh.cameras.items():
            key = f"vehicles.{vname}.cameras.{cname}.target"
            if cam.target == vname:
                raise ScenarioError("a camera cannot target its own vehicle", file=file, key=key)
            if cam.target in vehicles:
                if frozenset((vname, cam.target)) not in linked:
                    raise ScenarioError(
                        f"target vehicle {cam.target!r} must be linked to {vname!r} (add it to 'links'): the "
                        "cone is negotiated over that link",
                        file=file,
                        key=key,
                    )
            elif cam.target not in doc.objects:
                raise ScenarioError(
                    f"unknown target {cam.target!r} (not a vehicle or object)", file=file, key=key
                )
        for i, lim in enumerate(veh.distance_limits):
            if lim.object not in doc.objects:
                raise ScenarioError(
                    f"unknown object {lim.object!r}",
                    file=file,
                    key=f"vehicles.{vname}.distance_limits[{i}].object",
                )
    captured: dict[frozenset[str], int] = {}
    for i, cap in enumerate(doc.capture):
        for j, end in enumerate(cap.between):
            if end not in vehicles:
                raise ScenarioError(f"unknown vehicle {end!r}", file=file, key=f"capture[{i}].between[{j}]")
        if cap.between[0] == cap.between[1]:
            raise ScenarioError(
                "capture must name two different vehicles", file=file, key=f"capture[{i}].between"
            )
        pair = frozenset(cap.between)
        if pair in captured:
            raise ScenarioError(
                f"the pair {cap.between[0]}-{cap.between[1]} already has a capture rule (capture[{captured[pair]}]); "
                "give one rule per pair",
                file=file,
                key=f"capture[{i}]",
            )
        captured[pair] = i
    run_time = doc.simulation.samples * doc.controller.dt
    if run_time > MAX_DURATION_S:
        raise ScenarioError(
            f"the run would last {run_time:.3g} s ({doc.simulation.samples} samples of {doc.controller.dt:g} s; at "
            f"most {MAX_DURATION_S:.0e} s)",
            file=file,
            key="simulation.samples",
        )
    if doc.controller.solver.final_max_iter is not None and doc.controller.solver.name != "sqp":
        raise ScenarioError(
            "'final_max_iter' applies to the 'sqp' solver only",
            file=file,
            key="controller.solver.final_max_iter",
        )
    sim = doc.simulation
    if sim.bluerov is not None:
        if sim.plant != "bluerov-6dof":
            raise ScenarioError(
                "'bluerov' settings need 'plant: bluerov-6dof'", file=file, key="simulation.bluerov"
            )
        ratio = doc.controller.dt / sim.bluerov.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ScenarioError(
                f"the plant step {sim.bluerov.dt} s must divide the sample time {doc.controller.dt} s",
                file=file,
                key="simulation.bluerov.dt",
            )
    if sim.plant == "bluerov-6dof":
        from murkit.errors import MurkitInputError
        from murkit.params.preset import load_preset

        preset = sim.bluerov.preset if sim.bluerov is not None else "bluerov-tank"
        try:
            found = load_preset(preset)
        except MurkitInputError as err:
            raise ScenarioError(
                f"preset {preset!r}: {err}", file=file, key="simulation.bluerov.preset"
            ) from None
        if not found.thrusters:
            raise ScenarioError(
                f"preset {preset!r} has no thrusters to allocate to",
                file=file,
                key="simulation.bluerov.preset",
            )
    margin = doc.controller.cone_margin_deg
    for vname, veh in doc.vehicles.items():
        for cname, cam in veh.cameras.items():
            if margin >= cam.half_angle_deg:
                raise ScenarioError(
                    f"cone margin {margin} deg leaves nothing of the {cam.half_angle_deg} deg half-angle of "
                    f"{vname}.{cname}",
                    file=file,
                    key="controller.cone_margin_deg",
                )


def _bluerov_options(b: BlueRovFile | None) -> BlueRovPlantOptions:
    if b is None:
        return BlueRovPlantOptions()
    return BlueRovPlantOptions(
        preset=b.preset,
        depth=b.depth,
        dt=b.dt,
        hold_period=b.hold_period,
        rho=b.rho,
        gains=HoldGains(k_z=b.gains.k_z, d_z=b.gains.d_z, k_att=b.gains.k_att, d_att=b.gains.d_att),
    )


def _to_domain(doc: DockingScenarioFile, file: str | None) -> DockingScenario:
    c = doc.controller
    solver_options: dict[str, Any] = {"max_iter": c.solver.max_iter, **c.solver.options}
    settings = DmpcSettings(
        dt=c.dt,
        horizon=c.horizon,
        rounds=c.rounds,
        kappa=c.kappa,
        gamma=c.gamma,
        tableau=TABLEAUX[c.discretisation],
        cone_margin=math.radians(c.cone_margin_deg),
        shift_multipliers=c.shift_multipliers,
        solver=c.solver.name,
        expand=c.solver.expand,
        warm_start=c.solver.warm_start,
        solver_options=solver_options,
        multiplier_update=c.multiplier_update,
        consensus=c.consensus,
        final_max_iter=c.solver.final_max_iter,
        time_budget=c.time_budget,
    )
    vehicles = []
    for name, v in doc.vehicles.items():
        w = v.weights or c.weights
        vehicles.append(
            VehicleSpec(
                name=name,
                M_diag=np.array(v.model.M_diag),
                D_diag=np.array(v.model.D_diag),
                u_max=np.array(v.model.u_max),
                x0=np.array([*v.initial.position, v.initial.yaw_rad, *v.initial.velocity]),
                P=np.array(w.P),
                W=np.array(w.W),
                R=np.array(w.R),
                cameras=tuple(
                    CameraSpec(
                        name=cn,
                        mounting_angle=math.radians(cam.mounting_angle_deg),
                        half_angle=math.radians(cam.half_angle_deg),
                        target=cam.target,
                    )
                    for cn, cam in v.cameras.items()
                ),
                distance_limits=tuple(
                    DistanceLimit(target=d.object, d_max=d.d_max) for d in v.distance_limits
                ),
                dock_point=np.array(v.dock_point),
                size=np.array(v.size),
            )
        )
    return DockingScenario(
        name=doc.name,
        vehicles=tuple(vehicles),
        objects={k: np.array(p) for k, p in doc.objects.items()},
        links=tuple((a, b) for a, b in doc.links),
        controller=settings,
        capture=tuple(
            CaptureSpec(
                between=(cap.between[0], cap.between[1]),
                position_tol=cap.position_tol,
                heading_tol=math.radians(cap.heading_tol_deg),
                speed_tol=cap.speed_tol,
            )
            for cap in doc.capture
        ),
        samples=doc.simulation.samples,
        plant_substeps=doc.simulation.plant_substeps,
        stop_at_capture=doc.simulation.stop_at_capture,
        source=file,
        plant=doc.simulation.plant,
        bluerov=_bluerov_options(doc.simulation.bluerov),
    )


def _dotted(loc: Sequence[int | str]) -> str:
    """``("capture", 0, "between")`` -> ``capture[0].between`` (the style of :mod:`murkit.formats.yaml_io`)."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + str(part)
    return out


def _schema_error(err: ValidationError, file: str | None) -> ScenarioError:
    """Turn a schema error into a ScenarioError, reporting an unknown key first.

    An unknown key is usually a typo that also makes the intended key look missing; without one, the first
    problem is reported as :func:`murkit.formats.yaml_io.scenario_error_from_validation` does.
    """
    problems = err.errors(include_url=False)
    unknown = [p for p in problems if p.get("type") == "extra_forbidden"]
    if unknown:
        more = f" ({len(problems) - 1} more problem(s) in the file)" if len(problems) > 1 else ""
        return ScenarioError(
            "unknown key (not part of the docking scenario format; check the spelling)" + more,
            file=file,
            key=_dotted(unknown[0]["loc"]),
        )
    return scenario_error_from_validation(err, file=file)


def _parse_value(raw: str, key: str, file: str | None) -> Any:
    """Parse a ``--set`` value with the scenario reader's rules.

    YAML 1.2, so ``1e3`` is a number and ``[1, 2]`` a list; no aliases, NaN, infinities or overflowing numbers;
    the same size and depth limits as a file.
    """
    if not raw.strip():
        return None
    try:
        return parse_yaml_text(raw, document="overrides")
    except ScenarioError as err:
        raise ScenarioError(f"--set {key}={raw[:60]!r}: {err.message}", file=file, key=key) from None


def apply_overrides(
    data: dict[str, Any], overrides: Sequence[str], *, file: str | None = None
) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` overrides (dotted keys, YAML 1.2 values) to a parsed scenario (a new mapping).

    Parameters
    ----------
    data : dict
        Parsed scenario (not modified).
    overrides : sequence of str
        e.g. ``["simulation.samples=20", "controller.rounds=3"]``. Missing mappings on the path are created
        (the schema then refuses keys that are not part of the format).
    file : str, optional
        Scenario file name for error messages.

    Raises
    ------
    ScenarioError
        A malformed override, or a path through a value that is not a mapping.
    """
    out = copy.deepcopy(data)
    for item in overrides:
        key, sep, raw = item.partition("=")
        parts = [p for p in key.strip().split(".") if p]
        if not sep or not parts:
            raise ScenarioError(f"override {item!r} must look like KEY=VALUE", file=file, key=key or None)
        value = _parse_value(raw, key, file)
        node: Any = out
        for depth, part in enumerate(parts[:-1]):
            nxt = node.setdefault(part, {}) if isinstance(node, dict) else None
            if not isinstance(nxt, dict):
                raise ScenarioError(
                    "the override goes through a value that is not a mapping",
                    file=file,
                    key=".".join(parts[: depth + 1]),
                )
            node = nxt
        node[parts[-1]] = value
    return out


def docking_scenario_from_dict(data: Any, *, file: str | None = None) -> DockingScenario:
    """Validate a parsed docking scenario and build the :class:`DockingScenario`.

    Parameters
    ----------
    data : mapping
        The parsed file.
    file : str, optional
        File name for error messages.

    Raises
    ------
    ScenarioError
        Any problem, naming the file and the dotted key.
    """
    data = require_versioned_mapping(
        data, file=file, version=FORMAT_VERSION, document="a docking scenario file"
    )
    try:
        doc = DockingScenarioFile.model_validate(data)
    except ValidationError as err:
        raise _schema_error(err, file) from None
    _cross_check(doc, file)
    try:
        scenario = _to_domain(doc, file)
    except ValueError as err:  # remaining physical checks of the domain objects
        raise ScenarioError(str(err), file=file) from None
    _check_solver_options(doc, scenario, file)
    return scenario


def _finite_values(value: Any) -> bool:
    """Whether every number in an option value (nested mappings and lists) is finite."""
    if isinstance(value, dict):
        return all(_finite_values(v) for v in value.values())
    if isinstance(value, list | tuple):
        return all(_finite_values(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


def _check_solver_options(doc: DockingScenarioFile, scenario: DockingScenario, file: str | None) -> None:
    """Refuse solver options the solver would refuse, before the run.

    ``controller.solver.options`` go to CasADi / IPOPT / fatrop unchanged. They are tried on a one-step
    problem with the scenario's solver settings (the same routing as the agents'), so an unknown name, a wrong
    type or a value out of the solver's range is reported here, at its key, instead of when the run starts;
    non-finite numbers are refused outright (IPOPT accepts a NaN tolerance).
    """
    key = "controller.solver.options"
    options = doc.controller.solver.options
    if not options:
        return
    if doc.controller.solver.name == "ipopt-opti-faithful":
        raise ScenarioError(
            "the source-faithful configuration runs IPOPT with its defaults: it takes no solver options",
            file=file,
            key=key,
        )
    if not _finite_values(options):
        raise ScenarioError("solver options must be finite numbers", file=file, key=key)
    from murkit.docking.local_solvers import probe_solver_options

    problem = probe_solver_options(scenario.controller)
    if problem is not None:
        raise ScenarioError(
            f"the {doc.controller.solver.name} solver refuses these options: {problem}", file=file, key=key
        )


def load_docking_scenario(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> DockingScenario:
    """Read and validate a docking scenario file.

    Parameters
    ----------
    path : YAML file
    overrides : sequence of str
        ``KEY=VALUE`` overrides applied before validation (e.g. ``simulation.samples=20``).

    Returns
    -------
    DockingScenario
    """
    name = str(path)
    data = load_yaml(Path(path))
    if overrides:
        data = apply_overrides(data, overrides, file=name)
    return docking_scenario_from_dict(data, file=name)
