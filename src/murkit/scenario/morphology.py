"""Morphology scenario files (spec 00, "Scenario files") for ``murkit simulate``: strict schema and loading.

Unknown keys are errors; numbers follow YAML 1.2 (``1e3`` is a number); every refusal is a
:class:`~murkit.errors.ScenarioError` naming the file and the dotted key. Initial poses must agree with the
connections within 1e-6 m and 1e-6 rad, or the file is refused with the mismatch stated.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from murkit.backend import NUMPY
from murkit.errors import MurkitInputError, ScenarioError
from murkit.kinematics.rotations import R_from_quat, quat_from_euler
from murkit.multibody.morphology import (
    POSE_TOLERANCE_M,
    Connection,
    Module,
    Morphology,
    pose_mismatch,
)
from murkit.params.preset import Preset, load_preset, preset_from_dict
from murkit.params.vehicle import Environment
from murkit.scenario.yaml_io import load_yaml, scenario_error_from_validation
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions
from murkit.sim.system import ConstraintOptions

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Pair = Annotated[list[str], Field(min_length=2, max_length=2)]

DEFAULT_SIZE = (0.4, 0.3, 0.25)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class EnvironmentSpec(_Strict):
    """``environment:``: gravity (m/s^2), water density (kg/m^3), constant current in {n} (m/s)."""

    g: Annotated[float, Field(gt=0)] = 9.81
    rho: Annotated[float, Field(gt=0)] = 1000.0
    current: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])


class ModuleSpec(_Strict):
    """One entry of ``modules:``."""

    preset: str | None = None
    params: dict[str, Any] | None = None
    overrides: dict[str, Any] | None = None
    position: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    quaternion: Vec4 | None = None
    euler_deg: Vec3 | None = None
    velocity: Vec6 = Field(default_factory=lambda: [0.0] * 6)


class PwmTableSpec(_Strict):
    """A PWM time table: rows ``[t, pwm_1, ..., pwm_n]`` (s, us)."""

    table: list[list[float]]
    interpolation: Literal["hold", "linear"] = "hold"


class InputSpec(_Strict):
    """One entry of ``inputs:``: a constant body wrench and/or PWM per thruster."""

    wrench: Vec6 | None = None
    pwm: list[float] | PwmTableSpec | None = None


class EventSpec(_Strict):
    """One entry of ``events:``: ``{at: s, connect: [A, B]}`` or ``{at: s, disconnect: [A, B]}``.

    A connect may give ``point: [N, E, D]`` (the common point in {n}, m) or ``ports: [A's, B's]`` (the point is
    A's port); default the midpoint of the two CoMs.
    """

    at: Annotated[float, Field(ge=0)]
    connect: Pair | None = None
    disconnect: Pair | None = None
    point: Vec3 | None = None
    ports: Pair | None = None


class SimulationSpec(_Strict):
    """``simulation:``."""

    duration: Annotated[float, Field(gt=0)]
    dt: Annotated[float, Field(gt=0)] = 0.005
    integrator: Literal["rk4", "adaptive"] = "rk4"
    rtol: Annotated[float, Field(gt=0)] = 1e-9
    atol: Annotated[float, Field(gt=0)] = 1e-11
    drift: Literal["projection", "baumgarte", "none"] = "projection"
    baumgarte: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: [5.0, 5.0]
    )
    constraint_form: Literal["body", "ned"] = "body"
    orientation: Literal["minimal", "quaternion"] = "minimal"
    uk_method: Literal["auto", "cholesky", "pinv"] = "auto"
    output_every: Annotated[int, Field(ge=1)] = 1
    project_every: Annotated[int, Field(ge=1)] = 1
    backend: Literal["compiled", "numpy"] = "compiled"


class ScenarioSpec(_Strict):
    """The whole morphology scenario file."""

    murkit: Literal[1]
    name: Annotated[str, Field(min_length=1)]
    environment: EnvironmentSpec = Field(default_factory=EnvironmentSpec)
    modules: dict[str, ModuleSpec] = Field(min_length=1)
    connections: list[dict[str, Any]] = Field(default_factory=list)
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
        if any(c in v for c in "/\\\0") or v in (".", ".."):
            raise ValueError("name must not contain path separators")
        return v


@dataclass(frozen=True, kw_only=True)
class MorphologyScenario:
    """A loaded, validated morphology scenario, ready to simulate.

    Attributes
    ----------
    name : str
    file : str or None
    morphology : Morphology
    X0 : (n, 13) initial states
    env : Environment
    inputs : mapping of module name to ModuleInput
    events : tuple of Event
    options : SimOptions
    duration : float, s
    presets : mapping of module name to the Preset it was built from
    extras : the raw ``uncertainties``, ``controller`` and ``faults`` sections (None when absent), validated by
        the feature that uses them
    """

    name: str
    file: str | None
    morphology: Morphology
    X0: np.ndarray
    env: Environment
    inputs: Mapping[str, ModuleInput]
    events: tuple[Event, ...]
    options: SimOptions
    duration: float
    presets: Mapping[str, Preset]
    extras: Mapping[str, Any]


def _module(name: str, spec: ModuleSpec, file: str | None) -> tuple[Module, Preset]:
    key = f"modules.{name}"
    if (spec.preset is None) == (spec.params is None):
        raise ScenarioError("give exactly one of 'preset' or 'params'", file=file, key=key)
    try:
        if spec.preset is not None:
            preset = load_preset(spec.preset, overrides=spec.overrides, overrides_file=file)
        else:
            preset = preset_from_dict(
                spec.params, source_file=file, overrides=spec.overrides, overrides_file=file
            )
    except MurkitInputError as err:
        inner = err.key or ""
        raise ScenarioError(
            err.message,
            file=err.file or file,
            key=f"{key}.{'overrides' if spec.overrides and inner in (spec.overrides or {}) else 'preset' if spec.preset else 'params'}"
            + (f".{inner}" if inner and inner != "preset" else ""),
        ) from None
    size = np.asarray(preset.size if preset.size is not None else DEFAULT_SIZE, dtype=float)
    return (
        Module(
            name=name, params=preset.params, thrusters=preset.thrusters, ports=dict(preset.ports), size=size
        ),
        preset,
    )


def _pose(name: str, spec: ModuleSpec, file: str | None) -> np.ndarray:
    key = f"modules.{name}"
    if spec.quaternion is not None and spec.euler_deg is not None:
        raise ScenarioError("give either 'quaternion' or 'euler_deg', not both", file=file, key=key)
    if spec.quaternion is not None:
        q = np.asarray(spec.quaternion, dtype=float)
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-3:
            raise ScenarioError(
                f"quaternion must have unit norm (got norm {norm:.6g}); it is scalar-first [qw, qx, qy, qz]",
                file=file,
                key=f"{key}.quaternion",
            )
        q = q / norm
    elif spec.euler_deg is not None:
        q = quat_from_euler(*np.radians(spec.euler_deg))
    else:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([spec.position, q, spec.velocity])


def _connection(
    i: int, raw: dict[str, Any], modules: Mapping[str, Module], X: Mapping[str, np.ndarray], file: str | None
) -> Connection:
    key = f"connections[{i}]"
    between = raw.get("between")
    if not isinstance(between, list) or len(between) != 2 or not all(isinstance(b, str) for b in between):
        raise ScenarioError("'between' must be a list of two module names", file=file, key=f"{key}.between")
    a, b = between
    for m in (a, b):
        if m not in modules:
            raise ScenarioError(
                f"unknown module '{m}' (modules: {', '.join(modules)})", file=file, key=f"{key}.between"
            )
    if a == b:
        raise ScenarioError(f"connects module '{a}' to itself", file=file, key=f"{key}.between")
    allowed = {"between", "ports", f"point_{a}", f"point_{b}"}
    for k in raw:
        if k not in allowed:
            raise ScenarioError(
                f"unknown key '{k}' (allowed: between, ports, point_{a}, point_{b})",
                file=file,
                key=f"{key}.{k}",
            )
    if "ports" in raw:
        if f"point_{a}" in raw or f"point_{b}" in raw:
            raise ScenarioError("give either 'ports' or the two points, not both", file=file, key=key)
        ports = raw["ports"]
        if not isinstance(ports, list) or len(ports) != 2 or not all(isinstance(p, str) for p in ports):
            raise ScenarioError(
                "'ports' must be two port names [port of A, port of B]", file=file, key=f"{key}.ports"
            )
        points = []
        for mod_name, port in zip((a, b), ports, strict=True):
            mod = modules[mod_name]
            if port not in mod.ports:
                known = ", ".join(mod.ports) or "none"
                raise ScenarioError(
                    f"module '{mod_name}' has no port '{port}' (its ports: {known})",
                    file=file,
                    key=f"{key}.ports",
                )
            points.append(np.asarray(mod.ports[port].position, dtype=float))
        r_a, r_b = points
    else:
        pts = []
        for m in (a, b):
            v = raw.get(f"point_{m}")
            arr = np.asarray(v, dtype=float) if isinstance(v, list) and len(v) == 3 else None
            if arr is None or not all(
                isinstance(e, (int, float)) and not isinstance(e, bool) for e in v or []
            ):
                raise ScenarioError(
                    f"'point_{m}' must be 3 numbers (the common point in {m}'s body frame, m)",
                    file=file,
                    key=f"{key}.point_{m}",
                )
            if not np.all(np.isfinite(arr)):
                raise ScenarioError(f"'point_{m}' contains NaN or Inf", file=file, key=f"{key}.point_{m}")
            pts.append(arr)
        r_a, r_b = pts
    from murkit.kinematics.rotations import quat_conj, quat_mult

    xa, xb = X[a], X[b]
    conn = Connection(
        a=a, b=b, r_a=r_a, r_b=r_b, q_rel=np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, xa[3:7]), xb[3:7]))
    )
    dist, _ = pose_mismatch(conn, xa[0:3], xa[3:7], xb[0:3], xb[3:7])
    if dist > POSE_TOLERANCE_M:
        Ra, Rb = R_from_quat(NUMPY, xa[3:7]), R_from_quat(NUMPY, xb[3:7])
        pa = xa[0:3] + Ra @ r_a
        pb = xb[0:3] + Rb @ r_b
        raise ScenarioError(
            f"initial poses are inconsistent with the connection: the common point is at "
            f"{np.round(pa, 6).tolist()} m from {a} and at {np.round(pb, 6).tolist()} m from {b} (mismatch "
            f"{dist:.3g} m > {POSE_TOLERANCE_M:g} m)",
            file=file,
            key=key,
        )
    return conn


def _inputs(spec: ScenarioSpec, modules: Mapping[str, Module], file: str | None) -> dict[str, ModuleInput]:
    out: dict[str, ModuleInput] = {}
    for name, inp in spec.inputs.items():
        key = f"inputs.{name}"
        if name not in modules:
            raise ScenarioError(
                f"inputs for unknown module '{name}' (modules: {', '.join(modules)})", file=file, key=key
            )
        n_thr = len(modules[name].thrusters)
        times = values = None
        interp = "hold"
        if inp.pwm is not None:
            if n_thr == 0:
                raise ScenarioError(
                    f"module '{name}' has no thrusters; use 'wrench'", file=file, key=f"{key}.pwm"
                )
            if isinstance(inp.pwm, PwmTableSpec):
                rows = inp.pwm.table
                if not rows or any(len(r) != n_thr + 1 for r in rows):
                    raise ScenarioError(
                        f"each table row must be [t, pwm_1 .. pwm_{n_thr}] ({n_thr + 1} numbers)",
                        file=file,
                        key=f"{key}.pwm.table",
                    )
                arr = np.asarray(rows, dtype=float)
                times, values, interp = arr[:, 0], arr[:, 1:], inp.pwm.interpolation
            else:
                if len(inp.pwm) != n_thr:
                    raise ScenarioError(
                        f"module '{name}' has {n_thr} thrusters but {len(inp.pwm)} PWM values were given",
                        file=file,
                        key=f"{key}.pwm",
                    )
                values = np.asarray([inp.pwm], dtype=float)
            if np.any(values < 1000.0) or np.any(values > 2000.0):
                raise ScenarioError("PWM values must lie in [1000, 2000] us", file=file, key=f"{key}.pwm")
        try:
            out[name] = ModuleInput(
                wrench=np.asarray(inp.wrench if inp.wrench is not None else [0.0] * 6),
                pwm_times=times,
                pwm_values=values,
                interpolation=interp,
            )
        except MurkitInputError as err:
            raise ScenarioError(err.message, file=file, key=f"{key}.{err.key}") from None
    return out


def _events(spec: ScenarioSpec, modules: Mapping[str, Module], file: str | None) -> tuple[Event, ...]:
    events = []
    for i, ev in enumerate(spec.events):
        key = f"events[{i}]"
        if (ev.connect is None) == (ev.disconnect is None):
            raise ScenarioError("an event needs exactly one of 'connect' or 'disconnect'", file=file, key=key)
        pair = ev.connect or ev.disconnect
        assert pair is not None
        for m in pair:
            if m not in modules:
                raise ScenarioError(
                    f"unknown module '{m}'",
                    file=file,
                    key=f"{key}.{'connect' if ev.connect else 'disconnect'}",
                )
        if pair[0] == pair[1]:
            raise ScenarioError("an event needs two different modules", file=file, key=key)
        if ev.at > spec.simulation.duration:
            raise ScenarioError(
                f"event at {ev.at} s is after the end of the run ({spec.simulation.duration} s)",
                file=file,
                key=f"{key}.at",
            )
        point = None if ev.point is None else np.asarray(ev.point)
        if ev.ports is not None:
            raise ScenarioError(
                "'ports' on a connect event is not supported yet; give 'point' in NED",
                file=file,
                key=f"{key}.ports",
            )
        events.append(
            Event(
                t=ev.at, kind="connect" if ev.connect else "disconnect", a=pair[0], b=pair[1], point_n=point
            )
        )
    _check_event_sequence(events, spec, file)
    return tuple(events)


def _check_event_sequence(events: list[Event], spec: ScenarioSpec, file: str | None) -> None:
    """Replay the events on the connection set: no connect of a connected pair, no disconnect of a free one."""
    active = {frozenset(c["between"]) for c in spec.connections if isinstance(c.get("between"), list)}
    for i, ev in sorted(enumerate(events), key=lambda p: p[1].t):
        pair = frozenset((ev.a, ev.b))
        if ev.kind == "connect":
            if pair in active:
                raise ScenarioError(
                    f"'{ev.a}' and '{ev.b}' are already connected at {ev.t} s", file=file, key=f"events[{i}]"
                )
            active.add(pair)
        else:
            if pair not in active:
                raise ScenarioError(
                    f"'{ev.a}' and '{ev.b}' are not connected at {ev.t} s", file=file, key=f"events[{i}]"
                )
            active.discard(pair)


def scenario_from_dict(data: Any, *, file: str | None = None) -> MorphologyScenario:
    """Validate a parsed scenario document and build everything needed to simulate it."""
    if not isinstance(data, dict):
        raise ScenarioError(
            "a scenario file must be a mapping of keys (murkit, name, modules, ...)", file=file
        )
    if "murkit" not in data:
        raise ScenarioError("missing format version: add 'murkit: 1' at the top", file=file, key="murkit")
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as err:
        raise scenario_error_from_validation(err, file=file) from None
    modules: dict[str, Module] = {}
    presets: dict[str, Preset] = {}
    X: dict[str, np.ndarray] = {}
    for name, mspec in spec.modules.items():
        modules[name], presets[name] = _module(name, mspec, file)
        X[name] = _pose(name, mspec, file)
    connections = tuple(_connection(i, raw, modules, X, file) for i, raw in enumerate(spec.connections))
    try:
        morphology = Morphology(modules=tuple(modules.values()), connections=connections)
    except ScenarioError as err:
        raise ScenarioError(err.message, file=file, key=err.key) from None
    s = spec.simulation
    options = SimOptions(
        dt=s.dt,
        integrator=s.integrator,
        rtol=s.rtol,
        atol=s.atol,
        drift=s.drift,
        baumgarte=(s.baumgarte[0], s.baumgarte[1]),
        constraints=ConstraintOptions(form=s.constraint_form, orientation=s.orientation, method=s.uk_method),
        output_every=s.output_every,
        project_every=s.project_every,
        backend=s.backend,
    )
    if s.dt > s.duration:
        raise ScenarioError(
            f"dt ({s.dt} s) is longer than the run ({s.duration} s)", file=file, key="simulation.dt"
        )
    env = Environment(
        g=spec.environment.g, rho=spec.environment.rho, current_n=np.asarray(spec.environment.current)
    )
    return MorphologyScenario(
        name=spec.name,
        file=file,
        morphology=morphology,
        X0=np.vstack([X[n] for n in modules]),
        env=env,
        inputs=_inputs(spec, modules, file),
        events=_events(spec, modules, file),
        options=options,
        duration=s.duration,
        presets=presets,
        extras={"uncertainties": spec.uncertainties, "controller": spec.controller, "faults": spec.faults},
    )


def load_scenario(path: str | Path) -> MorphologyScenario:
    """Read and validate a morphology scenario file (see the module docstring)."""
    file = str(path)
    return scenario_from_dict(load_yaml(path), file=file)
