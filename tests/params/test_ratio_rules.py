"""The spec-01 damping rules against the tables they produced, and against the physics they encode.

Rounding tolerance. Spec tables print each number to a few digits, so a tabulated ``0.0173`` stands for any
value in ``[0.01725, 0.01735]`` (half a unit in the last printed digit). A rule *reproduces* a tabulated
entry when the interval of the rule's output over its rounded inputs (interval arithmetic; every rule is
monotone in each input) overlaps the entry's own rounding interval. That is the widest tolerance the rounding
allows and no wider.

Findings (reported, not loosened):

- Table P4 (spec 06): sway ``Y_|v|v = 103.25``, ``Y_v = 0.26`` (from heave), roll ``K_p = 0.895`` and yaw
  ``N_r = 4.64`` (from pitch) reproduce by the added-mass-ratio rule; ``N_r`` also by the yaw-from-roll rule.
  Roll ``K_|p|p = 0.084`` and yaw ``N_|r|r = 0.43`` do NOT reproduce from the table's pitch entry
  ``M_|q|q = 0.028`` (they give 0.0874 and 0.453, both outside rounding); they do from the pitch fit
  ``M_|q|q = 0.027`` that spec 03 (item 4) reports, so the table was evidently extrapolated before the pitch
  entry was rounded to 0.028.
- Table P2: the translational linear entries reproduce ``D_L = 0.16 D_Q``; the roll and pitch linear entries
  (0.05, 0.0353) do NOT follow from the table's zeta = 0.02 by the spec-01 damping-ratio rule with the
  restoring stiffness ``B BG_z`` (the rule gives 0.0177 and 0.0185). The preset keeps them as tabulated.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from decimal import Decimal

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.dynamics.fossen import restoring_force
from murkit.kinematics.rotations import R_from_euler
from murkit.params import ratio_rules as rr
from murkit.params.preset import SHIPPED_PRESETS, load_preset
from murkit.params.vehicle import DOF_NAMES, Environment, ModuleParams

Interval = tuple[float, float]


def tab(text: str) -> Interval:
    """Rounding interval of a number printed as ``text`` (half a unit in its last printed digit)."""
    d = Decimal(text)
    half = Decimal(1).scaleb(d.as_tuple().exponent) / 2  # type: ignore[arg-type]
    return float(d - half), float(d + half)


def from_float(x: float) -> Interval:
    """Rounding interval of a float as typed into a preset file (its shortest repr is what was typed)."""
    return tab(repr(float(x)))


def image(f: Callable[..., float], inputs: Sequence[Interval]) -> Interval:
    """Range of a rule monotone in each input over the input intervals (evaluated at the corners)."""
    values = [f(*corner) for corner in itertools.product(*inputs)]
    return min(values), max(values)


def overlaps(a: Interval, b: Interval) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


# Spec 06 table P4, typed from the spec (columns: added mass, quadratic, linear).
P4 = {
    "surge": ("2.6", "34.96", "0"),
    "sway": ("18.5", "103.25", "0.26"),
    "heave": ("13.3", "74.23", "0.19"),
    "roll": ("0.054", "0.084", "0.895"),
    "pitch": ("0.0173", "0.028", "0.287"),
    "yaw": ("0.28", "0.43", "4.64"),
}
AM, QUAD, LIN = 0, 1, 2
#: Spec 03 item 4: the pitch fit of the same tank campaign, ``0.027 |q| q + 0.287 q``.
PITCH_FIT_QUADRATIC = "0.027"


def p4(axis: str, column: int) -> Interval:
    return tab(P4[axis][column])


@pytest.mark.parametrize(
    ("target", "column", "reference"),
    [("sway", QUAD, "heave"), ("sway", LIN, "heave"), ("roll", LIN, "pitch"), ("yaw", LIN, "pitch")],
)
def test_p4_entries_reproduce_by_added_mass_ratio(target: str, column: int, reference: str) -> None:
    """Reference: spec 06 table P4 (spec 01 says its sway, roll, yaw entries came from the ratio rules)."""
    rule = image(rr.added_mass_ratio, [p4(target, AM), p4(reference, AM), p4(reference, column)])
    assert overlaps(rule, p4(target, column)), (rule, P4[target][column])


def test_p4_yaw_linear_also_reproduces_by_yaw_from_roll() -> None:
    """Reference: table P4: ``N_r = (K_p / K_|p|p) N_|r|r`` = 4.58 +- rounding contains the tabulated 4.64."""
    rule = image(rr.yaw_linear_from_roll, [p4("roll", LIN), p4("roll", QUAD), p4("yaw", QUAD)])
    assert overlaps(rule, p4("yaw", LIN)), rule


@pytest.mark.parametrize("target", ["roll", "yaw"])
def test_p4_roll_and_yaw_quadratic_need_the_spec03_pitch_fit(target: str) -> None:
    """Reference: table P4 and spec 03 item 4. K_|p|p = 0.084 and N_|r|r = 0.43 do not reproduce from the
    table's M_|q|q = 0.028 within rounding (a finding, reported); they do from the fit's 0.027."""
    from_table = image(rr.added_mass_ratio, [p4(target, AM), p4("pitch", AM), p4("pitch", QUAD)])
    from_fit = image(rr.added_mass_ratio, [p4(target, AM), p4("pitch", AM), tab(PITCH_FIT_QUADRATIC)])
    assert not overlaps(from_table, p4(target, QUAD)), from_table
    assert overlaps(from_fit, p4(target, QUAD)), from_fit


def test_extrapolate_by_added_mass_fills_p4_from_heave_and_pitch() -> None:
    """Reference: table P4 (with the spec-03 pitch fit 0.027): the vector form fills sway, roll and yaw of
    both damping vectors, leaves the measured axes alone, and lands inside each entry's rounding interval
    widened by the inputs' rounding (relative widths of at most 2 % per input: 5 % in all)."""
    tolerance = 0.05
    ma = np.array([float(P4[a][AM]) for a in DOF_NAMES])
    quad = np.array([float(P4[a][QUAD]) for a in DOF_NAMES])
    quad[DOF_NAMES.index("pitch")] = float(PITCH_FIT_QUADRATIC)
    lin = np.array([float(P4[a][LIN]) for a in DOF_NAMES])
    lin_in, quad_in = lin.copy(), quad.copy()
    for i in (1, 3, 5):  # wipe the extrapolated axes: the function must fill them
        lin_in[i] = quad_in[i] = 0.0
    lin_out, quad_out = rr.extrapolate_by_added_mass(ma, lin_in, quad_in)
    for i in (0, 2, 4):
        assert lin_out[i] == lin[i] and quad_out[i] == quad[i]
    np.testing.assert_allclose(lin_out[[1, 3, 5]], lin[[1, 3, 5]], rtol=tolerance)
    np.testing.assert_allclose(quad_out[[1, 3, 5]], quad[[1, 3, 5]], rtol=tolerance)


