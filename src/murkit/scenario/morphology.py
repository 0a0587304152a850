"""Morphology scenario files (spec 00, "Scenario files") for ``murkit simulate``: loading and cross-checks.

Unknown keys are errors; numbers follow YAML 1.2 (``1e3`` is a number); every refusal is a
:class:`~murkit.errors.ScenarioError` naming the file and the dotted key. Initial poses must agree with the
connections within 1e-6 m and 1e-6 rad, or the file is refused with the mismatch stated. The file is read by
:func:`murkit.formats.yaml_io.load_yaml` (no aliases, duplicate keys, NaN/Inf or overflowing numbers), and
every number must lie within the plausibility bounds of the schema (:mod:`murkit.scenario.morphology_schema`):
a value beyond them is a typo, and refusing it keeps every product the simulator forms finite (so the run
cannot end in a NaN the file caused).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

from murkit.backend import NUMPY
from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.limits import MAX_PARAMETER, MAX_STEPS
from murkit.formats.yaml_io import (
    MAX_FILE_BYTES,
    load_yaml,
    require_versioned_mapping,
    scenario_error_from_validation,
)
from murkit.kinematics.rotations import quat_conj, quat_from_euler, quat_mult
from murkit.multibody.morphology import (
    POSE_TOLERANCE_M,
    Connection,
    Module,
    Morphology,
)
from murkit.multibody.welds import pose_mismatch, weld_points
from murkit.params.preset import Preset, load_preset, preset_from_dict
from murkit.params.vehicle import Environment
from murkit.scenario.inputs import module_inputs
from murkit.scenario.morphology_schema import (
    MODULE_NAME,
    POINT_PREFIX,
    ConnectionSpec,
    ModuleSpec,
    ScenarioSpec,
    SimulationSpec,
)
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions
from murkit.sim.stability import max_stable_dt, rest_modes

FORMAT_VERSION = 1
"""The scenario format version this loader reads (the ``murkit:`` key)."""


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
    notes : tuple of str
        What the run should say once (supply voltages ignored or clamped: :mod:`murkit.scenario.battery`)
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
    notes: tuple[str, ...] = ()


def _is_path(preset: str) -> bool:
    """Whether a ``preset:`` value is a file path (the rule of :func:`murkit.params.preset.load_preset`)."""
    return preset.endswith((".yaml", ".yml")) or "/" in preset or "\\" in preset


def _preset_file(path: str, file: str | None, key: str) -> dict[str, Any]:
    """Read a preset file named by a scenario with the scenario reader's limits (size, aliases, nesting...)."""
    try:
        st = os.stat(path)
    except OSError as err:
        raise ScenarioError(
            f"cannot read preset file '{path}': {err.strerror or err}", file=file, key=key
        ) from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(f"preset '{path}' is not a regular file", file=file, key=key)
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(f"preset file '{path}' is larger than {MAX_FILE_BYTES} bytes", file=file, key=key)
    try:
        return load_yaml(path)
    except ScenarioError as err:
        raise ScenarioError(
            f"{err.message} (the preset file of {key.rsplit('.', 1)[0]} in {file})", file=path, key=err.key
        ) from None


def _module_key(
    name: str, spec: ModuleSpec, err: MurkitInputError, file: str | None
) -> tuple[str | None, str]:
    """Where a preset error lies: (file, dotted key) in the scenario, or in the preset file it names."""
    key = f"modules.{name}"
    inner = err.key or ""
    if inner.startswith("overrides.") or inner == "overrides":
        rest = inner.removeprefix("overrides").lstrip(".")
        top = rest.split(".", 1)[0].split("[", 1)[0]
        if rest.endswith(".value") and not isinstance((spec.overrides or {}).get(top), dict):
            rest = rest.removesuffix(".value")  # a bare override: the user wrote no 'value' key
        return file, f"{key}.overrides" + (f".{rest}" if rest else "")
    if spec.params is not None:
        return file, f"{key}.params" + (f".{inner}" if inner else "")
    if err.file is not None and err.file != file and spec.preset is not None and _is_path(spec.preset):
        return err.file, inner  # an error inside the user's preset file
    return file, f"{key}.preset"


def _check_magnitudes(node: Any, file: str | None, key: str) -> None:
    """Refuse any number beyond :data:`MAX_PARAMETER` in preset data, naming its key.

    The preset loader accepts any finite number, and its mass-matrix check then reports the overflow under no
    key of the file.
    """
    stack: list[tuple[Any, str]] = [(node, key)]
    while stack:
        value, where = stack.pop()
        if isinstance(value, dict):
            stack.extend((v, f"{where}.{k}" if where else str(k)) for k, v in value.items())
        elif isinstance(value, list):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(value))
        elif isinstance(value, int | float) and not isinstance(value, bool) and abs(value) > MAX_PARAMETER:
            raise ScenarioError(
                f"magnitude {abs(value):.3g} is beyond the plausible {MAX_PARAMETER:g} for a module parameter "
                "(SI units)",
                file=file,
                key=where or None,
            )


