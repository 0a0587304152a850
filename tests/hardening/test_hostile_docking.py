"""Hostile docking scenario files (``murkit dock``): every malformed or adversarial file is refused with a
:class:`~murkit.errors.MurkitInputError` naming the file and the key (spec 00: exit status 2, no traceback).

Reference: the docking scenario format (``murkit.scenario.docking`` module docstring, ``examples/docking-p7.yaml``,
spec 05 / Table P7). The mutations start from the shipped example (checked to load) and have outcomes known
independently of the loader: the bounds are those of :mod:`murkit.formats.limits`, and 1e308 or 10**18 is beyond
every one of them.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
from hostile import (
    BILLION_LAUGHS,
    CLI_SETTINGS,
    EXAMPLES,
    NON_FINITE_TEXTS,
    SETTINGS,
    WRONG_VALUES,
    Raw,
    deleted,
    document_paths,
    dotted,
    expect_main_refusal,
    expect_refusal,
    get,
    refuse_doc,
    refuse_file,
    replaced,
    with_duplicate_key,
    with_unknown_key,
    with_wrong_value,
    work_folder,
    write,
    write_doc,
    wrong_kinds,
)
from hypothesis import given
from hypothesis import strategies as st

from murkit.formats.yaml_io import MAX_DEPTH, load_yaml
from murkit.scenario.docking import docking_scenario_from_dict, load_docking_scenario

AREA = "dock scenario"

BASE = load_yaml(EXAMPLES / "docking-p7.yaml")
"""The shipped Table P7 scenario: two vehicles with cameras, an object, a link, capture, controller tuning."""

NONE_OK = {("description",)}
"""Slots whose default is ``null``."""

ALL_PATHS, MAPPINGS, NUMERIC = document_paths(BASE)

HUGE_SLOTS = {
    ("vehicles", "v1", "model", "M_diag", 0), ("vehicles", "v1", "model", "D_diag", 0),
    ("vehicles", "v1", "model", "u_max", 0), ("vehicles", "v1", "initial", "position", 0),
    ("vehicles", "v1", "initial", "yaw"), ("vehicles", "v1", "initial", "velocity", 0),
    ("vehicles", "v1", "cameras", "front", "mounting_angle_deg"), ("vehicles", "v1", "distance_limits", 0, "d_max"),
    ("vehicles", "v1", "size", 0), ("objects", "O_A", 0), ("controller", "dt"), ("controller", "horizon"),
    ("controller", "rounds"), ("controller", "kappa"), ("controller", "gamma"), ("controller", "weights", "P", 0),
    ("controller", "weights", "R", 0), ("controller", "weights", "W", 0), ("controller", "solver", "max_iter"), ("capture", 0, "position_tol"),
    ("capture", 0, "speed_tol"), ("capture", 0, "heading_tol_deg"), ("simulation", "samples"), ("simulation", "plant_substeps"),
}  # fmt: skip
"""One numeric slot of every kind (key name), each checked explicitly for 1e308 (or 10**18 for counts) below; the
property test draws from all numeric slots."""

work = work_folder("hostile-docking")


def _refused(work: Path, doc, key: str | None = None, *, exact: bool = False):
    return refuse_doc(AREA, load_docking_scenario, work, doc, key=key, exact=exact, name="d.yaml")


def test_base_document_is_valid(work):
    """The shipped example, rewritten by the test's YAML writer, loads."""
    sc = load_docking_scenario(write_doc(work, BASE))
    assert [v.name for v in sc.vehicles] == ["v1", "v2"]


@SETTINGS
@given(path=st.sampled_from(ALL_PATHS), data=st.data())
def test_wrong_type_anywhere(work, path, data):
    """A value of another type at any key is refused, naming that key (or the entry that holds it)."""
    also = ("dict",) if path[-1] == "options" else ()  # solver options: any mapping of numbers and strings
    kind = data.draw(st.sampled_from(wrong_kinds(get(BASE, path), null_ok=path in NONE_OK, also=also)))
    _refused(work, with_wrong_value(BASE, path, kind), dotted(path))


REQUIRED = [
    ("murkit",), ("name",), ("vehicles",), ("controller",), ("simulation",),
    ("vehicles", "v1", "model"), ("vehicles", "v1", "initial"), ("vehicles", "v1", "model", "M_diag"),
    ("vehicles", "v1", "initial", "position"), ("vehicles", "v1", "initial", "yaw"),
    ("vehicles", "v1", "cameras", "front", "target"), ("vehicles", "v1", "cameras", "front", "half_angle_deg"),
    ("vehicles", "v1", "distance_limits", 0, "d_max"), ("controller", "dt"), ("controller", "horizon"),
    ("controller", "weights"), ("controller", "weights", "R"), ("capture", 0, "between"),
    ("simulation", "samples"),
]  # fmt: skip


@SETTINGS
@given(path=st.sampled_from(REQUIRED))
def test_missing_required_key(work, path):
    """Removing a required key is refused, naming it (or the entry that lacks it)."""
    _refused(work, deleted(BASE, path), dotted(path))


