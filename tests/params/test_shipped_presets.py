"""The shipped presets against the spec tables they come from (spec 06, 07), and their physical consistency.

References: the tables of spec 06 (P1-P5) and spec 07 (Heavy sets, thruster configuration matrix, T200
facts), hand-typed here from the spec; table P6 for the T200 map; geometry and hydrostatics computed by hand
(parallel-axis shift, B = rho g V, strip theory of a flat plate, thin-plate inertia).
"""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from murkit.params import ratio_rules as rr
from murkit.params.preset import SHIPPED_PRESETS, STATUSES, Preset, list_presets, load_preset, template_path
from murkit.params.vehicle import DOF_NAMES, Environment
from murkit.propulsion.params import PropellerMap, StaticPwmMap

FRESH = Environment(g=9.81, rho=1000.0)
#: Float round-off on numbers of order one.
ROUND_OFF = 1e-12


def _column_matrix(preset: Preset, shift: np.ndarray | None = None) -> np.ndarray:
    """Thruster configuration matrix ``[t_j ; p_j x t_j]`` (6 x n), positions optionally shifted."""
    offset = np.zeros(3) if shift is None else shift
    cols = [
        np.concatenate([t.direction, np.cross(t.position + offset, t.direction)]) for t in preset.thrusters
    ]
    return np.array(cols).T


def _assert_matches_printed(actual: np.ndarray, printed: list[list[str]]) -> None:
    """Each entry within half a unit of its printed last digit; printed integers (0, +-1: structural zeros and
    unit axes) are exact."""
    for i, row in enumerate(printed):
        for j, text in enumerate(row):
            d = Decimal(text)
            tol = 1e-9 if d == d.to_integral_value() else float(Decimal(1).scaleb(d.as_tuple().exponent) / 2)  # type: ignore[arg-type]
            assert abs(actual[i, j] - float(d)) <= tol, (i, j, actual[i, j], text)


# Spec 07 "Thruster layout": rows X, Y, Z, K, M, N; columns the Heavy's 8 thrusters.
SPEC07_MATRIX = [
    "0.707  0.707 -0.707 -0.707  0      0      0      0".split(),
    "-0.707  0.707 -0.707  0.707  0      0      0      0".split(),
    "0      0      0      0     -1      1      1     -1".split(),
    "0.06  -0.06   0.06  -0.06  -0.218 -0.218  0.218  0.218".split(),
    "0.06   0.06  -0.06  -0.06   0.120 -0.120  0.120 -0.120".split(),
    "-0.1888 0.1888 0.1888 -0.1888 0     0      0      0".split(),
]


# --- the collection ---------------------------------------------------------------------------------------


def test_shipped_files_are_exactly_the_contract_names() -> None:
    """Reference: spec 06/07 preset names (a scenario contract): one file per name, plus the template."""
    folder = template_path().parent
    assert sorted(p.stem for p in folder.glob("*.yaml")) == sorted([*SHIPPED_PRESETS, "TEMPLATE"])
    assert [s.name for s in list_presets()] == list(SHIPPED_PRESETS)
    for summary in list_presets():
        assert summary.description and summary.sources
        assert Path(load_preset(summary.name).source_file or "").stem == summary.name


@pytest.mark.parametrize("name", SHIPPED_PRESETS)
def test_every_value_carries_provenance(name: str) -> None:
    """Reference: spec 07: every value is measured, derived (naming its rule) or assumed, with a source."""
    p = load_preset(name)
    expected = {"mass", "inertia", "r_b", "buoyancy"}
    expected |= {f"{k}.{a}" for k in ("added_mass", "linear_damping", "quadratic_damping") for a in DOF_NAMES}
    expected |= {f"thrusters.{t.name}" for t in p.thrusters} | {
        f"thrusters.{t.name}.model" for t in p.thrusters
    }
    expected |= {f"ports.{n}" for n in p.ports} | ({"size"} if p.size is not None else set())
    assert expected <= set(p.provenance)
    for key, prov in p.provenance.items():
        assert prov.status in STATUSES, key
        assert (prov.rule is not None) == (prov.status == "derived"), key
        assert prov.source.strip(), key


