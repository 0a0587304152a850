"""Hostile ``controller:``, ``faults:`` and ``uncertainties:`` sections: every malformed or contradictory
section is refused with a :class:`~murkit.errors.MurkitInputError` naming the file and the dotted key (spec
00: exit status 2, no traceback), before anything runs.

The morphology loader passes these three sections through raw; the features that own them validate them:
``murkit simulate`` calls :func:`murkit.scenario.control_sections.control_from_scenario` on the loaded scenario, and
``murkit sweep`` calls :func:`murkit.sweep.plan.load_sweep`. Reference: ``docs/scenario-reference.md`` (the
key tables of ``controller``, ``faults[i]`` and ``uncertainties``, and the rules at its top: nothing is
coerced, unknown keys are errors, every number is finite and within the plausibility bounds of
:mod:`murkit.formats.limits`), the module docstrings of :mod:`murkit.scenario.control_sections` and
:mod:`murkit.sweep.uncertainty`. Each mutation starts from a valid document (checked to load) and its expected
outcome follows from those documents, not from the code under test.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
from hostile import (
    SETTINGS,
    WRONG_VALUES,
    Pairs,
    Raw,
    category,
    deleted,
    dotted,
    emit_document,
    expect_main_refusal,
    expect_refusal,
    get,
    mapping_paths,
    numeric_paths,
    refuse_doc,
    replaced,
    walk,
    work_folder,
    write,
    write_doc,
)
from hypothesis import given
from hypothesis import strategies as st

from murkit.formats.yaml_io import MAX_DEPTH
from murkit.scenario.control_sections import control_from_scenario
from murkit.scenario.morphology import load_scenario, scenario_from_dict
from murkit.sweep.plan import load_sweep, plan_from_dict

AREAS = {
    "controller": "controller section",
    "faults": "faults section",
    "uncertainties": "uncertainties section",
}

LQR: dict = {
    "murkit": 1,
    "name": "hostile-control",
    "environment": {"current": [0.1, 0.0, 0.0]},
    "modules": {
        "v1": {"preset": "bluerov-tank", "position": [0.0, 0.0, 1.0]},
        "v2": {"preset": "bluerov-tank", "position": [0.0, 0.338, 1.0]},
    },
    "connections": [{"between": ["v1", "v2"], "ports": ["starboard", "port"]}],
    "controller": {
        "type": "lqr", "period": 0.05, "reference": "v1",
        "waypoints": [{"position": [0.0, 0.169, 1.0], "yaw_deg": 0.0, "hold": 1.0},
                      {"position": [0.5, 0.169, 1.0], "yaw_deg": 30.0, "hold": 0.5}],
        "speed": 0.2, "yaw_rate_deg": 10.0,
        "gains": {"position": 0.1, "attitude_deg": 5.7, "velocity": 0.2, "rate_deg": 17.2,
                  "integral_time": 4.0, "effort": 0.3},
        "allocation": {"method": "qp", "rate_limit": 200.0,
                       "weights": {"v2": [1.0, 1.0, 1.0, 1.0, 2.0, 2.0]}},
        "detection": {"enabled": True, "threshold": 0.5, "explained": 0.8, "confirm": 0.2,
                      "filter_time": 0.1},
        "blend_time": 3.0,
    },
    "faults": [
        {"at": 2.0, "module": "v1", "thruster": 1, "kind": "dead"},
        {"at": 3.0, "module": "v2", "thruster": "t5", "kind": "stuck", "value": 1600.0},
        {"at": 4.0, "module": "v2", "thruster": 2, "kind": "weakened", "value": 0.5},
    ],
    "simulation": {"duration": 5.0, "dt": 0.01, "output_every": 5},
}  # fmt: skip
"""Two welded BlueROVs (6 thrusters each, ``t1 .. t6``) under the LQR, with every ``controller`` key set
(waypoints, tuned gains, QP allocation with rate limit and weights, detection) and one fault of each kind, the
thruster named by 1-based index and by name."""

MPC: dict = {
    "murkit": 1,
    "name": "hostile-mpc",
    "modules": {
        "v1": {"preset": "bluerov-tank", "position": [0.0, 0.0, 1.0]},
        "bracket": {"preset": "bluerov-bracket", "position": [0.0, 0.391, 1.0]},
        "v2": {"preset": "bluerov-tank", "position": [0.0, 0.782, 1.0]},
    },
    "connections": [
        {"between": ["v1", "bracket"], "ports": ["starboard", "port"]},
        {"between": ["bracket", "v2"], "ports": ["starboard", "port"]},
    ],
    "controller": {
        "type": "mpc",
        "mpc": {"horizon": 10},
        "setpoint": {"position": [1.0, 0.391, 1.0], "yaw_deg": 30.0, "hold": 0.0},
        "allocation": {"method": "pinv"},
        "detection": {"enabled": False},
    },
    "faults": [{"at": 1.0, "module": "v2", "thruster": "t5", "kind": "stuck"}],
    "simulation": {"duration": 2.0, "dt": 0.01},
}
"""The MPC variant (examples/station-keeping-mpc.yaml): a setpoint instead of waypoints, ``mpc:`` settings, a
passive bracket (no thrusters) between the vehicles, a stuck fault holding the last command."""

SWEEP: dict = {
    "murkit": 1,
    "name": "hostile-sweep",
    "modules": {
        "A": {"preset": "test-module", "position": [0.0, 0.0, 0.0]},
        "B": {"preset": "test-module", "position": [0.0, 1.0, 0.0],
              "overrides": {"linear_damping": [10.0, 5.0, 5.0, 0.001, 0.001, 0.001]}},
        "C": {"preset": "test-module", "position": [5.0, 0.0, 0.0], "euler_deg": [10.0, 0.0, 0.0],
              "overrides": {"buoyancy": {"volume": 0.0195}}},
        "D": {"preset": "sphere-thruster", "position": [0.0, 0.0, 5.0]},
    },
    "connections": [{"between": ["A", "B"], "point_A": [0.0, 0.5, 0.0], "point_B": [0.0, -0.5, 0.0]}],
    "inputs": {"A": {"wrench": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]}, "D": {"pwm": [1550.0]}},
    "simulation": {"duration": 1.0, "dt": 0.01},
    "uncertainties": {
        "seed": 20240601,
        "parameters": [
            {"key": "linear_damping[0]", "modules": ["B"], "distribution": "uniform", "low": -5.0,
             "high": 5.0, "relative": False, "shared": False},
            {"key": "mass", "modules": ["A", "B"], "distribution": "normal", "mean": 0.0, "std": 0.05,
             "relative": True, "shared": True},
            {"key": "volume", "modules": ["C"], "distribution": "normal", "std": 0.001, "relative": False},
            {"key": "initial.euler_deg[0]", "modules": ["C"], "distribution": "uniform", "low": -5.0,
             "high": 5.0, "relative": False},
            {"key": "initial.velocity[1]", "modules": ["A"], "distribution": "normal", "std": 0.01,
             "relative": False},
            {"key": "input.wrench[0]", "modules": ["A"], "distribution": "normal", "mean": 0.1, "std": 0.05,
             "relative": True},
            {"key": "input.pwm[0]", "modules": ["D"], "distribution": "uniform", "low": -20.0, "high": 20.0,
             "relative": False},
        ],
        "bands": ["A.x", "A.y", "A.yaw", "D.pwm1"],
        "metrics": ["final.A.x", "max.A.u", "absmax.C.roll", "mean.D.thrust1", "min.B.y"],
    },
}  # fmt: skip
"""Case B of examples/sweep-case-b.yaml extended to every group of uncertain keys: a preset vector entry, the
scalar ``mass`` (shared, relative) and ``volume`` (C is given a displaced volume), an initial Euler angle of
the free module C, an initial velocity of the welded A, a constant wrench and a constant PWM command (D has
one thruster), with explicit bands and metrics of each statistic."""

BASES = {"lqr": LQR, "mpc": MPC, "sweep": SWEEP}
SECTIONS = {"lqr": ("controller", "faults"), "mpc": ("controller", "faults"), "sweep": ("uncertainties",)}

NONE_OK = {
    ("lqr", ("faults",)), ("mpc", ("faults",)), ("lqr", ("controller", "reference")),
    ("lqr", ("controller", "waypoints")), ("lqr", ("controller", "waypoints", 0, "yaw_deg")),
    ("lqr", ("controller", "waypoints", 1, "yaw_deg")), ("lqr", ("controller", "allocation", "rate_limit")),
    ("lqr", ("controller", "allocation", "weights")), ("lqr", ("faults", 1, "value")),
    ("mpc", ("controller", "mpc")), ("mpc", ("controller", "setpoint")),
    ("mpc", ("controller", "setpoint", "yaw_deg")), ("sweep", ("uncertainties", "bands")),
    ("sweep", ("uncertainties", "metrics")), ("sweep", ("uncertainties", "parameters", 1, "mean")),
    ("sweep", ("uncertainties", "parameters", 5, "mean")),
}  # fmt: skip
"""Slots whose documented default is "none" (so ``null`` is valid): no faults, the default reference module,
holding station, the previous heading, no rate limit, equal weights, default MPC settings, a stuck thruster
holding its last command, default bands and metrics, a zero mean."""
NULL_ELSEWHERE = {("lqr", ("controller",)), ("mpc", ("controller",))}
"""``controller: null`` is a valid "no controller"; with faults present it is refused at ``faults`` (checked
in :func:`test_fault_contradictions`), not at ``controller``."""


def _section_paths(base: str) -> list[tuple[str, tuple]]:
    return [(base, p) for s in SECTIONS[base] for p, _ in walk(BASES[base][s], (s,))]


ALL_PATHS = [c for b in BASES for c in _section_paths(b)]
MAPPINGS = [(b, (s, *p)) for b in BASES for s in SECTIONS[b] for p in mapping_paths(BASES[b][s])]
NUMERIC = [(b, (s, *p)) for b in BASES for s in SECTIONS[b] for p in numeric_paths(BASES[b][s])]


def _load(base: str, path: Path):
    """What the owning command does with the file: ``murkit sweep`` plans it, ``murkit simulate`` loads it and
    validates its control sections."""
    if base == "sweep":
        return load_sweep(path)
    return control_from_scenario(load_scenario(path))


def _area(path: tuple) -> str:
    return AREAS[path[0]]


def _case_id(case) -> str:
    return f"{case[0]}:{dotted(case[1])}"


work = work_folder("hostile-sections")
_write_doc = write_doc  # the name test_deep_nesting_inside_a_section was written with (see _refused)


def _refused(work: Path, base: str, doc, key: str, area: str, *, exact: bool = False):
    """:func:`hostile.refuse_doc` with the loader of ``base``.

    The property tests here draw from the three sections at once, so which area a case counts for depends on
    the examples; Hypothesis derives their (derandomised) examples from each test's source, so those sources
    stay as they were written and the table's per-area counts stay comparable between runs."""
    return refuse_doc(area, lambda p: _load(base, p), work, doc, key=key, exact=exact)


