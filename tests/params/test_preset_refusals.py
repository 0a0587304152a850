"""Every refusal path of the preset loader: a ParameterError naming the file, the key and the reason.

Reference: the validation rules of the preset format (spec 06/07, style.md habit 12); each case mutates a
hand-made valid preset in exactly one place, so the expected key and reason are known in advance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from preset_cases import MINIMAL_PRESET_YAML, PresetWriter, minimal_preset

from murkit.errors import ParameterError
from murkit.params.preset import SHIPPED_PRESETS, load_preset

Mutation = Callable[[dict[str, Any]], None]


def _set(path: str, value: Any) -> Mutation:
    """Mutation setting a dotted path (list indices as integers) to a value."""

    def mutate(data: dict[str, Any]) -> None:
        keys = path.split(".")
        node: Any = data
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        node[int(last) if last.isdigit() else last] = value

    return mutate


def _delete(path: str) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        keys = path.split(".")
        node: Any = data
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]

    return mutate


def _both(*mutations: Mutation) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        for m in mutations:
            m(data)

    return mutate


def _thrusters(**model: Any) -> dict[str, Any]:
    return {
        "status": "assumed",
        "source": "test",
        "model": {"type": "t200", **model},
        "items": [{"name": "t1", "position": [0.1, 0.0, 0.0], "direction": [1.0, 0.0, 0.0]}],
    }


def _ports(normal: list[float]) -> dict[str, Any]:
    return {
        "status": "assumed",
        "source": "test",
        "items": {"bow": {"position": [0.2, 0, 0], "normal": normal}},
    }


PER_AXIS = {
    "source": "test",
    "status": "measured",
    "surge": 1.0,
    "sway": 2.0,
    "heave": 3.0,
    "roll": 0.01,
    "pitch": 0.02,
}  # no yaw

REFUSALS: list[tuple[str, Mutation, str, str]] = [
    # (case id, mutation, expected key, expected words in the reason)
    ("unknown top-level key", _set("colour", "red"), "colour", "unknown key"),
    ("unknown nested key", _set("mass.unit", "kg"), "mass.unit", "unknown key"),
    ("missing required key", _delete("buoyancy"), "buoyancy", "missing required key"),
    ("missing value", _delete("mass.value"), "mass.value", "missing required key"),
    ("missing format version", _delete("murkit"), "murkit", "missing required key"),
    ("unsupported format version", _set("murkit", 2), "murkit", "unsupported format version"),
    ("string for a number", _set("mass.value", "heavy"), "mass.value", "must be a number"),
    ("boolean for a number", _set("mass.value", True), "mass.value", "must be a number"),
    ("scalar for a vector", _set("r_b.value", 0.1), "r_b.value", "must be a list of 3"),
    ("wrong vector length", _set("added_mass.value", [1, 2, 3, 4, 5]), "added_mass.value", "6 entries"),
    ("NaN", _set("linear_damping.value.0", math.nan), "linear_damping.value[0]", "NaN or Inf"),
    ("Inf", _set("r_b.value.2", math.inf), "r_b.value[2]", "NaN or Inf"),
    ("zero mass", _set("mass.value", 0.0), "mass.value", "must be positive"),
    ("negative mass", _set("mass.value", -3.0), "mass.value", "must be positive"),
    (
        "negative magnitudes",
        _set("quadratic_damping.value", [-7.0, -8.0, -9.0, -0.07, -0.08, -0.09]),
        "quadratic_damping",
        "fossen-negative",
    ),
    (
        "Fossen-style file without its sign_convention",
        _both(
            _set("added_mass.value", [-1.0, -2.0, -3.0, -0.01, -0.02, -0.03]),
            _set("linear_damping.value", [-4.0, -5.0, -6.0, -0.04, -0.05, -0.06]),
            _set("quadratic_damping.value", [-7.0, -8.0, -9.0, -0.07, -0.08, -0.09]),
        ),
        "added_mass",
        "negative entries (surge, sway, heave, roll, pitch, yaw)",
    ),
    (
        "mixed signs, positive-magnitudes",
        _set("linear_damping.value", [4.0, -5.0, 6.0, 0.04, 0.05, 0.06]),
        "linear_damping",
        "mixed signs",
    ),
    ("mixed signs, fossen-negative", _set("sign_convention", "fossen-negative"), "added_mass", "mixed signs"),
    ("unknown sign convention", _set("sign_convention", "negative"), "sign_convention", "must be one of"),
    (
        "non-symmetric inertia",
        _set("inertia.value", [[0.1, 0.01, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]]),
        "inertia",
        "symmetric",
    ),
    ("indefinite inertia", _set("inertia.value", [0.1, -0.2, 0.3]), "inertia", "positive definite"),
    (
        "singular inertia matrix",
        _set("inertia.value", [[0.1, 0.1, 0.0], [0.1, 0.1, 0.0], [0.0, 0.0, 0.3]]),
        "inertia",
        "positive definite",
    ),
    (
        "inertia matrix with 2 rows",
        _set("inertia.value", [[0.1, 0, 0], [0, 0.2, 0]]),
        "inertia.value",
        "3 rows",
    ),
    ("unknown status", _set("mass.status", "guessed"), "mass.status", "unknown status"),
    ("missing status", _delete("mass.status"), "mass.status", "needs a status"),
    ("derived without rule", _set("mass.status", "derived"), "mass.rule", "must name the rule"),
    ("rule on a measured value", _set("mass.rule", "scaled"), "mass.rule", "only for derived values"),
    ("missing source", _delete("mass.source"), "mass.source", "needs a source"),
    ("per-axis vector missing an axis", _set("linear_damping", PER_AXIS), "linear_damping.yaw", "missing"),
    ("buoyancy both ways", _set("buoyancy.volume", 0.01), "buoyancy", "exactly one"),
    ("YAML 1.2 'yes' is not true", _set("buoyancy.neutral", "yes"), "buoyancy.neutral", "must be true"),
    (
        "negative volume",
        _set("buoyancy", {"volume": -0.01, "status": "assumed", "source": "t"}),
        "buoyancy.volume",
        "must be positive",
    ),
    ("unknown water", _set("water", "brackish"), "water", "must be one of"),
    ("empty sources", _set("sources", []), "sources", "non-empty list"),
    ("empty description", _set("description", ""), "description", "non-empty string"),
    ("unknown inertia reference", _set("inertia_about", "cob"), "inertia_about", "must be one of"),
    (
        "non-positive size",
        _set("size", {"value": [0.5, 0.0, 0.2], "status": "assumed", "source": "t"}),
        "size.value",
        "positive",
    ),
    ("unknown thruster model", _set("thrusters", _thrusters(type="t300")), "thrusters.model.type", "one of"),
    ("unknown model field", _set("thrusters", _thrusters(K_X=1.0)), "thrusters.model.K_X", "unknown key"),
    (
        "invalid model value",
        _set("thrusters", _thrusters(reverse_ratio=2.0)),
        "thrusters.model.reverse_ratio",
        "reverse_ratio",
    ),
    (
        "zero thruster axis",
        _both(_set("thrusters", _thrusters()), _set("thrusters.items.0.direction", [0.0, 0.0, 0.0])),
        "thrusters.items[0].direction",
        "not all zero",
    ),
    ("empty thruster list", _set("thrusters", {**_thrusters(), "items": []}), "thrusters.items", "non-empty"),
    ("zero port normal", _set("ports", _ports([0.0, 0.0, 0.0])), "ports.items.bow.normal", "zero vector"),
    (
        "port position length",
        _both(_set("ports", _ports([1.0, 0, 0])), _set("ports.items.bow.position", [0.2, 0.0])),
        "ports.items.bow.position",
        "3 entries",
    ),
]


@pytest.mark.parametrize(
    ("mutation", "key", "reason"), [r[1:] for r in REFUSALS], ids=[r[0] for r in REFUSALS]
)
def test_refusal_names_file_key_and_reason(
    write_preset: PresetWriter, mutation: Mutation, key: str, reason: str
) -> None:
    """Reference: the format's rules; one mutation of a valid preset gives exactly that key's error."""
    data = minimal_preset()
    mutation(data)
    path = write_preset(data)
    with pytest.raises(ParameterError) as info:
        load_preset(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == key
    assert reason in err.message
    assert str(path) in str(err) and key in str(err)


def test_duplicate_thruster_name_refused(write_preset: PresetWriter) -> None:
    """Reference: thruster names label result columns, so a repeated name is refused at its second use."""
    data = minimal_preset()
    data["thrusters"] = _thrusters()
    data["thrusters"]["items"].append(dict(data["thrusters"]["items"][0]))
    with pytest.raises(ParameterError) as info:
        load_preset(write_preset(data))
    assert info.value.key == "thrusters.items[1].name" and "duplicate" in info.value.message


def test_pwm_limits_refused_with_thruster_key(write_preset: PresetWriter) -> None:
    """Reference: ThrusterParams refuses pwm_min >= pwm_max; the loader prefixes the item's key."""
    data = minimal_preset()
    data["thrusters"] = {**_thrusters(), "pwm_min_us": 1900.0, "pwm_max_us": 1100.0}
    with pytest.raises(ParameterError) as info:
        load_preset(write_preset(data))
    assert info.value.key == "thrusters.items[0].pwm_min_us"