@pytest.mark.parametrize("axis", ["surge", "sway", "heave"])
def test_p2_translational_linear_is_016_of_quadratic(axis: str) -> None:
    """Reference: spec 06 table P2 (0.61, 3, 1.9 against 3.8, 18.9, 12.1): D_L = 0.16 D_Q within rounding."""
    table = {"surge": ("3.8", "0.61"), "sway": ("18.9", "3"), "heave": ("12.1", "1.9")}
    quad, lin = table[axis]
    assert overlaps(image(rr.linear_from_quadratic, [tab(quad)]), tab(lin))


def test_p2_rotational_linear_does_not_follow_from_zeta() -> None:
    """Reference: table P2 (m = 14.3, Ixx = 0.13, Iyy = 0.16, added 0.0074, 0.0317, zeta = 0.02, BG_z 0.0114).

    A reported finding: the spec-01 damping-ratio rule gives 0.0177 (roll) and 0.0185 (pitch), not the
    tabulated 0.05 and 0.0353, so the sphere-thruster preset keeps those entries as tabulated ('measured'),
    not as 'derived'.
    """
    stiffness = 14.3 * 9.81 * 0.0114  # B BG_z with B = W (neutral), N m/rad
    roll = rr.rotational_linear_from_damping_ratio(0.02, 0.13, 0.0074, stiffness)
    pitch = rr.rotational_linear_from_damping_ratio(0.02, 0.16, 0.0317, stiffness)
    assert roll == pytest.approx(2 * 0.02 * 0.13 * np.sqrt(stiffness / 0.1374), rel=1e-12)
    assert not overlaps((roll, roll), tab("0.05")) and not overlaps((pitch, pitch), tab("0.0353"))
    preset = load_preset("sphere-thruster")
    for axis in ("roll", "pitch"):
        assert preset.provenance[f"linear_damping.{axis}"].status != "derived"


@pytest.mark.parametrize("added_inertia", [0.0, 0.05])
def test_damping_ratio_rule_against_oscillator_eigenvalues(added_inertia: float) -> None:
    """Reference: the free oscillator ``(m + m_a) th'' + D th' + r th = 0`` has damping ratio
    ``-Re(lambda)/|lambda|``. With D from the spec-01 rule that ratio is ``zeta m / (m + m_a)``: exactly
    zeta without added inertia (the rule's form puts the rigid inertia in front)."""
    zeta, inertia, stiffness = 0.05, 0.2, 3.0
    D = rr.rotational_linear_from_damping_ratio(zeta, inertia, added_inertia, stiffness)
    total = inertia + added_inertia
    lam = np.linalg.eigvals(np.array([[0.0, 1.0], [-stiffness / total, -D / total]]))[0]
    assert -lam.real / abs(lam) == pytest.approx(zeta * inertia / total, rel=1e-12)


