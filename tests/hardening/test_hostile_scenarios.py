"""Hostile morphology scenario files (``murkit simulate``): every malformed or adversarial file is refused with a
:class:`~murkit.errors.MurkitInputError` naming the file and the key (spec 00: exit status 2, no traceback).

Reference: the scenario format of spec 00 and the loader's documented rules. Each property test starts from
one valid document (checked to load, so a refusal is caused by the mutation) and applies one mutation whose
expected outcome is known independently of the loader: a value of a type the slot cannot hold, a required key
removed, an unknown or duplicated key added, a non-finite or absurdly large number, a reference to a module
that does not exist, an event sequence that an independent replay finds contradictory.
"""

from __future__ import annotations

import copy
import math
import os
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hostile import (
    BILLION_LAUGHS,
    SETTINGS,
    WRONG_VALUES,
    Raw,
    deleted,
    document_paths,
    dotted,
    emit_block,
    emit_document,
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
from hypothesis import given, settings
from hypothesis import strategies as st

from murkit.formats.yaml_io import MAX_DEPTH, MAX_FILE_BYTES, MAX_SCALAR_CHARS
from murkit.params.preset import read_yaml
from murkit.scenario.morphology import MODULE_NAME, load_scenario, scenario_from_dict

AREA = "simulate scenario"

_TEST_MODULE = read_yaml(
    resources.files("murkit.params").joinpath("presets/test-module.yaml").read_text(encoding="utf-8")
)
_TEST_MODULE.pop("murkit")

BASE: dict = {
    "murkit": 1,
    "name": "hostile",
    "environment": {"g": 9.81, "rho": 1000.0, "current": [0.0, 0.0, 0.0]},
    "modules": {
        "A": {"preset": "test-module", "overrides": {"mass": 21.0}, "position": [0.0, 0.0, 0.0],
              "velocity": [0.0] * 6},
        "B": {"preset": "test-module", "position": [0.0, 1.0, 0.0], "euler_deg": [90.0, 0.0, 0.0]},
        "C": {"params": _TEST_MODULE, "position": [5.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]},
        "D": {"preset": "sphere-thruster", "position": [0.0, 0.0, 5.0]},
    },
    "connections": [{"between": ["A", "B"], "point_A": [0.0, 0.5, 0.0], "point_B": [0.0, 0.0, 0.5]}],
    "events": [
        {"at": 0.05, "disconnect": ["A", "B"]},
        {"at": 0.08, "connect": ["A", "C"], "point": [2.5, 0.0, 0.0]},
    ],
    "inputs": {
        "A": {"wrench": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]},
        "D": {"pwm": {"table": [[0.0, 1500.0], [0.05, 1600.0]], "interpolation": "linear"}},
    },
    "simulation": {"duration": 0.1, "dt": 0.01, "integrator": "rk4", "rtol": 1e-9, "atol": 1e-11,
                   "drift": "projection", "baumgarte": [5.0, 5.0], "output_every": 1, "project_every": 1,
                   "backend": "numpy"},
}  # fmt: skip
"""A valid scenario touching every section: presets with overrides, inline params, a thruster module with a
PWM table, a connection, a disconnect and a connect event, Euler and quaternion attitudes."""

NONE_OK = {("modules", m, k) for m in "ABCD" for k in ("quaternion", "euler_deg", "overrides")} | {
    ("inputs", "A", "wrench"),
    ("inputs", "D", "pwm"),
    ("events", 1, "point"),
}
"""Slots whose schema default is ``null``: writing ``null`` there is valid, not a wrong type."""

REQUIRED = [
    ("murkit",), ("name",), ("modules",), ("simulation",), ("simulation", "duration"),
    ("modules", "A", "preset"), ("modules", "C", "params"),
    ("connections", 0, "between"), ("connections", 0, "point_A"), ("connections", 0, "point_B"),
    ("events", 0, "at"), ("events", 0, "disconnect"), ("events", 1, "connect"),
    ("inputs", "D", "pwm", "table"),
    *[("modules", "C", "params", k) for k in ("name", "description", "configuration", "water", "sources", "mass",
                                              "inertia", "added_mass", "linear_damping", "quadratic_damping",
                                              "r_b", "buoyancy")],
    ("modules", "C", "params", "mass", "value"), ("modules", "C", "params", "mass", "status"),
    ("modules", "C", "params", "mass", "source"), ("modules", "C", "params", "inertia", "value"),
    ("modules", "C", "params", "buoyancy", "neutral"),
]  # fmt: skip
"""Keys without which the scenario format (spec 00) or the preset format (module docstring of
``murkit.params.preset``) has no meaning."""