def _module(name: str, spec: ModuleSpec, file: str | None) -> tuple[Module, Preset]:
    key = f"modules.{name}"
    if (spec.preset is None) == (spec.params is None):
        raise ScenarioError("give exactly one of 'preset' or 'params'", file=file, key=key)
    if spec.overrides:
        _check_magnitudes(spec.overrides, file, f"{key}.overrides")
    if spec.params is not None:
        _check_magnitudes(spec.params, file, f"{key}.params")
    try:
        if spec.params is not None:
            preset = preset_from_dict(
                spec.params, source_file=file, overrides=spec.overrides, overrides_file=file
            )
        elif spec.preset is not None and _is_path(spec.preset):
            data = _preset_file(spec.preset, file, f"{key}.preset")
            _check_magnitudes(data, spec.preset, "")
            preset = preset_from_dict(
                data,
                source_file=spec.preset,
                overrides=spec.overrides,
                overrides_file=file,
                require_version=True,
            )
        else:
            assert spec.preset is not None
            preset = load_preset(spec.preset, overrides=spec.overrides, overrides_file=file)
    except ScenarioError:
        raise
    except MurkitInputError as err:
        where_file, where_key = _module_key(name, spec, err, file)
        raise ScenarioError(err.message, file=where_file, key=where_key or None) from None
    return Module.from_preset(preset, name), preset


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


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _ends(i: int, spec: ConnectionSpec, modules: Mapping[str, Module], file: str | None) -> tuple[str, str]:
    """The two modules a connection joins: both known, not the same."""
    a, b = spec.between
    for m in (a, b):
        if m not in modules:
            raise ScenarioError(
                f"unknown module '{m}' (modules: {', '.join(modules)})",
                file=file,
                key=f"connections[{i}].between",
            )
    if a == b:
        raise ScenarioError(f"connects module '{a}' to itself", file=file, key=f"connections[{i}].between")
    return a, b


def _port_points(
    key: str, spec: ConnectionSpec, ends: tuple[str, str], modules: Mapping[str, Module], file: str | None
) -> tuple[np.ndarray, np.ndarray]:
    """The common point in each module's body frame from ``ports: [A's, B's]``, m."""
    assert spec.ports is not None
    points = []
    for mod_name, port in zip(ends, spec.ports, strict=True):
        mod = modules[mod_name]
        if port not in mod.ports:
            known = ", ".join(mod.ports) or "none"
            raise ScenarioError(
                f"module '{mod_name}' has no port '{port}' (its ports: {known})",
                file=file,
                key=f"{key}.ports",
            )
        points.append(np.asarray(mod.ports[port].position, dtype=float))
    return points[0], points[1]


def _connection_points(
    i: int, spec: ConnectionSpec, ends: tuple[str, str], modules: Mapping[str, Module], file: str | None
) -> tuple[np.ndarray, np.ndarray]:
    """The common point in the body frames of both ends (from their ports or the two ``point_`` keys), m."""
    key = f"connections[{i}]"
    a, b = ends
    allowed = (f"{POINT_PREFIX}{a}", f"{POINT_PREFIX}{b}")
    for k in spec.points:
        if k not in allowed:
            raise ScenarioError(
                f"unknown key '{k}' (allowed: between, ports, {', '.join(allowed)})",
                file=file,
                key=f"{key}.{k}",
            )
    if spec.ports is not None:
        if spec.points:
            raise ScenarioError("give either 'ports' or the two points, not both", file=file, key=key)
        return _port_points(key, spec, ends, modules, file)
    for m, k in zip(ends, allowed, strict=True):
        if k not in spec.points:
            raise ScenarioError(
                f"required key is missing: the common point in {m}'s body frame (3 numbers, m), or 'ports'",
                file=file,
                key=f"{key}.{k}",
            )
    return np.asarray(spec.points[allowed[0]], dtype=float), np.asarray(spec.points[allowed[1]], dtype=float)


def _connection(
    i: int, spec: ConnectionSpec, modules: Mapping[str, Module], X: Mapping[str, np.ndarray], file: str | None
) -> Connection:
    key = f"connections[{i}]"
    a, b = _ends(i, spec, modules, file)
    r_a, r_b = _connection_points(i, spec, (a, b), modules, file)
    xa, xb = X[a], X[b]
    conn = Connection(
        a=a, b=b, r_a=r_a, r_b=r_b, q_rel=np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, xa[3:7]), xb[3:7]))
    )
    dist, _ = pose_mismatch(conn, xa[0:3], xa[3:7], xb[0:3], xb[3:7])
    if dist > POSE_TOLERANCE_M:
        pa, pb = weld_points(NUMPY, conn, xa, xb)
        raise ScenarioError(
            f"initial poses are inconsistent with the connection: the common point is at "
            f"{np.round(pa, 6).tolist()} m from {a} and at {np.round(pb, 6).tolist()} m from {b} (mismatch "
            f"{dist:.3g} m > {POSE_TOLERANCE_M:g} m)",
            file=file,
            key=key,
        )
    return conn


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