def test_base_documents_are_valid(work):
    """The starting documents, as written by the test's YAML writer, load with what they say (hand-read):
    thrusters ``1``, ``t5``, ``2`` are 0-based 0, 4, 1; the sweep draws 1+2+1+1+1+1+1 = 8 values."""
    config, faults = _load("lqr", write_doc(work, LQR))
    assert config is not None and config.kind == "lqr" and len(config.waypoints) == 2
    assert [(f.module, f.thruster, f.kind) for f in faults] == [("v1", 0, "dead"), ("v2", 4, "stuck"),
                                                                 ("v2", 1, "weakened")]  # fmt: skip
    config, faults = _load("mpc", write_doc(work, MPC))
    assert config is not None and config.kind == "mpc" and config.horizon == 10 and len(faults) == 1
    plan = _load("sweep", write_doc(work, SWEEP))
    assert len(plan.spec.labels()) == 8
    assert [m.name for m in plan.spec.metrics] == SWEEP["uncertainties"]["metrics"]


# --- schema mutations at every key of the three sections ----------------------------------------------------


@SETTINGS
@given(case=st.sampled_from(ALL_PATHS), data=st.data())
def test_wrong_type_anywhere(work, case, data):
    """A value of another type at any key of the sections is refused, naming that key (or the entry holding
    it).

    ``thruster`` (an index or a name) and ``gains`` (``auto`` or a mapping) also take a string, but not ``"not
    a valid value"``, which names no thruster and is not ``auto``."""
    base, path = case
    original = get(BASES[base], path)
    allowed = {category(original)} | ({"null"} if case in NONE_OK | NULL_ELSEWHERE else set())
    kind = data.draw(st.sampled_from([k for k in WRONG_VALUES if k not in allowed]))
    doc = replaced(BASES[base], path, copy.deepcopy(WRONG_VALUES[kind]))
    _refused(work, base, doc, dotted(path), _area(path))