ALL_PATHS, MAPPINGS, NUMERIC = document_paths(BASE)

work = work_folder("hostile-scenarios")
_write_doc = write_doc  # the name three tests below were written with (see _refused)


def _refused(work: Path, doc, key: str | None = None, *, exact: bool = False):
    """:func:`hostile.refuse_doc` with :func:`load_scenario`.

    Three property tests (event sequences, module and scenario names) count only the cases they draw that
    must be refused, so their counts depend on the examples; Hypothesis derives its derandomised examples
    from each test's source, so those three keep the source they were written with, and the table's counts
    stay comparable between runs."""
    return refuse_doc(AREA, load_scenario, work, doc, key=key, exact=exact)


def test_base_document_is_valid(work):
    """The starting document loads (flow and block style alike), so each refusal below is the mutation's."""
    sc = load_scenario(write_doc(work, BASE))
    assert [m.name for m in sc.morphology.modules] == ["A", "B", "C", "D"]
    sc2 = load_scenario(write(work, "block.yaml", emit_block(BASE)))
    np.testing.assert_array_equal(sc.X0, sc2.X0)


@SETTINGS
@given(path=st.sampled_from(ALL_PATHS), data=st.data())
def test_wrong_type_anywhere(work, path, data):
    """A value of another type at any key is refused, naming that key (or the entry that holds it)."""
    kind = data.draw(st.sampled_from(wrong_kinds(get(BASE, path), null_ok=path in NONE_OK)))
    _refused(work, with_wrong_value(BASE, path, kind), dotted(path))


@SETTINGS
@given(path=st.sampled_from(REQUIRED))
def test_missing_required_key(work, path):
    """Removing a required key is refused, naming it (or the entry that lacks it)."""
    _refused(work, deleted(BASE, path), dotted(path))


_unknown_names = st.text(
    alphabet=st.characters(
        codec="utf-8", exclude_categories=("Cs", "Cc", "Cf", "Co", "Cn", "Zl", "Zp", "Zs")
    ),
    max_size=12,
).map(lambda s: "zz" + s)


@SETTINGS
@given(
    path=st.sampled_from(MAPPINGS), name=_unknown_names, value=st.sampled_from(list(WRONG_VALUES.values()))
)
def test_unknown_key_at_every_level(work, path, name, value):
    """An unknown key at any level (top, section, module, inline preset, connection, event, input) is refused,
    naming it (in ``modules``/``inputs`` it names a module that does not exist, also refused)."""
    _refused(work, with_unknown_key(BASE, path, name, value), dotted((*path, name)))


@SETTINGS
@given(path=st.sampled_from(MAPPINGS), data=st.data())
def test_duplicate_key_is_an_error_naming_it(work, path, data):
    """A key given twice in one mapping (YAML requires unique keys) is refused naming that very key: a
    duplicated module name must not silently replace the first module."""
    node = get(BASE, path)
    key = data.draw(st.sampled_from(sorted(node, key=str)))
    second = data.draw(st.sampled_from([node[key], *WRONG_VALUES.values()]))
    _refused(work, with_duplicate_key(BASE, path, key, second), dotted((*path, key)), exact=True)


@SETTINGS
@given(
    path=st.sampled_from(NUMERIC),
    text=st.sampled_from(
        [".nan", ".NaN", ".inf", "-.inf", "+.Inf", "1e400", "-1e400", "1.8e308", "123456789e999"]
    ),
)
def test_non_finite_numbers(work, path, text):
    """NaN, infinities and numbers that overflow to infinity are refused at their key, wherever they stand."""
    _refused(work, replaced(BASE, path, Raw(text)), dotted(path), exact=True)


@SETTINGS
@given(
    path=st.sampled_from(NUMERIC),
    value=st.sampled_from([1e308, -1e308, 1.7976931348623157e308, 1e300, -1e200, 1e30, 2**62]),
)
def test_huge_numbers(work, path, value):
    """Finite but absurd magnitudes (1e30 .. 1.8e308) are refused at their key: none is a plausible value of
    any slot, and accepting one would let the run overflow to NaN (a numerical failure, not a bad-input exit)."""
    _refused(work, replaced(BASE, path, value), dotted(path))


