"""Docking scenario files: validation and loading (spec 00, "Scenario files"; spec 05; Table P7).

A docking scenario names its vehicles (planar models, initial states, cameras with their targets, distance
limits), fixed objects, the communication links, the controller tuning, the capture tolerances and the run
length. Every key is validated strictly (unknown keys and wrong types are errors, nothing is coerced), and
every problem becomes a :class:`murkit.errors.ScenarioError` naming the file and the dotted key. Angles in the
file are in degrees where the key says ``_deg``; the loaded
:class:`~murkit.docking.setup.DockingScenario` is SI (rad) throughout. Example:
``examples/docking-p7.yaml``. The schema of each section is in :mod:`murkit.scenario.docking_schema`; this
module checks across keys and builds the domain objects.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from murkit.control.discretisation import TABLEAUX
from murkit.docking.setup import (
    DEFAULT_FINAL_MAX_ITER,
    DEFAULT_MAX_ITER,
    STOP_GAP,
    STOP_STEP,
    BlueRovPlantOptions,
    CameraSpec,
    CaptureSpec,
    DistanceLimit,
    DmpcSettings,
    DockingScenario,
    HoldGains,
    PortSpec,
    VehicleSpec,
)
from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.limits import (
    MAX_DURATION_S,
)
from murkit.formats.schema_errors import did_you_mean, dotted_key, known_keys, scenario_error_from_validation
from murkit.formats.yaml_io import (
    load_yaml,
    parse_yaml_text,
    require_versioned_mapping,
)
from murkit.params.preset import load_preset
from murkit.scenario.docking_schema import BlueRovFile, ControllerFile, DockingScenarioFile, VehicleFile
from murkit.scenario.docking_target import (
    check_initial_clearance,
    check_target,
    target_captures,
    target_pairs,
    unknown_name,
)

FORMAT_VERSION = 1
"""The scenario format version this loader reads (the ``murkit:`` key)."""

CONFIGURATIONS: dict[str, tuple[str, ...]] = {
    "real-time": (
        "controller.solver.name=sqp",
        "controller.solver.max_iter=1",
        f"controller.solver.final_max_iter={DEFAULT_FINAL_MAX_ITER}",
        "controller.consensus=closed-form",
        "controller.multiplier_update=nesterov",
        f"controller.stop_gap={STOP_GAP}",
        f"controller.stop_step={STOP_STEP}",
        "controller.solver.round_qp=gauss-newton",
    ),
    "ipopt": (
        "controller.solver.name=ipopt",
        "controller.solver.max_iter=200",
        "controller.solver.final_max_iter=",
        "controller.multiplier_update=subgradient",
        "controller.stop_gap=",
    ),
    "source-faithful": (
        "controller.solver.name=ipopt-opti-faithful",
        "controller.solver.final_max_iter=",
        "controller.consensus=states",
        "controller.multiplier_update=subgradient",
        "controller.stop_gap=",
    ),
}
"""Named solver configurations of the docking controller as ``--set`` overrides (issue 17, item 4).