_PAR = ("uncertainties", "parameters")
REQUIRED = [
    ("lqr", ("controller", "type")), ("lqr", ("controller", "waypoints", 1, "position")),
    ("mpc", ("controller", "setpoint", "position")), ("lqr", ("faults", 0, "at")),
    ("lqr", ("faults", 1, "module")), ("lqr", ("faults", 1, "thruster")), ("lqr", ("faults", 2, "kind")),
    ("lqr", ("faults", 2, "value")), ("sweep", ("uncertainties", "seed")), ("sweep", _PAR),
    ("sweep", (*_PAR, 0, "key")), ("sweep", (*_PAR, 0, "modules")), ("sweep", (*_PAR, 0, "distribution")),
    ("sweep", (*_PAR, 0, "relative")), ("sweep", (*_PAR, 0, "low")), ("sweep", (*_PAR, 3, "high")),
    ("sweep", (*_PAR, 1, "std")),
]  # fmt: skip
"""Keys the reference marks "required": ``type``, a waypoint's ``position``, every fault key but ``value``
(required for ``weakened``), the uncertainty ``seed`` and ``parameters``, and per parameter ``key``,
``modules``, ``distribution``, ``relative``, ``std`` (normal) and ``low``/``high`` (uniform)."""


@SETTINGS
@given(case=st.sampled_from(REQUIRED))
def test_missing_required_key(work, case):
    """Removing a required key is refused, naming it (or the entry that lacks it)."""
    base, path = case
    _refused(work, base, deleted(BASES[base], path), dotted(path), _area(path))