@pytest.mark.parametrize("name", SHIPPED_PRESETS)
def test_vehicles_are_self_righting(name: str) -> None:
    """Reference: spec 01 restoring forces: a tank-tested vehicle has its CoB above its CoM (positive
    small-angle roll/pitch stiffness ``-B r_b[2]``); the passive bracket is neutral in that sense."""
    p = load_preset(name)
    k_roll, k_pitch = rr.restoring_stiffness(p.params, FRESH)
    if name == "bluerov-bracket":
        assert k_roll == 0.0 and k_pitch == 0.0
    else:
        assert k_roll > 0.0 and k_pitch > 0.0


# --- spec 06 tables ---------------------------------------------------------------------------------------


def test_test_module_is_table_p1() -> None:
    """Reference: spec 06 table P1."""
    p = load_preset("test-module").params
    assert p.mass == 20.0 and p.volume is None
    np.testing.assert_array_equal(np.diag(p.inertia), [0.001, 0.001, 0.001])
    np.testing.assert_array_equal(p.added_mass, [2.5, 2.5, 2.5, 0.0005, 0.0005, 0.0005])
    np.testing.assert_array_equal(p.linear_damping, [5, 5, 5, 0.001, 0.001, 0.001])
    np.testing.assert_array_equal(p.quadratic_damping, np.zeros(6))
    np.testing.assert_array_equal(p.r_b, [0.0, 0.0, -0.1])


def test_sphere_thruster_is_table_p2() -> None:
    """Reference: spec 06 table P2 and spec 03's static PWM map; the CoB is BG_z = 0.0114 m above the CoM
    (r_b[2] < 0, spec 01); the one thruster pushes along surge through the CoM (no moment)."""
    preset = load_preset("sphere-thruster")
    p = preset.params
    assert p.mass == 14.3
    np.testing.assert_array_equal(np.diag(p.inertia), [0.13, 0.16, 0.02])
    np.testing.assert_array_equal(p.added_mass, [6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453])
    np.testing.assert_array_equal(p.quadratic_damping, [3.8, 18.9, 12.1, 0.0082, 0.05, 0.108])
    np.testing.assert_array_equal(p.linear_damping, [0.61, 3, 1.9, 0.05, 0.0353, 0.0764])
    np.testing.assert_array_equal(p.r_b, [0.0, 0.0, -0.0114])
    (t,) = preset.thrusters
    assert isinstance(t.model, StaticPwmMap)
    assert (t.model.K_L, t.model.K_Q, t.model.dead_zone_us) == (3.123e-2, 2.52e-4, 25.0)
    np.testing.assert_allclose(_column_matrix(preset)[:, 0], [1, 0, 0, 0, 0, 0], atol=ROUND_OFF)
    assert preset.provenance["thrusters.t1"].status == "assumed"


def test_sphere_hull_is_table_p3_with_p2_mass_assumed() -> None:
    """Reference: spec 06 table P3; mass and inertia taken from P2 and labelled assumed, as spec 06 asks."""
    preset = load_preset("sphere-hull")
    p = preset.params
    np.testing.assert_array_equal(p.added_mass, [7.06, 7.06, 7.06, 0, 0, 0])
    np.testing.assert_array_equal(p.quadratic_damping, [3.8, 3.8, 3.8, 0.0082, 0.0082, 0.0082])
    np.testing.assert_array_equal(p.linear_damping, [0.67, 0.67, 0.67, 0.048, 0.048, 0.048])
    assert p.mass == 14.3 and not preset.thrusters
    np.testing.assert_array_equal(np.diag(p.inertia), [0.13, 0.16, 0.02])
    assert preset.provenance["mass"].status == preset.provenance["inertia"].status == "assumed"


