"""What the preset loader does with valid files: YAML 1.2 numbers, sign conversion, provenance, the CoM shift.

References: the YAML 1.2 core schema (``1e3`` is a float, ``yes`` a string); Fossen's sign convention
(negative derivatives are the negated magnitudes, spec 07); the parallel-axis theorem checked against inertia
summed directly over point masses; hand-computed shifted positions.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from preset_cases import PresetWriter, minimal_preset

from murkit.errors import ParameterError
from murkit.params.preset import Provenance, load_preset, preset_from_dict, read_yaml, template_path
from murkit.params.vehicle import DOF_NAMES

#: Float round-off of a few arithmetic operations on O(1) numbers.
ROUND_OFF = 1e-12


def test_yaml_1_2_reads_exponents_as_numbers(write_preset: PresetWriter) -> None:
    """Reference: YAML 1.2 core schema: ``1e3`` and ``2.5E-1`` are floats (YAML 1.1/PyYAML reads strings)."""
    assert read_yaml("a: 1e3\nb: 2.5E-1\nc: yes\n") == {"a": 1000.0, "b": 0.25, "c": "yes"}
    path = write_preset(minimal_preset())
    text = path.read_text(encoding="utf-8").replace("value: 10.0", "value: 1e3")
    assert "value: 1e3" in text
    path.write_text(text, encoding="utf-8")
    assert load_preset(path).params.mass == 1000.0


def test_fossen_negative_file_is_converted_to_magnitudes(write_preset: PresetWriter) -> None:
    """Reference: spec 07: Fossen's X_udot = -5.5 is the magnitude 5.5; the same file with negated
    coefficients and ``sign_convention: fossen-negative`` loads to identical parameters (zeros stay zero)."""
    plain = minimal_preset()
    plain["linear_damping"]["value"][1] = 0.0
    fossen = minimal_preset()
    fossen["sign_convention"] = "fossen-negative"
    for key in ("added_mass", "linear_damping", "quadratic_damping"):
        fossen[key]["value"] = [-v for v in plain[key]["value"]]
    a, b = load_preset(write_preset(plain)).params, load_preset(write_preset(fossen)).params
    for key in ("added_mass", "linear_damping", "quadratic_damping"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert b.added_mass[0] == 1.0 and b.linear_damping[1] == 0.0


def test_per_axis_vectors_inherit_group_provenance(write_preset: PresetWriter) -> None:
    """Reference: the format's inheritance rule: an axis keeps the group's status/rule/source unless it sets
    its own, and an axis that sets a status does not inherit the group's rule."""
    data = minimal_preset()
    data["linear_damping"] = {
        "status": "derived",
        "rule": "linear-from-quadratic",
        "source": "group source",
        "surge": 1.12,
        "sway": {"value": 1.28},
        "heave": {"value": 1.44, "source": "own source"},
        "roll": {"value": 0.5, "status": "measured"},
        "pitch": {"value": 0.6, "status": "assumed", "source": "guess"},
        "yaw": {"value": 0.7, "status": "derived", "rule": "yaw-from-roll"},
    }
    p = load_preset(write_preset(data))
    np.testing.assert_array_equal(p.params.linear_damping, [1.12, 1.28, 1.44, 0.5, 0.6, 0.7])
    prov = {axis: p.provenance[f"linear_damping.{axis}"] for axis in DOF_NAMES}
    assert prov["surge"] == Provenance("derived", "linear-from-quadratic", "group source")
    assert prov["sway"] == prov["surge"]
    assert prov["heave"] == Provenance("derived", "linear-from-quadratic", "own source")
    assert prov["roll"] == Provenance("measured", None, "group source")
    assert prov["pitch"] == Provenance("assumed", None, "guess")
    assert prov["yaw"] == Provenance("derived", "yaw-from-roll", "group source")