_names = st.from_regex(r"\A[A-Za-z][A-Za-z0-9_]{0,8}\Z").filter(lambda n: n not in BASE["modules"])


@SETTINGS
@given(missing=_names, where=st.sampled_from(["connection", "connect", "disconnect", "input"]))
def test_references_to_missing_modules(work, missing, where):
    """Connections, events and inputs naming a module that is not in ``modules`` are refused at that key."""
    doc = copy.deepcopy(BASE)
    if where == "connection":
        doc["connections"][0]["between"] = ["A", missing]
        key = "connections[0]"
    elif where == "connect":
        doc["events"][1]["connect"] = [missing, "C"]
        key = "events[1].connect"
    elif where == "disconnect":
        doc["events"][0]["disconnect"] = ["A", missing]
        key = "events[0].disconnect"
    else:
        doc["inputs"][missing] = {"wrench": [0.0] * 6}
        key = f"inputs.{missing}"
    _refused(work, doc, key)


def test_removed_module_leaves_dangling_references(work):
    """Deleting module B (still named by the connection) is refused at the connection."""
    _refused(work, deleted(BASE, ("modules", "B")), "connections[0].between")


def test_duplicate_connection_and_unknown_port(work):
    """The same pair welded twice, and a port the preset does not have, are refused at their connection."""
    doc = copy.deepcopy(BASE)
    doc["connections"].append(copy.deepcopy(doc["connections"][0]))
    _refused(work, doc, "connections[1]")
    doc = copy.deepcopy(BASE)
    doc["connections"][0] = {"between": ["A", "B"], "ports": ["starboard", "port"]}
    _refused(work, doc, "connections[0].ports")


_pairs = st.sampled_from([("A", "B"), ("A", "C"), ("B", "C"), ("C", "D"), ("B", "D")])
_event = st.tuples(st.integers(0, 10).map(lambda k: k * 0.01), st.booleans(), _pairs)


def _replay(events) -> int | None:
    """Independent replay (spec 00 events): index of the first contradictory event in time order, or None.

    Contradictory: connecting a connected pair, disconnecting a free one, or a second event of one pair at the
    time of its previous one (issue 15 item 6: which applies first would be undefined).
    """
    connected = {frozenset(("A", "B"))}
    last: dict[frozenset[str], float] = {}
    for i, (t, connect, pair) in sorted(enumerate(events), key=lambda e: e[1][0]):
        p = frozenset(pair)
        if connect == (p in connected) or last.get(p) == t:
            return i
        last[p] = t
        (connected.add if connect else connected.discard)(p)
    return None


@settings(SETTINGS, max_examples=80)
@given(events=st.lists(_event, min_size=1, max_size=6))
def test_event_sequences_against_a_replay(work, events):
    """Random connect/disconnect sequences: contradictory ones (connect a connected pair, disconnect a free one,
    cycles of repeated connects) are refused at the first offending event; consistent ones load."""
    doc = copy.deepcopy(BASE)
    doc["events"] = [{"at": t, ("connect" if c else "disconnect"): list(pair)} for t, c, pair in events]
    p = _write_doc(work, doc)
    bad = _replay(events)
    if bad is None:
        sc = load_scenario(p)
        assert len(sc.events) == len(events)
    else:
        expect_refusal(AREA, lambda: load_scenario(p), file=p, key=f"events[{bad}]", exact=True)


@pytest.mark.parametrize(
    ("event", "key"),
    [
        ({"at": 0.2, "disconnect": ["A", "B"]}, "events[0].at"),
        ({"at": -0.01, "disconnect": ["A", "B"]}, "events[0].at"),
        ({"at": 0.02, "disconnect": ["A", "B"], "connect": ["A", "C"]}, "events[0]"),
        ({"at": 0.02}, "events[0]"),
        ({"at": 0.02, "connect": ["C", "C"]}, "events[0]"),
        ({"at": 0.02, "connect": ["A", "C"], "ports": ["a", "b"]}, "events[0].ports"),
    ],
)
def test_impossible_single_events(work, event, key):
    """Events after the end, before the start, doing two things, nothing, or joining a module to itself."""
    _refused(work, replaced(BASE, ("events",), [event]), key)