def test_bluerov_tank_is_table_p4_with_spec07_assumptions() -> None:
    """Reference: spec 06 table P4 (surge, heave, pitch measured; sway, roll, yaw derived) and spec 07 item 1
    (mass 11.4 kg, V 0.0115 m^3, inertia diag(0.21, 0.245, 0.245), CoB 0.1 m above the CoM, all assumed)."""
    preset = load_preset("bluerov-tank")
    p = preset.params
    np.testing.assert_array_equal(p.added_mass, [2.6, 18.5, 13.3, 0.054, 0.0173, 0.28])
    np.testing.assert_array_equal(p.quadratic_damping, [34.96, 103.25, 74.23, 0.084, 0.028, 0.43])
    np.testing.assert_array_equal(p.linear_damping, [0, 0.26, 0.19, 0.895, 0.287, 4.64])
    assert p.mass == 11.4 and p.volume == 0.0115
    np.testing.assert_array_equal(np.diag(p.inertia), [0.21, 0.245, 0.245])
    np.testing.assert_array_equal(p.r_b, [0.0, 0.0, -0.1])
    for key in ("mass", "inertia", "r_b", "buoyancy"):
        assert preset.provenance[key].status == "assumed", key
    for kind in ("linear_damping", "quadratic_damping"):
        for axis in ("surge", "heave", "pitch"):
            assert preset.provenance[f"{kind}.{axis}"].status == "measured"
        for axis in ("sway", "roll", "yaw"):
            assert preset.provenance[f"{kind}.{axis}"][:2] == ("derived", rr.RULE_ADDED_MASS_RATIO)
    # Hand-computed hydrostatics in fresh water: B = 1000 * 9.81 * 0.0115 = 112.815 N, W = 111.834 N.
    assert p.buoyancy(FRESH) == pytest.approx(112.815, abs=1e-9)
    assert p.weight(FRESH) == pytest.approx(111.834, abs=1e-9)


def test_bluerov_tank_thrusters_follow_spec07() -> None:
    """Reference: spec 07: the standard BlueROV2 has the Heavy's four horizontal thrusters (matrix columns
    1-4) plus two verticals whose axis signs follow the Heavy's front pair (columns 5, 6: -z starboard, +z
    port); T200 with about 30 % less reverse thrust; table P6 maps."""
    preset = load_preset("bluerov-tank")
    B = _column_matrix(preset)
    assert B.shape == (6, 6)
    _assert_matches_printed(B[:, :4], [row[:4] for row in SPEC07_MATRIX])
    np.testing.assert_allclose(B[:, 4:][[0, 1, 5]], 0.0, atol=ROUND_OFF)  # verticals: no X, Y, N
    np.testing.assert_array_equal(B[2, 4:], [-1.0, 1.0])
    assert preset.thrusters[4].position[1] > 0 > preset.thrusters[5].position[1]  # t5 starboard, t6 port
    for t in preset.thrusters:
        assert isinstance(t.model, PropellerMap)
        assert t.model.reverse_ratio == 0.7
        assert (t.model.dead_zone_us, t.model.rpm_a, t.model.rpm_b, t.model.rpm_c) == (
            25.0,
            194.52,
            0.4924,
            299.98,
        )
        assert (t.model.kt_alpha0, t.model.kt_alpha1, t.model.diameter) == (0.289, -0.24, 0.076)
    assert preset.provenance["thrusters.t5"].status == preset.provenance["thrusters.t6"].status == "assumed"