@SETTINGS
@given(
    path=st.sampled_from([m for m in MAPPINGS if m[-1:] != ("options",)]),
    name=st.from_regex(r"\Azz[a-z0-9_]{0,10}\Z"),
    value=st.sampled_from(list(WRONG_VALUES.values())),
)
def test_unknown_key_at_every_level(work, path, name, value):
    """An unknown key at any level is refused naming it (in ``vehicles``/``objects``/``cameras`` it is a new
    entry whose value is wrong, also refused there)."""
    _refused(work, with_unknown_key(BASE, path, name, value), dotted((*path, name)))


@SETTINGS
@given(path=st.sampled_from(MAPPINGS), data=st.data())
def test_duplicate_key_is_an_error_naming_it(work, path, data):
    """A key given twice (a vehicle defined twice, a weight given twice) is refused naming that key."""
    node = get(BASE, path)
    key = data.draw(st.sampled_from(sorted(node, key=str)))
    _refused(work, with_duplicate_key(BASE, path, key, node[key]), dotted((*path, key)), exact=True)


@SETTINGS
@given(path=st.sampled_from(NUMERIC), text=st.sampled_from(NON_FINITE_TEXTS))
def test_non_finite_numbers_in_the_file(work, path, text):
    """NaN, infinities and overflowing numbers in the file are refused at their key."""
    _refused(work, replaced(BASE, path, Raw(text)), dotted(path), exact=True)


@SETTINGS
@given(path=st.sampled_from(NUMERIC), value=st.sampled_from([1e308, -1e308, 1e300]))
def test_huge_numbers_anywhere(work, path, value):
    """Absurd magnitudes are refused at their key, wherever they are (every number has a bound)."""
    _refused(work, replaced(BASE, path, value), dotted(path))


@pytest.mark.parametrize("path", sorted(HUGE_SLOTS, key=str), ids=dotted)
def test_huge_numbers_every_kind_of_slot(work, path):
    """1e308 (10**18 for counts) is refused at its key in every kind of slot: the run would overflow or never end."""
    value = 10**18 if isinstance(get(BASE, path), int) else 1e308
    _refused(work, replaced(BASE, path, value), dotted(path))


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["links"].append(["v1", "v9"]), "links[1]"),
        (lambda d: d["links"].append(["v2", "v2"]), "links[1]"),
        (lambda d: d["links"].append(["v2", "v1"]), "links[1]"),
        (lambda d: d["vehicles"]["v1"]["cameras"]["front"].update(target="nowhere"), "vehicles.v1.cameras.front.target"),
        (lambda d: d["vehicles"]["v1"]["cameras"]["front"].update(target="v1"), "vehicles.v1.cameras.front.target"),
        (lambda d: d["vehicles"]["v1"]["distance_limits"][0].update(object="v2"), "vehicles.v1.distance_limits[0].object"),
        (lambda d: d["capture"][0].update(between=["v1", "v7"]), "capture[0].between[1]"),
        (lambda d: d["capture"][0].update(between=["v1", "v1"]), "capture[0].between"),
        (lambda d: d["objects"].update(v2=[0.0, 0.0]), "objects.v2"),
        (lambda d: d.__setitem__("links", []), "vehicles.v1.cameras.port.target"),
        (lambda d: d["controller"].update(cone_margin_deg=30.0), "controller.cone_margin_deg"),
        (lambda d: d["vehicles"]["v1"]["initial"].update(yaw_deg=10.0), "vehicles.v1.initial"),
        (lambda d: d["vehicles"]["v1"]["model"].update(M_diag=[0.0, 10.0, 1.0]), "vehicles.v1.model"),
        (lambda d: d.update(murkit=2), "murkit"),
        (lambda d: d.update(murkit=True), "murkit"),
        (lambda d: d.update(name="bad/name"), "name"),
        (lambda d: d["vehicles"].update({"bad name": d["vehicles"]["v2"]}), "vehicles"),
    ],
    ids=["unknown-link", "self-link", "link-twice", "unknown-target", "own-target", "limit-to-vehicle",
         "capture-unknown", "capture-self", "object-is-vehicle", "cone-not-linked", "margin", "yaw-twice",
         "zero-mass", "version-2", "version-true", "name-slash", "vehicle-name"],
)  # fmt: skip
def test_inconsistent_references(work, edit, key):
    """References to missing vehicles/objects and contradictory settings are refused at their key."""
    doc = copy.deepcopy(BASE)
    edit(doc)
    _refused(work, doc, key)


def test_capture_pair_given_twice(work):
    """Two capture rules for the same pair contradict each other: refused at the second."""
    doc = copy.deepcopy(BASE)
    doc["capture"].append({"between": ["v2", "v1"], "position_tol": 1.0})
    _refused(work, doc, "capture[1]")


def test_float_version(work):
    """The format version is the integer 1."""
    _refused(work, replaced(BASE, ("murkit",), 1.0), "murkit")


@pytest.mark.parametrize("options", [{"no_such_option": 3}, {"print_level": "banana"}, {"tol": -1.0}])
def test_solver_options_are_validated(work, options):
    """Unknown or ill-typed IPOPT options are bad input: refused at their key before the run."""
    doc = copy.deepcopy(BASE)
    doc["controller"]["solver"].update(name="ipopt", max_iter=200)  # the configuration it was written for
    doc["controller"]["solver"]["options"] = options
    _refused(work, doc, "controller.solver.options")


