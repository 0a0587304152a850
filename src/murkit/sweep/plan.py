"""A sweep plan: the nominal scenario, its validated uncertainties, and the scenario of each sample.

A sample's scenario is built by writing its drawn values into a copy of the scenario document (preset keys as
module ``overrides``, initial conditions and inputs in place) and loading that document with the same strict
loader as ``murkit simulate`` (:func:`murkit.scenario.morphology.scenario_from_dict`). Every check of the loader
(parameter validity, pose consistency, PWM range) therefore applies to every sample, and a drawn value the loader
refuses makes that sample fail with the loader's message instead of producing a silently wrong run.

Presets named by ``preset:`` are parsed once, when the plan is made, and written into each sample's document
inline (``params:``, validated by the same :func:`murkit.params.preset.preset_from_dict`): a sample's document
then needs no file, and building it costs about a millisecond instead of a YAML parse per module.

Closed loop: a scenario with a ``controller:`` (and ``faults:``) section is swept with the controller designed
for the *nominal* modules (what the engineer knows), while each sample's plant has the drawn parameters: the
Monte-Carlo question is how a fixed design copes with the vehicles it did not model. The controller and fault
sections are validated once, on the nominal scenario, before any sample runs; uncertainties on PWM inputs are
refused with a controller (it drives the thrusters itself).
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.assembly.config import ControllerConfig
from murkit.assembly.thruster_faults import ThrusterFault
from murkit.backend import NUMPY
from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.yaml_io import load_yaml
from murkit.kinematics.rotations import euler_from_quat
from murkit.params.preset import read_yaml
from murkit.scenario.control_sections import control_from_scenario
from murkit.scenario.morphology import MorphologyScenario, scenario_from_dict
from murkit.sweep.uncertainty import SECTION, SweepSpec, draw_values, parse_uncertainties

_ATOMIC: frozenset[type] = frozenset({str, int, float, bool, type(None)})
"""Types of the scalars of a parsed document that :func:`_plain_copy` shares."""


@dataclass(frozen=True, kw_only=True)
class SweepPlan:
    """Everything needed to draw and build the samples of a sweep.

    Attributes
    ----------
    name : str
        Scenario name.
    file : str or None
        Scenario file.
    document : mapping
        The parsed scenario document (never modified).
    scenario : MorphologyScenario
        The nominal scenario.
    spec : SweepSpec
        The validated ``uncertainties:`` section.
    digest : str
        SHA-256 (hex) of the document and the nominal module parameters: identifies what a result folder was
        started from (``--resume`` refuses another).
    preset_documents : mapping of module name to mapping
        The parsed preset file of each module given by ``preset:`` (inlined into sample documents).
    controller : ControllerConfig or None
        The validated ``controller:`` section (None: open loop).
    faults : tuple of ThrusterFault
        The validated ``faults:`` section.
    """

    name: str
    file: str | None
    document: Mapping[str, Any]
    scenario: MorphologyScenario
    spec: SweepSpec
    digest: str
    preset_documents: Mapping[str, Mapping[str, Any]]
    controller: ControllerConfig | None = None
    faults: tuple[ThrusterFault, ...] = ()


def _digest(document: Mapping[str, Any], scenario: MorphologyScenario) -> str:
    nominal = {
        m.name: {
            "mass": m.params.mass,
            "inertia": m.params.inertia.tolist(),
            "vector": m.params.to_vector().tolist(),
            "volume": m.params.volume,
        }
        for m in scenario.morphology.modules
    }
    text = json.dumps({"scenario": document, "nominal": nominal}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def plan_from_dict(document: Mapping[str, Any], *, file: str | None = None) -> SweepPlan:
    """Validate a scenario document with an ``uncertainties:`` section and make its sweep plan.

    Parameters
    ----------
    document : mapping
        A parsed scenario file.
    file : str, optional
        Its path, named in error messages.

    Raises
    ------
    ScenarioError
        Naming the file and the dotted key (the ``controller:`` and ``faults:`` sections included).
    """
    scenario = scenario_from_dict(copy.deepcopy(dict(document)), file=file)
    controller, faults = control_from_scenario(scenario)
    spec = parse_uncertainties(scenario, document)
    if controller is not None:
        for i, p in enumerate(spec.parameters):
            if p.group == "input" and p.field == "pwm":
                raise ScenarioError(
                    "the controller drives the thrusters: PWM inputs cannot be uncertain in a closed-loop sweep",
                    file=file,
                    key=f"{SECTION}.parameters[{i}].key",
                )
    return SweepPlan(
        name=scenario.name,
        file=file,
        document=copy.deepcopy(dict(document)),
        scenario=scenario,
        spec=spec,
        digest=_digest(document, scenario),
        preset_documents=_preset_documents(document, scenario),
        controller=controller,
        faults=faults,
    )


def _preset_documents(document: Mapping[str, Any], scenario: MorphologyScenario) -> dict[str, dict[str, Any]]:
    """The parsed preset file of every module given by ``preset:`` (skipping any that cannot be re-read)."""
    out: dict[str, dict[str, Any]] = {}
    for name, mod_doc in document["modules"].items():
        source = scenario.presets[name].source_file
        if not isinstance(mod_doc, dict) or mod_doc.get("preset") is None or source is None:
            continue
        try:
            parsed = read_yaml(Path(source).read_text(encoding="utf-8"), file=source)
        except (OSError, MurkitInputError):
            continue
        if isinstance(parsed, dict):
            out[name] = parsed
    return out


def load_sweep(path: str | Path) -> SweepPlan:
    """Read a scenario file and make its sweep plan (see :func:`plan_from_dict`)."""
    file = str(path)
    return plan_from_dict(load_yaml(path), file=file)


def sample_document(plan: SweepPlan, values: Mapping[str, float]) -> dict[str, Any]:
    """The scenario document of one sample: the nominal document with the drawn values written in.

    Parameters
    ----------
    plan : SweepPlan
    values : mapping of label to value
        As returned by :func:`murkit.sweep.uncertainty.draw_values`.

    Returns
    -------
    dict
        A scenario document without an ``uncertainties:`` section.
    """
    doc: dict[str, Any] = _plain_copy(dict(plan.document))
    doc.pop(SECTION, None)
    overrides: dict[str, dict[str, Any]] = {}
    morph = plan.scenario.morphology
    for p in plan.spec.parameters:
        for module, label in zip(p.modules, p.labels(), strict=True):
            value = float(values[label])
            mod_doc = doc["modules"][module]
            if p.group == "preset":
                params = morph.modules[morph.index(module)].params
                preset = plan.scenario.presets[module]
                ov = overrides.setdefault(module, {})
                if p.field in ("mass", "inertia"):
                    # pin the inertia about the CoM so that varying the mass does not move it (preset docs)
                    inertia = np.asarray(ov.get("inertia", params.inertia.tolist()), dtype=float)
                    if p.field == "inertia":
                        assert p.index is not None
                        inertia[p.index, p.index] = value
                    else:
                        ov["mass"] = value
                    ov["inertia"] = inertia.tolist()
                    ov["inertia_about"] = "com"
                elif p.field == "volume":
                    ov["buoyancy"] = {"volume": value}
                else:
                    assert p.index is not None
                    if p.field == "r_b":
                        nominal = (params.r_b + preset.r_g).tolist()
                    else:
                        nominal = getattr(params, p.field).tolist()
                    vec = list(ov.get(p.field, nominal))
                    vec[p.index] = value
                    ov[p.field] = vec
            elif p.group == "initial":
                assert p.index is not None
                if p.field == "euler_deg":
                    if mod_doc.get("euler_deg") is None:
                        mod_doc["euler_deg"] = _nominal_euler(plan, module)
                        mod_doc.pop("quaternion", None)
                    vec = list(mod_doc["euler_deg"])
                else:
                    default = [0.0] * (6 if p.field == "velocity" else 3)
                    vec = list(mod_doc.get(p.field) or default)
                vec[p.index] = value
                mod_doc[p.field] = vec
            else:
                assert p.index is not None
                inputs = doc.setdefault("inputs", {})
                entry = inputs.setdefault(module, {})
                vec = list(entry.get(p.field) or [0.0] * 6)
                vec[p.index] = value
                entry[p.field] = vec
    for module, ov in overrides.items():
        mod_doc = doc["modules"][module]
        merged = dict(mod_doc.get("overrides") or {})
        merged.update(ov)
        mod_doc["overrides"] = merged
    for module, preset_doc in plan.preset_documents.items():
        mod_doc = doc["modules"][module]
        del mod_doc["preset"]
        mod_doc["params"] = _plain_copy(dict(preset_doc))
    return doc


def _plain_copy(node: Any) -> Any:
    """A deep copy of parsed YAML: new dicts and lists all the way down, every other value shared.

    The scalars of a parsed document (str, int, float, bool, None) are immutable, so sharing them is what
    :func:`copy.deepcopy` does; this copy skips its memo and dispatch (about a third of its time). Any other
    node (a subclass of dict or list, a tuple, a date) goes to :func:`copy.deepcopy`.
    """
    kind = type(node)
    if kind is dict:
        return {k: _plain_copy(v) for k, v in node.items()}
    if kind is list:
        return [_plain_copy(v) for v in node]
    if kind in _ATOMIC:
        return node
    return copy.deepcopy(node)


def _nominal_euler(plan: SweepPlan, module: str) -> list[float]:
    """Roll, pitch, yaw (deg) of a module given by a quaternion (or none) in the document."""
    q = np.asarray(plan.document["modules"][module].get("quaternion") or [1.0, 0.0, 0.0, 0.0], dtype=float)
    return [float(v) for v in np.degrees(np.asarray(euler_from_quat(NUMPY, q / np.linalg.norm(q))))]


def sample_scenario(plan: SweepPlan, k: int) -> tuple[dict[str, float], MorphologyScenario]:
    """Draw sample ``k`` and build its scenario.

    Parameters
    ----------
    plan : SweepPlan
    k : int
        Sample index (>= 0).

    Returns
    -------
    (values, scenario)
        The drawn values (label to value) and the sample's scenario.

    Raises
    ------
    ScenarioError
        When the loader refuses a drawn value (e.g. a negative damping); the message names the file and key.
    """
    values = draw_values(plan.spec, k)
    doc = sample_document(plan, values)
    return values, scenario_from_dict(doc, file=plan.file)