def test_invalid_yaml_gives_the_line(tmp_path: Path) -> None:
    """Reference: line 7 of the file is made invalid ('a: b: c'), so the message must say line 7."""
    lines = MINIMAL_PRESET_YAML.splitlines()
    lines[6] = "mass: value: 10.0"
    path = tmp_path / "broken.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        load_preset(path)
    assert info.value.file == str(path)
    assert "invalid YAML" in info.value.message
    assert "line 7," in info.value.message


def test_duplicate_yaml_key_refused_with_line(tmp_path: Path) -> None:
    """Reference: a repeated top-level key (line 14 repeats 'mass') is a YAML error, not an overwrite."""
    path = tmp_path / "dup.yaml"
    path.write_text(
        MINIMAL_PRESET_YAML + "mass: {value: 11.0, status: measured, source: x}\n", encoding="utf-8"
    )
    with pytest.raises(ParameterError) as info:
        load_preset(path)
    assert "line 14" in info.value.message and "duplicate" in info.value.message


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    """Reference: a preset is a mapping of keys; a YAML list is refused."""
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="must be a mapping"):
        load_preset(path)


def test_unknown_preset_name_lists_the_shipped_ones() -> None:
    """Reference: spec 06's preset names; the refusal lists every one of them."""
    with pytest.raises(ParameterError) as info:
        load_preset("bluerov3")
    assert "unknown preset 'bluerov3'" in info.value.message
    for name in SHIPPED_PRESETS:
        assert name in info.value.message