def test_restoring_stiffness_matches_linearised_restoring_force() -> None:
    """Reference: an independent implementation: the derivative of murkit.dynamics' full restoring vector
    g(eta) (spec 01) at level attitude, by central differences in roll and pitch (step 1e-6 rad: truncation
    error ~1e-12 relative, below the 1e-6 asserted)."""
    params = ModuleParams(
        mass=11.4, inertia=np.array([0.21, 0.245, 0.245]), r_b=np.array([0.0, 0.0, -0.1]), volume=0.0115
    )
    env = Environment()
    W, B = params.weight(env), params.buoyancy(env)
    h = 1e-6

    def g(roll: float, pitch: float) -> np.ndarray:
        return np.asarray(restoring_force(NUMPY, R_from_euler(NUMPY, roll, pitch, 0.0), W, B, params.r_b))

    k_roll = (g(h, 0.0)[3] - g(-h, 0.0)[3]) / (2 * h)
    k_pitch = (g(0.0, h)[4] - g(0.0, -h)[4]) / (2 * h)
    assert rr.restoring_stiffness(params, env) == pytest.approx((k_roll, k_pitch), rel=1e-6)
    assert k_roll > 0.0  # CoB above the CoM: self-righting


def test_value_by_rule_refuses_entries_a_rule_does_not_give() -> None:
    """Reference: spec 01 defines linear-from-quadratic for translation and the ratio rules for sway, roll
    and yaw only; asking for anything else is a programming error (ValueError)."""
    params = load_preset("bluerov-tank").params
    with pytest.raises(ValueError):
        rr.value_by_rule(rr.RULE_LINEAR_FROM_QUADRATIC, "linear_damping", "roll", params)
    with pytest.raises(ValueError):
        rr.value_by_rule(rr.RULE_ADDED_MASS_RATIO, "quadratic_damping", "surge", params)
    with pytest.raises(ValueError):
        rr.value_by_rule("made-up", "linear_damping", "yaw", params)


# --- every 'derived' tag of every shipped preset ------------------------------------------------------------

#: Derived entries that do not reproduce from the preset's own (tabulated) inputs: see the module docstring.
KNOWN_NON_REPRODUCING = {
    ("bluerov-tank", "quadratic_damping", "roll"),
    ("bluerov-tank", "quadratic_damping", "yaw"),
}


def _rule_inputs(rule: str, key: str, axis: str, p: ModuleParams) -> tuple[Callable[..., float], list[float]]:
    i = DOF_NAMES.index(axis)
    vec = getattr(p, key)
    if rule == rr.RULE_LINEAR_FROM_QUADRATIC:
        return rr.linear_from_quadratic, [p.quadratic_damping[i]]
    if rule == rr.RULE_YAW_FROM_ROLL:
        return rr.yaw_linear_from_roll, [p.linear_damping[3], p.quadratic_damping[3], p.quadratic_damping[5]]
    j = DOF_NAMES.index(rr.ADDED_MASS_REFERENCE_AXIS[axis])
    return rr.added_mass_ratio, [p.added_mass[i], p.added_mass[j], vec[j]]


@pytest.mark.parametrize("name", SHIPPED_PRESETS)
def test_every_derived_damping_entry_reproduces_by_its_rule(name: str) -> None:
    """Reference: each preset's own tabulated inputs; a damping entry tagged 'derived' by a spec-01 rule must
    come out of that rule within rounding (module docstring), except the two reported P4 entries, which must
    still fail (so the exception list cannot go stale)."""
    preset = load_preset(name)
    for key in ("linear_damping", "quadratic_damping"):
        for axis in DOF_NAMES:
            prov = preset.provenance[f"{key}.{axis}"]
            if prov.status != "derived":
                continue
            assert prov.rule in rr.RULE_NAMES, (
                f"{name} {key}.{axis}: rule {prov.rule!r} is not a spec-01 rule"
            )
            f, inputs = _rule_inputs(prov.rule, key, axis, preset.params)
            rule = image(f, [from_float(x) for x in inputs])
            target = from_float(getattr(preset.params, key)[DOF_NAMES.index(axis)])
            assert rr.value_by_rule(prov.rule, key, axis, preset.params) == pytest.approx(f(*inputs))  # type: ignore[arg-type]
            expected = (name, key, axis) not in KNOWN_NON_REPRODUCING
            assert overlaps(rule, target) is expected, (name, key, axis, rule, target)