def test_com_offset_moves_origin_and_inertia(write_preset: PresetWriter) -> None:
    """Reference: four point masses (hand-placed) give the inertia about the file's origin and, summed again
    about their own CoM, the inertia the loader must produce by the parallel-axis theorem; positions of the
    CoB, a thruster and a port shift by -r_g."""
    masses = np.array([1.0, 2.0, 3.0, 4.0])
    points = np.array([[0.3, 0.1, 0.2], [-0.2, 0.4, 0.0], [0.1, -0.3, 0.5], [0.0, 0.2, -0.1]])

    def inertia_about(origin: np.ndarray) -> np.ndarray:
        r = points - origin
        terms = [m * (float(ri @ ri) * np.eye(3) - np.outer(ri, ri)) for m, ri in zip(masses, r, strict=True)]
        total: np.ndarray = np.sum(terms, axis=0)
        return total

    m_total = float(masses.sum())
    r_g = masses @ points / m_total
    data = minimal_preset()
    data["mass"]["value"] = m_total
    data["inertia"]["value"] = inertia_about(np.zeros(3)).tolist()
    data["inertia_about"] = "origin"
    data["r_g"] = {"value": r_g.tolist(), "status": "measured", "source": "test"}
    data["r_b"]["value"] = [0.05, -0.02, -0.1]
    data["thrusters"] = {
        "status": "assumed",
        "source": "test",
        "model": {"type": "pwm-static", "K_L": 0.03, "K_Q": 2e-4},
        "items": [{"name": "t1", "position": [0.4, 0.1, 0.0], "direction": [0.0, 2.0, 0.0]}],
    }
    data["ports"] = {
        "status": "assumed",
        "source": "test",
        "items": {"bow": {"position": [0.5, 0.0, 0.0], "normal": [3.0, 0.0, 0.0]}},
    }
    p = load_preset(write_preset(data))
    np.testing.assert_allclose(p.params.inertia, inertia_about(r_g), atol=ROUND_OFF)
    np.testing.assert_allclose(p.params.r_b, np.array([0.05, -0.02, -0.1]) - r_g, atol=ROUND_OFF)
    np.testing.assert_allclose(p.thrusters[0].position, np.array([0.4, 0.1, 0.0]) - r_g, atol=ROUND_OFF)
    np.testing.assert_allclose(p.thrusters[0].direction, [0.0, 1.0, 0.0], atol=ROUND_OFF)
    np.testing.assert_allclose(p.ports["bow"].position, np.array([0.5, 0.0, 0.0]) - r_g, atol=ROUND_OFF)
    np.testing.assert_allclose(p.ports["bow"].normal, [1.0, 0.0, 0.0], atol=ROUND_OFF)
    np.testing.assert_allclose(p.r_g, r_g, atol=ROUND_OFF)

    data["inertia_about"] = "com"
    q = load_preset(write_preset(data))
    np.testing.assert_allclose(q.params.inertia, inertia_about(np.zeros(3)), atol=ROUND_OFF)


def test_overrides_replace_values_and_are_recorded() -> None:
    """Reference: spec 00's scenario example ``overrides: {added_mass: [0, 0, 0, 0, 0, 0]}`` on test-module;
    a bare override value is recorded as assumed with source 'override'; other values are untouched."""
    base = load_preset("test-module")
    p = load_preset("test-module", overrides={"added_mass": [0, 0, 0, 0, 0, 0], "mass": 25.0})
    np.testing.assert_array_equal(p.params.added_mass, np.zeros(6))
    assert p.params.mass == 25.0
    np.testing.assert_array_equal(p.params.linear_damping, base.params.linear_damping)
    assert p.provenance["added_mass.surge"] == Provenance("assumed", None, "override")
    assert p.provenance["linear_damping.surge"] == base.provenance["linear_damping.surge"]
    tagged = load_preset(
        "test-module", overrides={"buoyancy": {"volume": 0.02, "status": "measured", "source": "weighed"}}
    )
    assert tagged.params.volume == 0.02
    assert tagged.provenance["buoyancy"] == Provenance("measured", None, "weighed")
    ported = load_preset(
        "test-module", overrides={"ports": {"side": {"position": [0, 0.5, 0], "normal": [0, 1, 0]}}}
    )
    np.testing.assert_array_equal(ported.ports["side"].position, [0.0, 0.5, 0.0])


def test_inline_mapping_needs_no_version() -> None:
    """Reference: spec 00: a scenario's inline ``params:`` uses the preset keys; files need ``murkit: 1``."""
    data = minimal_preset()
    del data["murkit"]
    p = preset_from_dict(data, source_file="scenario.yaml")
    assert p.params.mass == 10.0 and p.source_file == "scenario.yaml"


def test_template_is_a_valid_preset() -> None:
    """Reference: spec 07 item 4: the documented template must itself load (so copying it is a safe start)."""
    p = load_preset(template_path())
    assert p.name == "my-vehicle"
    assert len(p.thrusters) == 6 and set(p.ports) == {"port", "starboard"}
    assert p.provenance["thrusters.t6"].status == "assumed"


def test_preset_is_immutable() -> None:
    """Reference: style.md habit 1 (frozen parameters): fields, ports and provenance cannot be changed."""
    p = load_preset("bluerov-tank")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.name = "x"  # type: ignore[misc]
    with pytest.raises(TypeError):
        p.ports["port"] = p.ports["starboard"]  # type: ignore[index]
    with pytest.raises(TypeError):
        p.provenance["mass"] = Provenance("assumed", None, "x")  # type: ignore[index]
    with pytest.raises(ValueError):
        p.ports["port"].position[0] = 1.0


def test_read_yaml_gives_each_caller_its_own_document() -> None:
    """The parse of a preset text is kept (a scenario of N modules of one preset parses it once), so a caller
    that changes what it got must not change what the next caller gets; a refused text is refused every time."""
    text = "name: a\nnested: {values: [1, 2, 3]}\n"
    first = read_yaml(text, file="a.yaml")
    first["nested"]["values"].append(4)
    first["name"] = "changed"
    assert read_yaml(text, file="a.yaml") == {"name": "a", "nested": {"values": [1, 2, 3]}}
    for _ in range(2):
        with pytest.raises(ParameterError, match="line 2"):
            read_yaml("a: 1\na: 2\n", file="dup.yaml")