def test_bracket_is_table_p5_and_its_missing_axes_are_assumed() -> None:
    """Reference: spec 06 table P5 (surge, sway, yaw given); everything else must say it is assumed."""
    preset = load_preset("bluerov-bracket")
    p = preset.params
    given = {"surge": (1.52, 17.96, 0.0), "sway": (0.517, 14.09, 0.26), "yaw": (0.025, 0.11, 4.64)}
    for axis in DOF_NAMES:
        i = DOF_NAMES.index(axis)
        values = (p.added_mass[i], p.quadratic_damping[i], p.linear_damping[i])
        statuses = {
            preset.provenance[f"{k}.{axis}"].status
            for k in ("added_mass", "quadratic_damping", "linear_damping")
        }
        if axis in given:
            assert values == given[axis] and statuses == {"measured"}
        else:
            assert statuses == {"assumed"}
    assert preset.provenance["mass"].status == "assumed" and not preset.thrusters


def test_bracket_geometry_follows_from_its_added_masses() -> None:
    """Reference: strip theory of a flat plate in normal flow, ``X_udot = rho (pi/4) h^2 L`` and
    ``N_rdot = X_udot L^2 / 12``: table P5's 1.52 kg and 0.025 kg m^2 fix the span L (port separation) to
    0.444 m; with a 10 mm aluminium plate (2700 kg/m^3) the mass, volume and thin-plate inertia follow.
    Tolerance 1.5 %: N_rdot is printed to two digits (+-2 %, so L +-1 %); the file rounds to 3 digits."""
    tolerance = 0.015
    preset = load_preset("bluerov-bracket")
    length, width, height = preset.size if preset.size is not None else (0.0, 0.0, 0.0)
    span = float(np.linalg.norm(preset.ports["starboard"].position - preset.ports["port"].position))
    assert span == pytest.approx(np.sqrt(12 * 0.025 / 1.52), rel=tolerance)
    assert span == pytest.approx(width, rel=ROUND_OFF)
    assert 1.52 == pytest.approx(1000.0 * np.pi / 4 * height**2 * width, rel=tolerance)
    p = preset.params
    assert p.volume == pytest.approx(length * width * height, rel=tolerance)
    assert p.mass == pytest.approx(2700.0 * length * width * height, rel=tolerance)
    m = p.mass
    thin_plate = [
        m * (width**2 + height**2) / 12,
        m * (height**2 + length**2) / 12,
        m * (width**2 + length**2) / 12,
    ]
    np.testing.assert_allclose(np.diag(p.inertia), thin_plate, rtol=tolerance)


def test_two_bluerovs_and_the_bracket_fit_together() -> None:
    """Reference: spec 04's side-by-side pair. Joined port vehicle.starboard -> bracket.port and
    bracket.starboard -> starboard vehicle.port, each joint's normals are opposite and the vehicles' CoMs end
    up 0.338 + 0.444 = 0.782 m apart (hand sum). Spec 04's marker offset p_Q = [0.2415, -0.165, 0] m lies
    within 15 mm (a marker mount) of the front-port corner of a BlueROV hull box: the reading the bracket
    preset documents (p_Q is measured in the port vehicle's frame)."""
    rov, bracket = load_preset("bluerov-tank"), load_preset("bluerov-bracket")
    for a, b in (
        (rov.ports["starboard"], bracket.ports["port"]),
        (bracket.ports["starboard"], rov.ports["port"]),
    ):
        np.testing.assert_allclose(a.normal, -b.normal, atol=ROUND_OFF)
    # Bracket origin in the port vehicle's frame, then the starboard vehicle's origin (all frames aligned).
    bracket_origin = rov.ports["starboard"].position - bracket.ports["port"].position
    starboard_origin = bracket_origin + bracket.ports["starboard"].position - rov.ports["port"].position
    np.testing.assert_allclose(starboard_origin, [0.0, 0.782, 0.0], atol=ROUND_OFF)
    assert rov.size is not None
    corner = np.array([rov.size[0] / 2, -rov.size[1] / 2, 0.0])
    assert np.linalg.norm(np.array([0.2415, -0.165, 0.0]) - corner) < 0.015


# --- spec 07 Heavy sets -----------------------------------------------------------------------------------