@SETTINGS
@given(
    case=st.sampled_from(MAPPINGS),
    name=st.from_regex(r"\Azz[a-z0-9_]{0,10}\Z"),
    value=st.sampled_from(list(WRONG_VALUES.values())),
)
def test_unknown_key_at_every_level(work, case, name, value):
    """An unknown key at any level of the sections is refused naming it (in ``allocation.weights`` it names a
    module that does not exist, also refused there)."""
    base, path = case
    doc = copy.deepcopy(BASES[base])
    get(doc, path)[name] = copy.deepcopy(value)
    _refused(work, base, doc, dotted((*path, name)), _area(path))


@SETTINGS
@given(case=st.sampled_from(MAPPINGS), data=st.data())
def test_duplicate_key_is_an_error_naming_it(work, case, data):
    """A key given twice in one mapping of the sections (YAML requires unique keys) is refused naming that
    very key: a second ``period`` or ``std`` must not silently replace the first."""
    base, path = case
    node = get(BASES[base], path)
    key = data.draw(st.sampled_from(sorted(node, key=str)))
    second = data.draw(st.sampled_from([node[key], *WRONG_VALUES.values()]))
    doc = replaced(BASES[base], path, Pairs((*node.items(), (key, second))))
    _refused(work, base, doc, dotted((*path, key)), _area(path), exact=True)


@SETTINGS
@given(case=st.sampled_from(NUMERIC), text=st.sampled_from([".nan", ".inf", "-.inf", "1e400", "-1e999"]))
def test_non_finite_numbers_in_the_file(work, case, text):
    """NaN, infinities and overflowing literals at any number of the sections are refused at their key."""
    base, path = case
    _refused(work, base, replaced(BASES[base], path, Raw(text)), dotted(path), _area(path), exact=True)


@pytest.mark.parametrize("case", NUMERIC, ids=_case_id)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_numbers_through_the_dict_api(case, value):
    """NaN/Inf given without the YAML layer (:func:`scenario_from_dict` passes the sections through raw) are
    refused at their key by the owning feature."""
    base, path = case
    doc = replaced(BASES[base], path, value)
    if base == "sweep":
        load = lambda: plan_from_dict(doc, file="d.yaml")  # noqa: E731
    else:
        load = lambda: control_from_scenario(scenario_from_dict(doc, file="d.yaml"))  # noqa: E731
    expect_refusal(_area(path), load, file="d.yaml", key=dotted(path))


# --- absurd magnitudes: the plausibility bounds hold in these sections too ----------------------------------


def _huge_values(case) -> list:
    """Absurd values for a slot: ±1e308 for a float, ±10**18 for a count or index. A seed of 10**18 is a
    valid seed (any integer >= 0), so a seed gets the float 1e308 (not an integer) and -10**18."""
    base, path = case
    if path[-1] == "seed":
        return [1e308, -(10**18)]
    if isinstance(get(BASES[base], path), int):
        return [10**18, -(10**18)]
    return [1e308, -1e308]


def _huge_cases() -> list:
    out = []
    for case in NUMERIC:
        for value in _huge_values(case):
            out.append(pytest.param(case, value, id=f"{_case_id(case)}={value:g}"))
    return out


@pytest.mark.parametrize(("case", "value"), _huge_cases())
def test_huge_numbers_at_every_numeric_slot(work, case, value):
    """±1e308 (±10**18 for counts and indices) is absurd in every slot of the sections (control periods,
    gains, weights, thresholds, times, positions, angles, std devs, seeds): refused at its key, or at its
    entry where the value contradicts a sibling (a uniform ``low`` above ``high``)."""
    base, path = case
    key = dotted(path[:-1] if path[-1] in ("low", "high") else path)
    _refused(work, base, replaced(BASES[base], path, value), key, _area(path))


# --- contradictions and references (each invalid by the reference, refused at the key named) ----------------


def _c(doc):
    return doc["controller"]


def _w(doc):
    return doc["controller"]["allocation"]["weights"]


_W = "controller.allocation.weights"