# --- NaN and infinities that bypass the file: --set overrides and the dict API --------------------------------

NAN_REFUSED = [
    (("vehicles", "v1", "model", "M_diag", 0), math.nan), (("vehicles", "v1", "distance_limits", 0, "d_max"), math.nan),
    (("capture", 0, "position_tol"), math.nan), (("vehicles", "v1", "cameras", "front", "half_angle_deg"), math.inf),
    (("controller", "kappa"), math.nan), (("controller", "weights", "R", 1), math.inf),
    (("vehicles", "v1", "size", 2), -math.inf),
    (("vehicles", "v1", "initial", "yaw"), math.nan), (("vehicles", "v1", "initial", "position", 0), math.inf),
    (("vehicles", "v2", "initial", "velocity", 2), math.nan), (("objects", "O_A", 1), math.nan),
    (("vehicles", "v1", "dock_point"), [math.nan, 0.0]),
    (("vehicles", "v1", "cameras", "front", "mounting_angle_deg"), math.nan),
    (("vehicles", "v2", "cameras", "starboard", "mounting_angle_deg"), -math.inf),
    (("vehicles", "v1", "distance_limits", 0, "d_max"), math.inf), (("controller", "dt"), math.inf),
    (("controller", "kappa"), math.inf), (("controller", "gamma"), math.inf), (("capture", 0, "position_tol"), math.inf),
    (("capture", 0, "heading_tol_deg"), math.inf), (("capture", 0, "speed_tol"), math.inf),
]  # fmt: skip
"""NaN and infinities in every kind of slot (poses, velocities, objects, angles, limits, tuning, tolerances)."""
SET_NON_FINITE = ["vehicles.v1.cameras.front.mounting_angle_deg=.nan", "controller.dt=.inf", "controller.kappa=.inf",
                  "controller.gamma=.inf", "vehicles.v1.initial.position=[0, .nan]", "controller.rounds=1e400"]  # fmt: skip


def _ids(case):
    return dotted(case[0]) if isinstance(case, tuple) and isinstance(case[0], tuple) else str(case)


@pytest.mark.parametrize(("path", "value"), NAN_REFUSED, ids=[_ids(c) for c in NAN_REFUSED])
def test_nan_through_the_dict_api(path, value):
    """NaN/Inf given without the YAML layer (the dict API the demo uses) is refused at its key."""
    doc = replaced(BASE, path, value)
    expect_refusal(
        AREA, lambda: docking_scenario_from_dict(doc, file="d.yaml"), file="d.yaml", key=dotted(path)
    )


@pytest.mark.parametrize("override", SET_NON_FINITE)
def test_nan_through_set_overrides(work, override):
    """``murkit dock --set KEY=.nan`` (or an infinity, or an overflowing number) is refused at KEY, naming the file."""
    p = write_doc(work, BASE, "d.yaml")
    key = override.split("=")[0]
    expect_refusal(AREA, lambda: load_docking_scenario(p, [override]), file=p, key=key)


@pytest.mark.parametrize(
    "override",
    ["controller.rounds", "=5", "controller..=1", "controller.rounds=[1, &a 2]", "controller.rounds=*a",
     "name.sub=1", "controller.rounds={a: [}"],
)  # fmt: skip
def test_malformed_set_overrides(work, override):
    """Malformed ``--set`` items are refused (the file is named where the override applies to it)."""
    p = write_doc(work, BASE, "d.yaml")
    expect_refusal(AREA, lambda: load_docking_scenario(p, [override]), file=None, other_files=(str(p), None))


# --- text-level attacks (same reader as the morphology files) -----------------------------------------------


@SETTINGS
@given(blob=st.binary(min_size=1, max_size=2000))
def test_binary_garbage(work, blob):
    """Random bytes never load."""
    refuse_file(AREA, load_docking_scenario, write(work, "garbage.yaml", blob))


@SETTINGS
@given(depth=st.integers(MAX_DEPTH + 1, 3000), path=st.sampled_from(ALL_PATHS))
def test_deep_nesting(work, depth, path):
    """Nesting past the limit anywhere is refused without a RecursionError."""
    _refused(work, replaced(BASE, path, Raw("[" * depth + "]" * depth)))


def test_billion_laughs(work):
    """Aliases are refused before expansion."""
    refuse_file(AREA, load_docking_scenario, write(work, "laughs.yaml", BILLION_LAUGHS))


@CLI_SETTINGS
@given(path=st.sampled_from(NUMERIC), text=st.sampled_from([".nan", "1e400"]))
def test_cli_dock_exit_status_2(work, path, text):
    """``murkit dock`` returns 2 with a message naming the file and the key (main() in this process)."""
    p, out = write_doc(work, replaced(BASE, path, Raw(text)), "cli.yaml"), work / "out"
    expect_main_refusal(
        "dock CLI", ["dock", str(p), "--out", str(out)], file=str(p), key=dotted(path), out=out
    )