def test_missing_file_refused(tmp_path: Path) -> None:
    """Reference: a path that does not exist cannot be read; the error names it."""
    path = tmp_path / "nope.yaml"
    with pytest.raises(ParameterError) as info:
        load_preset(path)
    assert info.value.file == str(path) and "cannot read" in info.value.message


# --- overrides ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "key", "reason"),
    [
        ({"colour": "red"}, "overrides.colour", "unknown preset key"),
        ({"sign_convention": "fossen-negative"}, "overrides.sign_convention", "cannot be overridden"),
        ({"added_mass": [0, 0, 0, 0, 0, -1.0]}, "overrides.added_mass", "positive magnitudes"),
        ({"added_mass": [0, 0, 0]}, "overrides.added_mass.value", "6 entries"),
        ({"mass": -1.0}, "overrides.mass.value", "must be positive"),
        ({"inertia": [0.1, 0.1, -0.1]}, "overrides.inertia", "positive definite"),
        ({"mass": {"value": 2.0, "status": "guessed"}}, "overrides.mass.status", "unknown status"),
    ],
)
def test_override_refusals_name_the_override_file(
    write_preset: PresetWriter, overrides: dict[str, Any], key: str, reason: str
) -> None:
    """Reference: overrides obey the file's rules; errors name the scenario file and 'overrides.<key>'."""
    path = write_preset(minimal_preset())
    with pytest.raises(ParameterError) as info:
        load_preset(path, overrides=overrides, overrides_file="scenario.yaml")
    assert info.value.file == "scenario.yaml"
    assert info.value.key == key
    assert reason in info.value.message