``real-time`` is the default (what a file without these keys gets): θ in closed form, one SQP iteration per
round (its QP with the Gauss–Newton Hessian, condensed, DAQP), the final round converged, Nesterov's multiplier
updates, the negotiation stopped once converged (decision 027). ``ipopt`` is the former default: IPOPT on the
stage-wise problem, expanded, warm-started, to convergence every round, sub-gradient updates. ``source-faithful``
is the source's: CasADi Opti, IPOPT defaults, θ as decision variables, sub-gradient updates (issue 7's
baseline). ``murkit dock FILE --set ...`` takes them one by one; :func:`load_docking_scenario` takes the tuple as
overrides."""


def effective_links(doc: DockingScenarioFile) -> list[tuple[str, str]]:
    """The file's links; with a target and no ``links`` key, every two vehicles (in file order)."""
    if doc.target is not None and "links" not in doc.model_fields_set:
        names = list(doc.vehicles)
        return [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
    return [(a, b) for a, b in doc.links]


def _check_links(doc: DockingScenarioFile, file: str | None) -> set[frozenset[str]]:
    """Objects and vehicles named apart; each link joins two different known vehicles, once. Returns the links."""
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
                raise ScenarioError(
                    unknown_name("vehicle", end, list(vehicles)), file=file, key=f"links[{i}][{j}]"
                )
        if a == b:
            raise ScenarioError("a link must join two different vehicles", file=file, key=f"links[{i}]")
        if frozenset((a, b)) in linked:
            raise ScenarioError(f"link {a}-{b} is given twice", file=file, key=f"links[{i}]")
        linked.add(frozenset((a, b)))
    return {frozenset(link) for link in effective_links(doc)}


def _check_targets(doc: DockingScenarioFile, linked: set[frozenset[str]], file: str | None) -> None:
    """Cameras target another vehicle over a link, or an object; distance limits name known objects."""
    for vname, veh in doc.vehicles.items():
        for cname, cam in veh.cameras.items():
            key = f"vehicles.{vname}.cameras.{cname}.target"
            if cam.target == vname:
                raise ScenarioError("a camera cannot target its own vehicle", file=file, key=key)
            if cam.target in doc.vehicles:
                if frozenset((vname, cam.target)) not in linked:
                    raise ScenarioError(
                        f"target vehicle {cam.target!r} must be linked to {vname!r} (add it to 'links'): the "
                        "cone is negotiated over that link",
                        file=file,
                        key=key,
                    )
            elif cam.target not in doc.objects:
                raise ScenarioError(
                    unknown_name("target", cam.target, [*doc.vehicles, *doc.objects])
                    + " (not a vehicle or object)",
                    file=file,
                    key=key,
                )
        for i, lim in enumerate(veh.distance_limits):
            if lim.object not in doc.objects:
                raise ScenarioError(
                    f"unknown object {lim.object!r}",
                    file=file,
                    key=f"vehicles.{vname}.distance_limits[{i}].object",
                )


def _check_capture(doc: DockingScenarioFile, file: str | None) -> None:
    """Each capture rule names two different known vehicles, and no pair has two rules."""
    captured: dict[frozenset[str], int] = {}
    for i, cap in enumerate(doc.capture):
        for j, end in enumerate(cap.between):
            if end not in doc.vehicles:
                raise ScenarioError(
                    unknown_name("vehicle", end, list(doc.vehicles)),
                    file=file,
                    key=f"capture[{i}].between[{j}]",
                )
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


def _check_controller(doc: DockingScenarioFile, file: str | None) -> None:
    """The run within the duration bound; ``final_max_iter`` for the SQP solver only."""
    c = doc.controller
    run_time = doc.simulation.samples * c.dt
    if run_time > MAX_DURATION_S:
        raise ScenarioError(
            f"the run would last {run_time:.3g} s ({doc.simulation.samples} samples of {c.dt:g} s; at "
            f"most {MAX_DURATION_S:.0e} s)",
            file=file,
            key="simulation.samples",
        )
    if c.solver.final_max_iter is not None and c.solver.name != "sqp":
        raise ScenarioError(
            "'final_max_iter' applies to the 'sqp' solver only",
            file=file,
            key="controller.solver.final_max_iter",
        )


def _check_plant(doc: DockingScenarioFile, file: str | None) -> None:
    """``bluerov`` settings only for the 6-DOF plant, its step dividing the sample time, its preset driven."""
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
    if sim.plant != "bluerov-6dof":
        return
    preset = (sim.bluerov or BlueRovFile()).preset
    try:
        found = load_preset(preset)
    except MurkitInputError as err:
        raise ScenarioError(f"preset {preset!r}: {err}", file=file, key="simulation.bluerov.preset") from None
    if not found.thrusters:
        raise ScenarioError(
            f"preset {preset!r} has no thrusters to allocate to", file=file, key="simulation.bluerov.preset"
        )


def _check_cone_margin(doc: DockingScenarioFile, file: str | None) -> None:
    """The cone margin leaves something of every camera's half-angle."""
    c = doc.controller
    for vname, veh in doc.vehicles.items():
        for cname, cam in veh.cameras.items():
            if c.cone_margin_deg >= cam.half_angle_deg:
                raise ScenarioError(
                    f"cone margin {c.cone_margin_deg} deg leaves nothing of the {cam.half_angle_deg} deg "
                    f"half-angle of {vname}.{cname}",
                    file=file,
                    key="controller.cone_margin_deg",
                )


def _cross_check(doc: DockingScenarioFile, file: str | None) -> None:
    """Check across keys, each error naming the offending key (in the order the file's sections come)."""
    linked = _check_links(doc, file)
    _check_targets(doc, linked, file)
    _check_capture(doc, file)
    check_target(doc, linked, file)
    _check_controller(doc, file)
    _check_plant(doc, file)
    _check_cone_margin(doc, file)


def _bluerov_options(b: BlueRovFile | None) -> BlueRovPlantOptions:
    """The 6-DOF plant's options: the file's ``simulation.bluerov`` keys are the dataclasses' fields by name."""
    if b is None:
        return BlueRovPlantOptions()
    return BlueRovPlantOptions(**b.model_dump(exclude={"gains"}), gains=HoldGains(**b.gains.model_dump()))


def _settings(c: ControllerFile) -> DmpcSettings:
    """The docking MPC's settings from ``controller:`` (angles in rad, the tableau by name).

    ``max_iter`` and ``final_max_iter`` left out take the solver's defaults (``DEFAULT_MAX_ITER``,
    ``DEFAULT_FINAL_MAX_ITER`` for ``sqp``).
    """
    given = c.solver.model_fields_set
    max_iter = c.solver.max_iter if "max_iter" in given else DEFAULT_MAX_ITER[c.solver.name]
    final = c.solver.final_max_iter
    if final is None and c.solver.name == "sqp" and "final_max_iter" not in given:
        final = DEFAULT_FINAL_MAX_ITER
    return DmpcSettings(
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
        solver_options={"max_iter": max_iter, **c.solver.options},
        multiplier_update=c.multiplier_update,
        consensus=c.consensus,
        final_max_iter=final,
        time_budget=c.time_budget,
        stop_gap=c.stop_gap,
        stop_step=c.stop_step,
        round_qp=c.solver.round_qp,
    )


def _vehicle(name: str, v: VehicleFile, c: ControllerFile) -> VehicleSpec:
    """One vehicle: planar model, initial state ``[N, E, yaw, u, v, r]``, weights (its own or the controller's)."""
    w = v.weights or c.weights
    return VehicleSpec(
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
        distance_limits=tuple(DistanceLimit(target=d.object, d_max=d.d_max) for d in v.distance_limits),
        dock_point=np.array(v.dock_point),
        size=np.array(v.size),
        ports=tuple(
            PortSpec(name=pn, position=np.array(port.position), facing=math.radians(port.facing_deg))
            for pn, port in v.ports.items()
        ),
        hull_radius=v.hull_radius,
    )


def _to_domain(doc: DockingScenarioFile, file: str | None) -> DockingScenario:
    return DockingScenario(
        name=doc.name,
        vehicles=tuple(_vehicle(name, v, doc.controller) for name, v in doc.vehicles.items()),
        objects={k: np.array(p) for k, p in doc.objects.items()},
        links=tuple(effective_links(doc)),
        controller=_settings(doc.controller),
        capture=tuple(
            CaptureSpec(
                between=(cap.between[0], cap.between[1]),
                position_tol=cap.position_tol,
                heading_tol=math.radians(cap.heading_tol_deg),
                speed_tol=cap.speed_tol,
            )
            for cap in doc.capture
        )
        + target_captures(doc),
        target=target_pairs(doc),
        clearance=doc.controller.clearance,
        weld=doc.target.weld if doc.target is not None else True,
        sequence=doc.target.sequence if doc.target is not None else "simultaneous",
        samples=doc.simulation.samples,
        plant_substeps=doc.simulation.plant_substeps,
        stop_at_capture=doc.simulation.stop_at_capture,
        source=file,
        plant=doc.simulation.plant,
        bluerov=_bluerov_options(doc.simulation.bluerov),
    )


def _schema_error(err: ValidationError, file: str | None, data: Any = None) -> ScenarioError:
    """Turn a schema error into a ScenarioError, reporting an unknown key first, with a did-you-mean.

    An unknown key is usually a typo that also makes the intended key look missing: the first unknown key
    that is close to a key the schema knows at its place is reported with it ("did you mean", as the other
    scenario files, :func:`murkit.formats.schema_errors.did_you_mean`), else the first unknown key; without one,
    the first problem is reported as :func:`murkit.formats.schema_errors.scenario_error_from_validation` does.
    """
    problems = err.errors(include_url=False)
    unknown = [p for p in problems if p.get("type") == "extra_forbidden"]
    if unknown:
        more = f" ({len(problems) - 1} more problem(s) in the file)" if len(problems) > 1 else ""
        for p in unknown:
            loc = p["loc"]
            guess = (
                did_you_mean(loc[-1], known_keys(DockingScenarioFile, loc))
                if isinstance(loc[-1], str)
                else None
            )
            if guess is not None:
                return ScenarioError(
                    f"unknown key: did you mean '{guess}'?" + more, file=file, key=dotted_key(loc)
                )
        return ScenarioError(
            "unknown key (not part of the docking scenario format; check the spelling)" + more,
            file=file,
            key=dotted_key(unknown[0]["loc"]),
        )
    return scenario_error_from_validation(err, file=file, data=data, model=DockingScenarioFile)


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
        raise _schema_error(err, file, data) from None
    _cross_check(doc, file)
    try:
        scenario = _to_domain(doc, file)
    except ValueError as err:  # remaining physical checks of the domain objects
        raise ScenarioError(str(err), file=file) from None
    _check_initial_cones(scenario, file)
    check_initial_clearance(scenario, file)
    _check_solver_options(doc, scenario, file)
    return scenario


def _check_initial_cones(scenario: DockingScenario, file: str | None) -> None:
    """Refuse initial poses that put a camera's target outside its cone (issue 18, item 5).

    See :func:`murkit.docking.cones.initial_cone_violations`; the first violation is reported at the camera's
    key, naming the vehicle, the camera, the target, its bearing and the limit.
    """
    from murkit.docking.cones import initial_cone_violations

    found = initial_cone_violations(scenario)
    if not found:
        return
    c = found[0]
    margin = math.degrees(scenario.controller.cone_margin)
    where = (
        "at the camera's own position (no bearing)"
        if math.isnan(c.bearing)
        else f"at bearing {math.degrees(c.bearing):+.1f} deg from the camera axis"
    )
    more = f" ({len(found) - 1} more camera(s) likewise)" if len(found) > 1 else ""
    raise ScenarioError(
        f"at the initial poses, {c.vehicle}'s camera {c.camera!r} does not see its target {c.target!r}: it is "
        f"{where}, beyond the limit of +/-{math.degrees(c.limit):.1f} deg (half-angle less cone_margin_deg "
        f"{margin:g}); change the initial position or yaw of {c.vehicle} or {c.target}{more}",
        file=file,
        key=f"vehicles.{c.vehicle}.cameras.{c.camera}",
    )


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
