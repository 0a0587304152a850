"""Ratio-rule extrapolation to unmeasured axes (spec 01): table P4's sway, roll and yaw entries recomputed from
its measured axes and added masses."""

from __future__ import annotations

import math

import pytest

from murkit.sysid.extrapolate import (
    DERIVED,
    MEASURED,
    Coefficient,
    extrapolate_unmeasured,
    linear_from_damping_ratio,
    linear_from_quadratic,
    yaw_linear_from_roll,
)

P4_ADDED_MASS = [2.6, 18.5, 13.3, 0.054, 0.0173, 0.28]
"""Table P4 added masses (surge ... yaw)."""
P4_DERIVED = {"Y_vabsv": 103.25, "Y_v": 0.26, "K_pabsp": 0.084, "K_p": 0.895, "N_rabsr": 0.43, "N_r": 4.64}
"""Table P4's sway, roll and yaw entries."""
TABLE_DIGIT = {"Y_vabsv": 0.01, "Y_v": 0.01, "K_pabsp": 0.001, "K_p": 0.001, "N_rabsr": 0.01, "N_r": 0.01}
"""One unit of each entry's last printed digit: the table truncates (4.645 is printed 4.64), so a recomputed
value must lie within one unit of it."""


def _measured(name: str, value: float, half: float = 0.0) -> Coefficient:
    return Coefficient(
        name=name, value=value, ci_low=value - half, ci_high=value + half, status=MEASURED, source="t"
    )


def test_table_p4_sway_roll_yaw_follow_from_heave_and_the_pitch_fit() -> None:
    """Heave (74.23, 0.19) and the spec-03 pitch fit (0.027, 0.287) with table P4's added masses reproduce the
    table's sway, roll and yaw entries to within their last digit."""
    known = {c.name: c for c in (_measured("Z_wabsw", 74.23), _measured("Z_w", 0.19),
                                  _measured("M_qabsq", 0.027), _measured("M_q", 0.287))}  # fmt: skip
    derived, skipped = extrapolate_unmeasured(known, P4_ADDED_MASS)
    assert not [s for s in skipped if s.split(":")[0] in P4_DERIVED]
    for name, table in P4_DERIVED.items():
        assert derived[name].status == DERIVED
        assert abs(derived[name].value - table) <= TABLE_DIGIT[name] + 1e-12, (name, derived[name].value)


def test_intervals_scale_with_the_ratio_and_missing_sources_are_reported() -> None:
    """K_|p|p's interval is (K_pdot / M_qdot) times M_|q|q's; without heave, sway is skipped with a reason."""
    derived, skipped = extrapolate_unmeasured({"M_qabsq": _measured("M_qabsq", 0.027, 0.005)}, P4_ADDED_MASS)
    ratio = 0.054 / 0.0173
    assert derived["K_pabsp"].ci_low == pytest.approx(ratio * 0.022)
    assert derived["K_pabsp"].ci_high == pytest.approx(ratio * 0.032)
    assert any(s.startswith("Y_vabsv") and "Z_wabsw" in s for s in skipped)
    assert "K_pdot / M_qdot" in derived["K_pabsp"].source


def test_measured_values_are_not_overwritten() -> None:
    """A measured sway coefficient stays as measured: rules fill only unmeasured axes."""
    known = {"Z_wabsw": _measured("Z_wabsw", 74.23), "Y_vabsv": _measured("Y_vabsv", 90.0)}
    derived, _ = extrapolate_unmeasured(known, P4_ADDED_MASS)
    assert "Y_vabsv" not in derived


def test_other_spec01_rules_hand_cases() -> None:
    """D_L = 0.16 D_Q; D_L = 2 zeta m sqrt(r / (m + m_a)); N_r = (K_p / K_|p|p) N_|r|r (hand computations)."""
    assert linear_from_quadratic(3.8) == pytest.approx(0.608)
    assert linear_from_damping_ratio(0.02, 0.13, 0.0074, 1.6) == pytest.approx(
        2 * 0.02 * 0.13 * math.sqrt(1.6 / 0.1374)
    )
    assert yaw_linear_from_roll(0.895, 0.084, 0.43) == pytest.approx(0.895 / 0.084 * 0.43)