# --- mass and inertia ----------------------------------------------------------------------------------------

_rotation = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: 0.1 < np.linalg.norm(q))


def _rotated(eigenvalues, q) -> list[list[float]]:
    from murkit.backend import NUMPY
    from murkit.kinematics.rotations import R_from_quat

    R = np.asarray(R_from_quat(NUMPY, np.asarray(q) / np.linalg.norm(q)))
    m = R @ np.diag(eigenvalues) @ R.T
    return (0.5 * (m + m.T)).tolist()


@SETTINGS
@given(mass=st.one_of(st.floats(-1e6, 0.0), st.just(-0.0), st.just(-5e-324)), inline=st.booleans())
def test_non_positive_mass(work, mass, inline):
    """Zero or negative mass, through overrides of a shipped preset or inline params, is refused at its key."""
    if inline:
        doc = replaced(BASE, ("modules", "C", "params", "mass", "value"), mass)
        key = "modules.C.params.mass"
    else:
        doc = replaced(BASE, ("modules", "A", "overrides", "mass"), mass)
        key = "modules.A.overrides.mass"
    _refused(work, doc, key)


@SETTINGS
@given(
    worst=st.floats(-10.0, 0.0),
    others=st.lists(st.floats(0.01, 10.0), min_size=2, max_size=2),
    q=_rotation,
    inline=st.booleans(),
)
def test_inertia_not_positive_definite(work, worst, others, q, inline):
    """An inertia tensor with an eigenvalue <= 0 (written as a rotated full matrix) is refused at its key."""
    matrix = _rotated([worst, *others], q)
    if inline:
        doc = replaced(BASE, ("modules", "C", "params", "inertia", "value"), matrix)
        key = "modules.C.params.inertia"
    else:
        doc = replaced(BASE, ("modules", "A", "overrides"), {"inertia": matrix})
        key = "modules.A.overrides.inertia"
    _refused(work, doc, key)


@SETTINGS
@given(skew=st.floats(0.1, 5.0))
def test_asymmetric_inertia(work, skew):
    """A non-symmetric inertia matrix is not a tensor: refused."""
    matrix = [[1.0, skew, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    _refused(
        work,
        replaced(BASE, ("modules", "A", "overrides"), {"inertia": matrix}),
        "modules.A.overrides.inertia",
    )


def test_inertia_violating_the_triangle_inequality(work):
    """diag(10, 1, 1) kg m^2 is positive definite but no mass distribution has it (I_x <= I_y + I_z)."""
    doc = replaced(BASE, ("modules", "A", "overrides"), {"inertia": [10.0, 1.0, 1.0]})
    _refused(work, doc, "modules.A.overrides.inertia")


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ({"mass": 1e300}, "modules.A.overrides.mass"),
        ({"buoyancy": {"volume": -0.01}}, "modules.A.overrides.buoyancy.volume"),
        ({"added_mass": [-1.0, 0, 0, 0, 0, 0]}, "modules.A.overrides.added_mass"),
        ({"r_b": [0.0, 0.0, 1e12]}, "modules.A.overrides.r_b"),
        ({"murkit": 1}, "modules.A.overrides.murkit"),
        ({"colour": "red"}, "modules.A.overrides.colour"),
    ],
)
def test_bad_overrides(work, override, key):
    """Overrides are validated like the preset's own values and named under ``overrides``."""
    _refused(work, replaced(BASE, ("modules", "A", "overrides"), override), key)


# --- text-level attacks ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content",
    [b"", b"   \n\t\n", b"# only a comment\n", b"---\n", b"~\n", b"[1, 2]\n", b"just text\n", b"42\n",
     b"\xff\xfe" + "murkit: 1\n".encode("utf-16-le"), b"murkit: 1\x00\nname: x\n", b"murkit: 1\n---\nname: x\n"],
    ids=["empty", "blank", "comment", "empty-doc", "null", "list", "scalar", "number", "utf16", "nul", "two-docs"],
)  # fmt: skip
def test_empty_and_non_mapping_files(work, content):
    """Empty, comment-only, non-mapping, UTF-16, NUL-containing and multi-document files are refused."""
    refuse_file(AREA, load_scenario, write(work, "text.yaml", content))