def test_wu2018_is_spec07_item2_with_the_com_shift() -> None:
    """Reference: spec 07 item 2, hand-computed: B = 114.8 N gives V = 114.8 / (1000 * 9.81) m^3; W = m g =
    112.8 N to the printed digit; the origin moves down to the CoM (r_g = [0, 0, 0.02]): the CoB (assumed at
    the old origin) is 0.02 m above the CoM and Ixx, Iyy lose m r_g^2 = 0.0046 (parallel-axis theorem)."""
    preset = load_preset("bluerov2-heavy-wu2018")
    p = preset.params
    assert p.mass == 11.5
    assert p.buoyancy(FRESH) == pytest.approx(114.8, abs=1e-3)
    assert p.weight(FRESH) == pytest.approx(112.8, abs=0.05)
    np.testing.assert_allclose(p.r_b, [0.0, 0.0, -0.02], atol=ROUND_OFF)
    np.testing.assert_allclose(np.diag(p.inertia), [0.16 - 0.0046, 0.16 - 0.0046, 0.16], atol=ROUND_OFF)
    np.testing.assert_array_equal(p.added_mass, [5.5, 12.7, 14.57, 0.12, 0.12, 0.12])
    np.testing.assert_array_equal(p.linear_damping, [4.03, 6.22, 5.18, 0.07, 0.07, 0.07])
    np.testing.assert_array_equal(p.quadratic_damping, [18.18, 21.66, 36.99, 1.55, 1.55, 1.55])
    np.testing.assert_array_equal(preset.r_g, [0.0, 0.0, 0.02])
    assert preset.provenance["buoyancy"].status == "derived"


@pytest.mark.parametrize("name", ["bluerov2-heavy-wu2018", "bluerov2-heavy-benzon2022"])
def test_heavy_thrusters_reproduce_the_spec07_matrix(name: str) -> None:
    """Reference: spec 07's configuration matrix (about the thesis' body origin, to its printed digits, column
    signs kept). The wu2018 preset is loaded about its CoM, so its positions are moved back by +r_g first."""
    preset = load_preset(name)
    assert [t.name for t in preset.thrusters] == [f"t{k}" for k in range(1, 9)]
    _assert_matches_printed(_column_matrix(preset, shift=preset.r_g), SPEC07_MATRIX)
    for t in preset.thrusters:
        assert isinstance(t.model, PropellerMap) and t.model.reverse_ratio == 0.7


def test_wu2018_thruster_moments_are_about_the_com() -> None:
    """Reference: hand-computed: moving the origin 0.02 m down raises every thruster by 0.02 m in the new
    frame, so the horizontal thrusters' roll/pitch arms shrink from 0.085 to 0.065 m (K = 0.065/sqrt 2)."""
    B = _column_matrix(load_preset("bluerov2-heavy-wu2018"))
    assert B[3, 0] == pytest.approx(0.065 / np.sqrt(2), rel=1e-12)
    assert B[4, 0] == pytest.approx(0.065 / np.sqrt(2), rel=1e-12)


def test_benzon2022_is_spec07_item3_and_says_verify() -> None:
    """Reference: spec 07 item 3 ('as reproduced elsewhere; verify before relying on it')."""
    preset = load_preset("bluerov2-heavy-benzon2022")
    p = preset.params
    assert (p.mass, p.volume) == (13.5, 0.0134)
    np.testing.assert_array_equal(p.r_b, [0.0, 0.0, -0.01])
    np.testing.assert_array_equal(np.diag(p.inertia), [0.26, 0.23, 0.37])
    np.testing.assert_array_equal(p.added_mass, [6.3567, 7.1206, 18.6863, 0.1858, 0.1348, 0.2215])
    np.testing.assert_array_equal(p.linear_damping, [13.7, 0, 33.0, 0, 0.8, 0])
    np.testing.assert_array_equal(p.quadratic_damping, [141, 217, 190, 1.192, 0.470, 1.500])
    assert "verify before relying on it" in preset.description
    assert any("verify before relying on it" in s for s in preset.sources)