CONTROLLER_CASES = [
    ("lqr", lambda d: _c(d).update(reference="v9"), "controller.reference"),
    ("mpc", lambda d: _c(d).update(reference="bracket"), "controller.reference"),
    ("mpc", lambda d: _c(d).update(waypoints=[{"position": [0.0, 0.0, 1.0]}]), "controller"),
    ("lqr", lambda d: _c(d).update(waypoints=[]), "controller.waypoints"),
    ("lqr", lambda d: _c(d).update(mpc={"horizon": 5}), "controller.mpc"),
    ("lqr", lambda d: _c(d).update(period=0.001), "controller.period"),
    ("lqr", lambda d: _c(d).update(period=0.0), "controller.period"),
    ("lqr", lambda d: _c(d).update(period=-0.05), "controller.period"),
    ("lqr", lambda d: d.update(inputs={"v1": {"pwm": [1500.0] * 6}}), "inputs.v1.pwm"),
    ("lqr", lambda d: _w(d).update(v9=[1.0] * 6), f"{_W}.v9"),
    ("lqr", lambda d: _w(d).update(v2=[1.0] * 5), f"{_W}.v2"),
    ("lqr", lambda d: _w(d).update(v2=[1.0] * 7), f"{_W}.v2"),
    ("mpc", lambda d: _c(d)["allocation"].update(weights={"bracket": [1.0]}), f"{_W}.bracket"),
    ("lqr", lambda d: _w(d)["v2"].__setitem__(0, 0.0), f"{_W}.v2[0]"),
    ("lqr", lambda d: _w(d)["v2"].__setitem__(3, -1.0), f"{_W}.v2[3]"),
    ("lqr", lambda d: _c(d)["allocation"].update(rate_limit=0.0), "controller.allocation.rate_limit"),
    ("lqr", lambda d: _c(d)["allocation"].update(method="lsq"), "controller.allocation.method"),
    ("lqr", lambda d: _c(d)["gains"].update(effort=1.5), "controller.gains.effort"),
    ("lqr", lambda d: _c(d)["gains"].update(effort=0.0), "controller.gains.effort"),
    ("lqr", lambda d: _c(d)["gains"].update(position=0.0), "controller.gains.position"),
    ("lqr", lambda d: _c(d)["gains"].update(attitude_deg=-1.0), "controller.gains.attitude_deg"),
    ("lqr", lambda d: _c(d).update(gains="manual"), "controller.gains"),
    ("mpc", lambda d: _c(d)["mpc"].update(horizon=0), "controller.mpc.horizon"),
    ("mpc", lambda d: _c(d)["mpc"].update(horizon=201), "controller.mpc.horizon"),
    ("mpc", lambda d: _c(d)["mpc"].update(horizon=10.0), "controller.mpc.horizon"),
    ("lqr", lambda d: _c(d)["waypoints"][1].update(hold=-1.0), "controller.waypoints[1].hold"),
    ("lqr", lambda d: _c(d)["waypoints"][0].update(position=[0.0, 0.0]), "controller.waypoints[0].position"),
    ("mpc", lambda d: _c(d)["setpoint"].update(position=[0.0] * 4), "controller.setpoint.position"),
    ("lqr", lambda d: _c(d).update(speed=0.0), "controller.speed"),
    ("lqr", lambda d: _c(d).update(speed=-0.2), "controller.speed"),
    ("lqr", lambda d: _c(d).update(yaw_rate_deg=0.0), "controller.yaw_rate_deg"),
    ("lqr", lambda d: _c(d)["detection"].update(explained=0.0), "controller.detection.explained"),
    ("lqr", lambda d: _c(d)["detection"].update(explained=1.5), "controller.detection.explained"),
    ("lqr", lambda d: _c(d)["detection"].update(threshold=0.0), "controller.detection.threshold"),
    ("lqr", lambda d: _c(d)["detection"].update(confirm=-0.1), "controller.detection.confirm"),
    ("lqr", lambda d: _c(d)["detection"].update(filter_time=-0.1), "controller.detection.filter_time"),
    ("lqr", lambda d: _c(d).update(blend_time=0.0), "controller.blend_time"),
    ("lqr", lambda d: _c(d).update(type="pid"), "controller.type"),
    ("lqr", lambda d: _c(d).update(yaw_deg=5.0), "controller.yaw_deg"),
    ("lqr", lambda d: _c(d)["detection"].update(enabled="yes"), "controller.detection.enabled"),
    ("lqr", lambda d: _c(d).update(period="0.05"), "controller.period"),
    ("lqr", lambda d: _c(d).update(type="LQR"), "controller.type"),
]  # fmt: skip
"""From the ``controller`` table: an unknown or thruster-less ``reference``, setpoint and waypoints together,
an empty path, ``mpc`` without ``type: mpc``, a period shorter than ``dt`` or not positive, PWM inputs under a
controller, weights for an unknown or thruster-less module or of the wrong count or not positive, an effort
outside (0, 1], non-positive scales, a horizon outside 1..200 or not an integer, a negative hold, positions
not of length 3, a share outside (0, 1], negative times, unknown names, a top-level ``yaw_deg`` (it belongs to
a waypoint), YAML 1.2 strings where a bool or number goes (nothing is coerced), names with the wrong case."""