@SETTINGS
@given(blob=st.binary(min_size=1, max_size=3000))
def test_binary_garbage(work, blob):
    """Random bytes never load."""
    refuse_file(AREA, load_scenario, write(work, "garbage.yaml", blob))


@SETTINGS
@given(text=st.text(max_size=400))
def test_random_text(work, text):
    """Random text (any Unicode) never loads."""
    refuse_file(AREA, load_scenario, write(work, "random.yaml", text))


_TEXT = emit_document(BASE)


@SETTINGS
@given(cut=st.integers(0, len(_TEXT) - 2), insert=st.sampled_from([None, b"\xff", b"\x00", b"\xc3"]))
def test_truncated_or_corrupted_file(work, cut, insert):
    """A valid file cut short (the last line unfinished or missing) or with a stray non-UTF-8 byte is refused."""
    raw = _TEXT.encode()
    content = raw[:cut] if insert is None else raw[:cut] + insert + raw[cut:]
    refuse_file(AREA, load_scenario, write(work, "cut.yaml", content))


@SETTINGS
@given(
    depth=st.integers(MAX_DEPTH + 1, 3000),
    shape=st.sampled_from(["flow-list", "flow-map", "block-list", "mixed"]),
    path=st.sampled_from(ALL_PATHS),
)
def test_deep_nesting(work, depth, shape, path):
    """Values nested deeper than the limit anywhere are refused quickly (no RecursionError, no traceback)."""
    if shape == "flow-list":
        text = "[" * depth + "]" * depth
    elif shape == "flow-map":
        text = "{a: " * depth + "1" + "}" * depth
    elif shape == "block-list":
        text = "- " * depth + "1"
        doc = replaced(BASE, ("name",), Raw("x"))
        refuse_file(
            AREA, load_scenario, write(work, "deep.yaml", emit_document(doc) + "deep:\n  " + text + "\n")
        )
        return
    else:
        text = "[{a: " * (depth // 2) + "1" + "}]" * (depth // 2)
    _refused(work, replaced(BASE, path, Raw(text)))


@pytest.mark.parametrize("depth", [10**4, 10**5])
def test_very_deep_nesting(work, depth):
    """10^4 and 10^5 nested lists (the classic parser-recursion attack) are refused at the depth limit."""
    err = refuse_file(
        AREA,
        load_scenario,
        write(work, "deeper.yaml", "murkit: 1\nname: " + "[" * depth + "]" * depth + "\n"),
        key="name",
    )
    assert "nested deeper" in err.message


@pytest.mark.parametrize(
    "text",
    [
        BILLION_LAUGHS,
        _TEXT.replace('"name": "hostile"', '"name": &n "hostile"'),
        _TEXT.replace('"name": "hostile"', '"name": *undefined'),
        _TEXT.replace('"simulation": {', '"simulation": &s {') + "extra: *s\n",
    ],
    ids=["billion-laughs", "anchor", "undefined-alias", "alias"],
)
def test_anchors_and_aliases(work, text):
    """Anchors and aliases are refused before anything is expanded (no exponential blow-up)."""
    err = refuse_file(AREA, load_scenario, write(work, "laughs.yaml", text))
    assert "alias" in err.message or "anchor" in err.message


@SETTINGS
@given(where=st.sampled_from(["name", "module", "preset", "any"]), data=st.data())
def test_very_long_strings(work, where, data):
    """Strings beyond their limits (scenario name 100 characters, module name 64, preset 4096, any value
    10^4) are refused at their key."""
    if where == "name":
        doc, key = replaced(BASE, ("name",), "x" * data.draw(st.integers(101, 2000))), "name"
    elif where == "module":
        s = "m" * data.draw(st.integers(65, 1000))
        doc = copy.deepcopy(BASE)
        doc["modules"][s] = doc["modules"].pop("D")
        doc["inputs"][s] = doc["inputs"].pop("D")
        key = f"modules.{s}"
    elif where == "preset":
        s = "p" * data.draw(st.integers(4097, 9000)) + ".yaml"
        doc, key = replaced(BASE, ("modules", "A", "preset"), s), "modules.A.preset"
    else:
        path = data.draw(st.sampled_from(ALL_PATHS))
        doc, key = (
            replaced(BASE, path, "z" * data.draw(st.integers(MAX_SCALAR_CHARS + 1, 3 * MAX_SCALAR_CHARS))),
            dotted(path),
        )
    _refused(work, doc, key)


def test_key_longer_than_yaml_allows(work):
    """YAML limits implicit keys to 1024 characters: a longer module name is a syntax error (with its line)."""
    doc = copy.deepcopy(BASE)
    doc["modules"]["k" * 1100] = doc["modules"].pop("D")
    err = _refused(work, doc)
    assert "line" in err.message


def test_raw_control_characters(work):
    """Control characters written raw (not as escapes) are refused with their line and column."""
    raw = _TEXT.replace('"hostile"', '"host' + chr(0x7F) + 'ile"')
    err = refuse_file(AREA, load_scenario, write(work, "ctrl.yaml", raw))
    assert "line 2" in err.message


def test_file_over_the_size_limit(work):
    """A file larger than the limit is refused without being parsed."""
    refuse_file(AREA, load_scenario, write(work, "big.yaml", _TEXT + "#" * MAX_FILE_BYTES + "\n"))


_clean_text = st.text(
    alphabet=st.characters(codec="utf-8", exclude_categories=("Cs", "Cc", "Cf", "Co", "Cn", "Zl", "Zp")),
    min_size=1,
    max_size=20,
)


@SETTINGS
@given(name=_clean_text)
def test_unicode_module_names(work, name):
    """Module names become ``<name>.<field>`` columns: letters, digits, '_' and '-' load; anything else (dots,
    spaces, other scripts) is refused at ``modules.<name>``."""
    doc = copy.deepcopy(BASE)
    doc["modules"][name] = doc["modules"].pop("D")
    doc["inputs"][name] = doc["inputs"].pop("D")
    if name in ("A", "B", "C"):
        return
    p = _write_doc(work, doc)
    if MODULE_NAME.match(name):
        assert name in load_scenario(p).morphology.names
    else:
        expect_refusal(AREA, lambda: load_scenario(p), file=p, key=f"modules.{name}")


@SETTINGS
@given(name=st.text(min_size=1, max_size=30))
def test_unicode_scenario_names(work, name):
    """The scenario name names the result folder: printable text without separators loads unchanged, control
    characters, separators, padding and '.'/'..' are refused at ``name``."""
    p = _write_doc(work, replaced(BASE, ("name",), name))
    ok = (
        name.isprintable()
        and name == name.strip()
        and not any(c in name for c in "/\\")
        and name not in (".", "..")
        and not any(0xD800 <= ord(c) <= 0xDFFF for c in name)
    )
    try:
        ok = ok and name.encode("utf-8") is not None
    except UnicodeEncodeError:
        ok = False
    if ok:
        assert load_scenario(p).name == name
    else:
        expect_refusal(AREA, lambda: load_scenario(p), file=p, key="name")


_BLOCK = emit_block(BASE)
_INDENTED = [i for i, line in enumerate(_BLOCK.splitlines()) if line.startswith("  ")]


@SETTINGS
@given(line=st.sampled_from(_INDENTED), mode=st.sampled_from(["replace", "prefix"]))
def test_tab_indentation(work, line, mode):
    """YAML forbids tabs in indentation: a block file with one line indented by a tab is refused (with its line)."""
    lines = _BLOCK.splitlines()
    stripped = lines[line].lstrip(" ")
    lines[line] = ("\t" + stripped) if mode == "replace" else ("\t" + lines[line])
    refuse_file(AREA, load_scenario, write(work, "tabs.yaml", "\n".join(lines) + "\n"))


@pytest.mark.parametrize(
    "tagged",
    ["!!binary aGVsbG8=", "!!python/object/apply:os.system [echo]", "!!set {a, b}", "!custom x", "2024-01-01",
     "!!timestamp 2024-01-01"],
)  # fmt: skip
def test_tags_and_dates(work, tagged):
    """Explicit non-core tags (code execution, binary, sets, custom) and dates are refused at their key."""
    _refused(work, replaced(BASE, ("name",), Raw(tagged)), "name", exact=True)


@pytest.mark.parametrize(
    "kind",
    ["folder", "missing", "fifo", "dev-zero"],
)
def test_scenario_path_that_is_not_a_file(work, kind):
    """Folders, missing files, FIFOs and /dev/zero are refused at once (no hang, no unbounded read)."""
    if kind == "folder":
        p = work / "a-folder"
        p.mkdir(exist_ok=True)
    elif kind == "missing":
        p = work / "no-such.yaml"
    elif kind == "fifo":
        p = work / "fifo.yaml"
        if not p.exists():
            os.mkfifo(p)
    else:
        p = Path("/dev/zero")
    refuse_file(AREA, load_scenario, p)


@pytest.mark.parametrize(
    ("content", "key"),
    [
        (None, "modules.A.preset"),  # a folder
        ("/dev/zero", "modules.A.preset"),
        ("fifo", "modules.A.preset"),
        (BILLION_LAUGHS, None),
        ("murkit: 1\nname: [" + "[" * 200 + "]" * 200 + "]\n", "name"),
        ("murkit: 1\nmass: {value: 1.0}\nmass: {value: 2.0}\n", "mass"),
        ("murkit: 1\nmass: {value: 1e400}\n", "mass.value"),
    ],
    ids=["folder", "dev-zero", "fifo", "billion-laughs", "deep", "duplicate", "overflow"],
)
def test_hostile_preset_files(work, content, key):
    """A preset file named by a scenario is read with the same limits; the error names the preset file."""
    if content is None:
        preset = work / "preset-folder.yaml"
        preset.mkdir(exist_ok=True)
    elif content == "/dev/zero":
        preset = Path("/dev/zero")
    elif content == "fifo":
        preset = work / "preset-fifo.yaml"
        if not preset.exists():
            os.mkfifo(preset)
    else:
        preset = write(work, "preset.yaml", content)
    p = write_doc(work, replaced(BASE, ("modules", "A", "preset"), str(preset)))
    scenario_level = content is None or content in ("/dev/zero", "fifo")
    expect_refusal(
        AREA, lambda: load_scenario(p), file=p if scenario_level else preset, key=key, other_files=()
    )


# --- the command line, in-process ----------------------------------------------------------------------------


@settings(SETTINGS, max_examples=15)
@given(path=st.sampled_from(NUMERIC), text=st.sampled_from([".nan", "1e400", "1e308"]))
def test_cli_simulate_exit_status_2(work, path, text):
    """``murkit simulate`` returns 2 with a message naming the file and the key (main() in this process)."""
    p, out = write_doc(work, replaced(BASE, path, Raw(text)), "cli.yaml"), work / "out"
    expect_main_refusal("simulate CLI", ["simulate", str(p), "--out", str(out)], file=str(p), out=out)


def test_scenario_from_dict_refuses_non_finite_values_given_directly():
    """The dict API (used by sweeps) refuses NaN and overflow too, without the YAML layer."""
    for value in (math.nan, math.inf, 1e308):
        doc = replaced(BASE, ("simulation", "duration"), value)
        expect_refusal(AREA, lambda doc=doc: scenario_from_dict(doc, file="d.yaml"), file="d.yaml",
                       key="simulation.duration")  # fmt: skip


# --- preset files loaded directly (murkit.params.preset, used by identify --base-preset / --hull) -------------


def test_load_preset_deep_nesting(work):
    """500 levels of nesting in a preset file are refused naming the file (no RecursionError)."""
    from murkit.params.preset import load_preset

    refuse_file(
        "preset file",
        load_preset,
        write(work, "deep-preset.yaml", "murkit: 1\nname: " + "[" * 500 + "]" * 500 + "\n"),
    )


def test_load_preset_duplicate_key(work):
    """A key given twice in a preset file is refused naming that key (YAML keys are unique)."""
    from murkit.params.preset import load_preset

    p = write(work, "dup-preset.yaml", "murkit: 1\nname: a\nname: b\n")
    refuse_file("preset file", load_preset, p, key="name", exact=True)


@pytest.mark.parametrize("key", ["mass", "r_b", "linear_damping"])
def test_preset_from_dict_huge_values(key):
    """1e308 (finite, absurd) for a mass, a CoB or a damping is refused at that key by the dict API (sweeps and
    inline parameters): it would overflow the dynamics."""
    from murkit.params.preset import preset_from_dict

    data = copy.deepcopy(_TEST_MODULE)
    n = {"mass": None, "r_b": 3, "linear_damping": 6}[key]
    data[key] = {"value": 1e308 if n is None else [1e308] * n, "status": "measured", "source": "x"}
    expect_refusal(
        "preset file", lambda: preset_from_dict(data, source_file="p.yaml"), file="p.yaml", key=key
    )