#: Relative slack when asking whether a run is a whole number of fixed steps (decimal dt such as 0.01 is not
#: exact in binary: 1.0 / 0.01 = 100.00000000000001).
WHOLE_STEPS_RTOL = 1e-9


def _check_whole_steps(duration: float, dt: float, integrator: str, file: str | None) -> None:
    """A fixed-step run must be a whole number of steps: otherwise it would end early or late, not at ``duration``."""
    if integrator != "rk4":
        return  # the adaptive integrator ends exactly at the duration whatever its first step
    steps = duration / dt
    if abs(steps - round(steps)) <= WHOLE_STEPS_RTOL * max(1.0, steps):
        return
    n = max(1, round(steps))
    raise ScenarioError(
        f"the run of {duration:g} s is not a whole number of steps of dt = {dt:g} s ({steps:.6g} steps): "
        f"choose dt = {duration / n:.6g} s ({n} steps) or duration = {n * dt:.6g} s",
        file=file,
        key="simulation.dt",
    )


def _check_cholesky_on_loops(morphology: Morphology, form: str, method: str, file: str | None) -> None:
    """The NED form with a Cholesky solve cannot impose a loop of welds: refuse it at the key that chose it.

    A loop's rows are redundant, so ``Phi M^-1 Phi^T`` is singular and the solve would fail at the first step
    (spec 02, "Why Udwadia–Kalaba"); the body form, or ``uk_method: pinv``/``auto``, handles loops.
    """
    if form != "ned" or method != "cholesky":
        return
    loops = len(morphology.connections) - (len(morphology.modules) - len(morphology.components()))
    if loops > 0:
        raise ScenarioError(
            f"the connections form {loops} closed loop(s), whose constraint rows are redundant: a Cholesky "
            "solve of the NED form cannot impose them; use uk_method: pinv (or auto), or constraint_form: body",
            file=file,
            key="simulation.uk_method",
        )


def _check_composite(s: SimulationSpec, file: str | None) -> None:
    """``uk_method: composite`` needs rigid welds in the body form: refuse the keys that rule it out.

    The composite rigid body integrates each welded component as one 6-DOF body (decision 013); the NED rows
    and Baumgarte's stabilisation act on position-level residuals the composite body never has, so there is
    nothing for them to do and no consistent meaning to give them. The default, ``uk_method: auto``, is the
    composite body where it applies and leaves the welds of these runs to the Udwadia–Kalaba reference.
    """
    if s.uk_method != "composite":
        return
    if s.drift == "baumgarte":
        raise ScenarioError(
            "uk_method: composite integrates each welded component as one rigid body, which has no weld "
            "residual for drift: baumgarte to correct (it needs the NED form); use drift: projection or none "
            "with composite, or uk_method: auto (the default: Udwadia–Kalaba for these welds) with baumgarte",
            file=file,
            key="simulation.uk_method",
        )
    if s.constraint_form == "ned":
        raise ScenarioError(
            "uk_method: composite integrates each welded component as one rigid body in the body form; "
            "constraint_form: ned imposes the welds as the source's NED rows instead. Use constraint_form: "
            "body with composite, or uk_method: auto (the default: Udwadia–Kalaba for these welds) with ned",
            file=file,
            key="simulation.uk_method",
        )


def _check_rk4_stability(
    spec: ScenarioSpec, morphology: Morphology, env: Environment, file: str | None
) -> None:
    """Refuse a fixed step beyond RK4's stability for a module that is free for the whole run.

    A welded module's own fast modes are not modes of the assembly it belongs to, so only modules that no
    connection or event welds are checked (:mod:`murkit.sim.stability`).
    """
    s = spec.simulation
    if s.integrator != "rk4":
        return
    welded = {m for c in spec.connections for m in c.between}
    welded |= {m for ev in spec.events for m in (ev.connect or ())}
    check_free_modules_stable(morphology, env, s.dt, welded, file)