@pytest.mark.parametrize(("base", "edit", "key"), CONTROLLER_CASES, ids=[c[2] for c in CONTROLLER_CASES])
def test_controller_contradictions(work, base, edit, key):
    """Invalid references and settings in ``controller:`` are refused at their key."""
    doc = copy.deepcopy(BASES[base])
    edit(doc)
    _refused(work, base, doc, key, "controller section")


def _f(doc, i=0):
    return doc["faults"][i]


FAULT_CASES = [
    ("lqr", lambda d: _f(d).update(module="v9"), "faults[0].module"),
    ("lqr", lambda d: _f(d).update(thruster=0), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster=7), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster=-1), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster="t9"), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster="1"), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster=True), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(thruster=1.0), "faults[0].thruster"),
    ("mpc", lambda d: _f(d).update(module="bracket", thruster=1), "faults[0].thruster"),
    ("mpc", lambda d: _f(d).update(module="bracket", thruster="t1"), "faults[0].thruster"),
    ("lqr", lambda d: _f(d).update(at=5.01), "faults[0].at"),
    ("mpc", lambda d: _f(d).update(at=2.5), "faults[0].at"),
    ("lqr", lambda d: _f(d).update(at=-0.1), "faults[0].at"),
    ("lqr", lambda d: _f(d).update(value=1500.0), "faults[0].value"),
    ("lqr", lambda d: _f(d, 2).update(value=1.0), "faults[2].value"),
    ("lqr", lambda d: _f(d, 2).update(value=-0.1), "faults[2].value"),
    ("lqr", lambda d: _f(d, 1).update(value=999.0), "faults[1].value"),
    ("lqr", lambda d: _f(d, 1).update(value=2001.0), "faults[1].value"),
    ("lqr", lambda d: _f(d, 1).update(kind="broken"), "faults[1].kind"),
    ("lqr", lambda d: d.pop("controller"), "faults"),
    ("mpc", lambda d: d.update(controller=None), "faults"),
    ("lqr", lambda d: d.update(faults={"at": 1.0}), "faults"),
    ("lqr", lambda d: d["faults"].append(3.5), "faults[3]"),
    ("lqr", lambda d: d["faults"].append([2.0, "v1", 1, "dead"]), "faults[3]"),
]
"""From the ``faults[i]`` table: an unknown module, a thruster index outside 1..6 or not an integer, a
thruster name the preset lacks, a thruster of the bracket (it has none), an onset after
``simulation.duration`` or negative, a value for a dead thruster, a thrust factor outside [0, 1), a stuck PWM
outside [1000, 2000] us, an unknown kind, faults without a controller, ``faults`` not a list, an entry not a
mapping."""


@pytest.mark.parametrize(
    ("base", "edit", "key"), FAULT_CASES, ids=[f"{c[2]}-{i}" for i, c in enumerate(FAULT_CASES)]
)
def test_fault_contradictions(work, base, edit, key):
    """Faults on modules or thrusters that do not exist, after the run, or with values outside their range are
    refused at their key."""
    doc = copy.deepcopy(BASES[base])
    edit(doc)
    _refused(work, base, doc, key, "faults section")


def _u(doc):
    return doc["uncertainties"]


def _p(doc, i=0):
    return doc["uncertainties"]["parameters"][i]