def check_free_modules_stable(
    morphology: Morphology, env: Environment, dt: float, welded: set[str], file: str | None
) -> None:
    """Refuse an RK4 step ``dt`` (s) beyond the stability of a module not in ``welded`` (the loader's check).

    Parameters
    ----------
    morphology : Morphology
    env : Environment
    dt : float
        The fixed RK4 step, s.
    welded : set of str
        Modules a connection or an event welds during the run (not checked).
    file : str or None
        The scenario file named in the error.

    Raises
    ------
    ScenarioError
        At ``simulation.dt``, naming the module and its fastest mode at rest.
    """
    for module in morphology.modules:
        if module.name in welded:
            continue
        modes = rest_modes(module.params, env)
        dt_max = max_stable_dt(modes)
        if dt > dt_max:
            fastest = float(np.max(np.abs(modes)))
            raise ScenarioError(
                f"dt = {dt:g} s is beyond RK4's stability for module '{module.name}': its fastest mode at rest "
                f"(|lambda| = {fastest:.3g} 1/s, from M^-1 D and the restoring stiffness) needs dt <= "
                f"{dt_max:.3g} s; with a larger step round-off grows every step and the run runs away. Choose "
                "a smaller dt or integrator: adaptive",
                file=file,
                key="simulation.dt",
            )


def _check_event_sequence(events: list[Event], spec: ScenarioSpec, file: str | None) -> None:
    """Replay the events on the connection set, refusing what cannot be replayed.

    No connect of a connected pair, no disconnect of a free one, and no two events of one pair at the same time
    (which of them applies first would be undefined).
    """
    active = {frozenset(c.between) for c in spec.connections}
    last_time: dict[frozenset[str], tuple[float, int]] = {}
    for i, ev in sorted(enumerate(events), key=lambda p: p[1].t):
        pair = frozenset((ev.a, ev.b))
        if pair in last_time and last_time[pair][0] == ev.t:
            raise ScenarioError(
                f"events[{last_time[pair][1]}] and events[{i}] both change '{ev.a}'-'{ev.b}' at {ev.t} s: which "
                "applies first is undefined; give them different times",
                file=file,
                key=f"events[{i}]",
            )
        last_time[pair] = (ev.t, i)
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
    data = require_versioned_mapping(data, file=file, version=FORMAT_VERSION, document="a scenario file")
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as err:
        raise scenario_error_from_validation(err, file=file, data=data) from None
    for name in spec.modules:
        if not MODULE_NAME.match(name):
            raise ScenarioError(
                f"module name {_short(name)} must be 1 to 64 letters, digits, '_' or '-' (it becomes the "
                "column names <name>.x ...)",
                file=file,
                key=f"modules.{name}",
            )
    s = spec.simulation
    if s.dt > s.duration:
        raise ScenarioError(
            f"dt ({s.dt} s) is longer than the run ({s.duration} s)", file=file, key="simulation.dt"
        )
    _check_whole_steps(s.duration, s.dt, s.integrator, file)
    if s.duration / s.dt > MAX_STEPS:
        raise ScenarioError(
            f"the run would take {s.duration / s.dt:.3g} steps of {s.dt:g} s (at most {MAX_STEPS:.0e}); "
            "choose a longer dt or a shorter duration",
            file=file,
            key="simulation.dt",
        )
    modules: dict[str, Module] = {}
    presets: dict[str, Preset] = {}
    X: dict[str, np.ndarray] = {}
    for name, mspec in spec.modules.items():
        modules[name], presets[name] = _module(name, mspec, file)
        X[name] = _pose(name, mspec, file)
    connections = tuple(_connection(i, c, modules, X, file) for i, c in enumerate(spec.connections))
    try:
        morphology = Morphology(modules=tuple(modules.values()), connections=connections)
    except ScenarioError as err:
        raise ScenarioError(err.message, file=file, key=err.key) from None
    _check_cholesky_on_loops(morphology, s.constraint_form, s.uk_method, file)
    _check_composite(s, file)
    env = spec.environment.environment()
    _check_rk4_stability(spec, morphology, env, file)
    try:
        options = s.options()
    except ScenarioError as err:  # e.g. output_format: parquet without pyarrow: the file named as well
        raise err.with_context(file=file) from None
    inputs, notes = module_inputs(spec, modules, presets, file)
    return MorphologyScenario(
        name=spec.name,
        file=file,
        morphology=morphology,
        X0=np.vstack([X[n] for n in modules]),
        env=env,
        inputs=inputs,
        events=_events(spec, modules, file),
        options=options,
        duration=s.duration,
        presets=presets,
        extras={"uncertainties": spec.uncertainties, "controller": spec.controller, "faults": spec.faults},
        notes=notes,
    )


def load_scenario(path: str | os.PathLike[str]) -> MorphologyScenario:
    """Read and validate a morphology scenario file (see the module docstring).

    Parameters
    ----------
    path : path-like
        The scenario file.

    Returns
    -------
    MorphologyScenario

    Raises
    ------
    ScenarioError
        Any problem, naming the file and (where there is one) the dotted key.
    """
    file = str(path)
    return scenario_from_dict(load_yaml(path), file=file)