_P = "uncertainties.parameters"
UNCERTAINTY_CASES = [
    (lambda d: _p(d).update(key="mass_x"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="friction[0]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="inertia[3]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="linear_damping[6]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="linear_damping[-1]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="linear_damping"), f"{_P}[0].key"),
    (lambda d: _p(d, 1).update(key="mass[0]"), f"{_P}[1].key"),
    (lambda d: _p(d).update(key="initial.euler_deg[3]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="initial.mass"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="input.wrench[6]"), f"{_P}[0].key"),
    (lambda d: _p(d).update(key="input.pwm[1]", modules=["D"]), f"{_P}[0].key"),
    (lambda d: _p(d).update(key=""), f"{_P}[0].key"),
    (lambda d: _p(d).update(modules=["Z"]), f"{_P}[0].modules[0]"),
    (lambda d: _p(d).update(modules=[]), f"{_P}[0].modules"),
    (lambda d: _p(d, 1).update(modules=["A", "A"]), f"{_P}[1].modules[1]"),
    (lambda d: _p(d, 3).update(key="initial.position[0]", modules=["A"]), f"{_P}[3].modules[0]"),
    (lambda d: _p(d, 3).update(modules=["B"]), f"{_P}[3].modules[0]"),
    (lambda d: _p(d, 6).update(relative=True), f"{_P}[6].relative"),
    (lambda d: _p(d, 6).update(modules=["A"]), f"{_P}[6].key"),
    (lambda d: _p(d, 6).update(modules=["D", "A"]), f"{_P}[6].key"),
    (lambda d: d["inputs"].pop("D"), f"{_P}[6].key"),
    (lambda d: d["inputs"]["D"].update(pwm={"table": [[0.0, 1550.0]]}), f"{_P}[6].key"),
    (lambda d: _p(d, 2).update(modules=["A"]), f"{_P}[2].key"),
    (lambda d: _p(d, 1).update(key="quadratic_damping[0]"), f"{_P}[1]"),
    (lambda d: _p(d, 4).update(relative=True), f"{_P}[4].relative"),
    (lambda d: _p(d, 1).update(low=-1.0), f"{_P}[1].low"),
    (lambda d: _p(d, 1).update(std=0.0), f"{_P}[1].std"),
    (lambda d: _p(d, 1).update(std=-0.05), f"{_P}[1].std"),
    (lambda d: _p(d).update(mean=0.0), f"{_P}[0].mean"),
    (lambda d: _p(d).update(std=1.0), f"{_P}[0].std"),
    (lambda d: _p(d).update(low=5.0, high=-5.0), f"{_P}[0]"),
    (lambda d: _p(d).update(low=1.0, high=1.0), f"{_P}[0]"),
    (lambda d: _p(d).update(distribution="lognormal"), f"{_P}[0].distribution"),
    (lambda d: _p(d).update(relative="false"), f"{_P}[0].relative"),
    (lambda d: _u(d).update(seed=-1), "uncertainties.seed"),
    (lambda d: _u(d).update(seed=1.5), "uncertainties.seed"),
    (lambda d: _u(d).update(seed=2.0), "uncertainties.seed"),
    (lambda d: _u(d).update(seed=True), "uncertainties.seed"),
    (lambda d: _u(d).update(seed="42"), "uncertainties.seed"),
    (lambda d: _u(d).update(parameters=[]), "uncertainties.parameters"),
    (lambda d: _u(d)["parameters"].append(dict(_p(d), low=-1.0, high=1.0)), f"{_P}[7].key"),
    (lambda d: _u(d)["parameters"].append(dict(_p(d, 1), modules=["B"])), f"{_P}[7].key"),
    (lambda d: _u(d).update(bands=["A.x", "Z.x"]), "uncertainties.bands[1]"),
    (lambda d: _u(d).update(bands=["A.x", "A.x"]), "uncertainties.bands[1]"),
    (lambda d: _u(d).update(bands=["A.pwm1"]), "uncertainties.bands[0]"),
    (lambda d: _u(d).update(bands=["t"]), "uncertainties.bands[0]"),
    (lambda d: _u(d).update(metrics=["median.A.x"]), "uncertainties.metrics[0]"),
    (lambda d: _u(d).update(metrics=["final"]), "uncertainties.metrics[0]"),
    (lambda d: _u(d).update(metrics=["final.A.q9"]), "uncertainties.metrics[0]"),
    (lambda d: _u(d).update(metrics=["final.A.x", "final.A.x"]), "uncertainties.metrics[1]"),
    (lambda d: d.pop("uncertainties"), "uncertainties"),
    (lambda d: d.update(uncertainties=None), "uncertainties"),
    (lambda d: d.update(uncertainties=[1, 2]), "uncertainties"),
    # closed-loop sweeps validate their controller and faults on the nominal scenario, before any sample:
    (lambda d: d.update(controller={"type": "lqr", "reference": "Z"}), "controller.reference"),
    (lambda d: d.update(faults=copy.deepcopy(MPC["faults"])), "faults"),
    (lambda d: d.update(controller={"type": "lqr"}), "inputs.D.pwm"),
]  # fmt: skip
"""From the ``uncertainties`` table and the docstring of ``murkit.sweep.uncertainty``: keys outside the list
of preset / initial / input keys, an index out of range or negative, a vector key without index or a scalar
with one, an unknown, missing or twice-listed module, the initial position or attitude of a welded module, a
relative or thruster-less or non-constant PWM uncertainty, ``volume`` of a neutrally buoyant module, a
relative uncertainty of a nominal 0 (A's quadratic damping), the other distribution's keys, std <= 0, low >=
high, an unknown distribution, a seed that is not an integer >= 0, no parameters, a value made uncertain
twice, unknown or repeated signals and metrics, a sweep without uncertainties, and closed-loop sections that
are invalid for the nominal scenario (a controller naming an unknown module, faults without a controller, a
controller over PWM inputs)."""


@pytest.mark.parametrize(
    ("edit", "key"), UNCERTAINTY_CASES, ids=[f"{c[1]}-{i}" for i, c in enumerate(UNCERTAINTY_CASES)]
)
def test_uncertainty_contradictions(work, edit, key):
    """Uncertainties on unknown keys or modules, contradictory distributions and unknown signals are refused
    at their key when the sweep is planned."""
    doc = copy.deepcopy(SWEEP)
    edit(doc)
    _refused(work, "sweep", doc, key, "uncertainties section")


# --- text-level attacks inside the sections -----------------------------------------------------------------


@SETTINGS
@given(depth=st.integers(MAX_DEPTH + 1, 3000), case=st.sampled_from(ALL_PATHS))
def test_deep_nesting_inside_a_section(work, depth, case):
    """Nesting past the limit inside a section is refused without a RecursionError."""
    base, path = case
    p = _write_doc(work, replaced(BASES[base], path, Raw("[" * depth + "]" * depth)))
    expect_refusal(_area(path), lambda: _load(base, p), file=p)


@pytest.mark.parametrize("base", ["lqr", "sweep"])
def test_alias_inside_a_section(work, base):
    """YAML aliases are refused (reference: anchors and aliases are not part of the format)."""
    section = SECTIONS[base][0]
    doc = copy.deepcopy(BASES[base])
    text = emit_document(doc).replace(f"{section}: {{", f"{section}: &s {{", 1) + "zz_copy: *s\n"
    p = write(work, "alias.yaml", text)
    expect_refusal(AREAS[section], lambda: _load(base, p), file=p)


# --- the commands: exit status 2, nothing written, no cluster started ---------------------------------------


@pytest.fixture
def no_cluster(monkeypatch):
    """``murkit sweep`` must refuse bad input before it starts a Dask cluster: starting one fails the test."""
    import murkit.sweep.runner

    def refuse(*args, **kwargs):
        raise AssertionError("murkit sweep started a Dask cluster for a file it should have refused")

    monkeypatch.setattr(murkit.sweep.runner, "sweep_client", refuse)


SIMULATE_CLI = [
    pytest.param(("controller", "period"), Raw(".nan"), "controller.period", id="period-nan"),
    pytest.param(("controller", "waypoints", 0, "position", 2), Raw("1e400"),
                 "controller.waypoints[0].position[2]", id="waypoint-overflow"),
    pytest.param(("faults", 0, "module"), "v9", "faults[0].module", id="fault-unknown-module"),
    pytest.param(("faults", 2, "thruster"), 7, "faults[2].thruster", id="fault-thruster-7"),
    pytest.param(("faults", 1, "at"), 99.0, "faults[1].at", id="fault-after-run"),
    pytest.param(("controller", "gains", "zz"), 1.0, "controller.gains.zz", id="unknown-gain"),
    pytest.param(("controller", "period"), 1e308, "controller.period", id="period-1e308"),
]  # fmt: skip


@pytest.mark.parametrize(("path", "value", "key"), SIMULATE_CLI)
def test_cli_simulate_exit_status_2(work, tmp_path, path, value, key):
    """``murkit simulate FILE --out DIR`` returns 2 naming the file and key, and creates no result folder."""
    out = tmp_path / "sim-out"
    p = write_doc(work, replaced(LQR, path, value), "cli-sim.yaml")
    expect_main_refusal(
        "simulate CLI", ["simulate", str(p), "--out", str(out)], file=str(p), key=key, out=out
    )


_P1 = (*_PAR, 1)
SWEEP_CLI = [
    pytest.param(("uncertainties", "bands", 1), "Z.y", "uncertainties.bands[1]", id="unknown-band"),
    pytest.param((*_PAR, 0, "low"), 9.0, f"{_P}[0]", id="low-above-high"),
    pytest.param((*_P1, "std"), -0.05, f"{_P}[1].std", id="negative-std"),
    pytest.param((*_P1, "modules", 1), "Z", f"{_P}[1].modules[1]", id="unknown-module"),
    pytest.param((*_P1, "std"), Raw(".inf"), f"{_P}[1].std", id="std-inf"),
    pytest.param(("controller",), {"type": "lqr"}, "inputs.D.pwm", id="controller-over-pwm-inputs"),
    pytest.param(
        (*_P1, "std"),
        1e308,
        f"{_P}[1].std",
        id="std-1e308",
    ),
]


@pytest.mark.parametrize(("path", "value", "key"), SWEEP_CLI)
def test_cli_sweep_refuses_before_the_cluster(work, tmp_path, no_cluster, path, value, key):
    """``murkit sweep FILE --samples 2 --out DIR`` returns 2 naming the file and key, before any Dask cluster
    starts (the fixture fails the test if one does) and without creating the result folder."""
    out = tmp_path / "sweep-out"
    p = write_doc(work, replaced(SWEEP, path, value), "cli-sweep.yaml")
    args = ["sweep", str(p), "--samples", "2", "--out", str(out)]
    expect_main_refusal("sweep CLI", args, file=str(p), key=key, out=out)
