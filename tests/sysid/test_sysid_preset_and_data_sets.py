"""The loop closes: identified coefficients written as a preset that murkit's preset loader accepts with the
values and provenance intended; and the shipped data sets are exactly what their documented command makes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.params.preset import preset_from_dict, read_yaml
from murkit.sysid import synthetic as S
from murkit.sysid.extrapolate import MEASURED, Coefficient, extrapolate_unmeasured
from murkit.sysid.preset_writer import drag_preset, preset_text, thruster_preset

DATA_DIR = Path(S.__file__).parent / "data"
PRESET_RTOL = 5e-6
"""Presets carry 6 significant digits (half a unit of the last one)."""


def _coef(name: str, value: float) -> Coefficient:
    return Coefficient(
        name=name, value=value, ci_low=0.9 * value, ci_high=1.1 * value, status=MEASURED, source="fit"
    )


def test_drag_preset_round_trips_through_the_preset_loader() -> None:
    """Measured surge/heave/pitch and ratio-derived sway/roll/yaw on the bluerov-tank base: the loaded preset has
    exactly those damping values, 'measured' / 'derived' (rule added-mass-ratio) tags, and the base's mass."""
    measured = {c.name: c for c in (_coef("X_uabsu", 35.0), _coef("X_u", 0.0), _coef("Z_wabsw", 74.0),
                                     _coef("Z_w", 0.2), _coef("M_qabsq", 0.027), _coef("M_q", 0.287))}  # fmt: skip
    base_added_mass = np.array([2.6, 18.5, 13.3, 0.054, 0.0173, 0.28])
    derived, _ = extrapolate_unmeasured(measured, base_added_mass)
    data = drag_preset("bluerov-tank", {**measured, **derived}, name="mine", description="d", source_line="s")
    preset = preset_from_dict(read_yaml(preset_text(data, ["header"])), require_version=True)
    assert preset.name == "mine" and preset.params.mass == pytest.approx(11.4)
    np.testing.assert_allclose(preset.params.quadratic_damping[[0, 2, 4]], [35.0, 74.0, 0.027])
    np.testing.assert_allclose(preset.params.quadratic_damping[1], 18.5 / 13.3 * 74.0, rtol=PRESET_RTOL)
    np.testing.assert_allclose(preset.params.linear_damping[5], 0.28 / 0.0173 * 0.287, rtol=PRESET_RTOL)
    assert preset.provenance["quadratic_damping.surge"].status == "measured"
    assert preset.provenance["quadratic_damping.yaw"].status == "derived"
    assert preset.provenance["quadratic_damping.yaw"].rule == "added-mass-ratio"
    assert "[" in preset.provenance["quadratic_damping.heave"].source  # the interval is in the source text


def test_thruster_preset_replaces_the_model_of_every_thruster() -> None:
    """A pwm-static model on the sphere-thruster base: the loaded thrusters carry the identified K_L, K_Q."""
    model = {"type": "pwm-static", "K_L": 0.03, "K_Q": 2.5e-4, "status": "measured", "source": "fit"}
    data = thruster_preset("sphere-thruster", model, name="t", description="d", source_line="s")
    preset = preset_from_dict(read_yaml(preset_text(data)), require_version=True)
    (thr,) = preset.thrusters
    assert thr.model.K_L == pytest.approx(0.03) and thr.model.K_Q == pytest.approx(2.5e-4)  # type: ignore[union-attr]


def test_shipped_data_sets_are_reproduced_by_the_documented_command(tmp_path: Path) -> None:
    """``python -m murkit.sysid.synthetic --out DIR`` with the documented seeds rewrites the shipped files byte
    for byte."""
    assert S.main(["--out", str(tmp_path)]) == 0
    for name in S.FILES.values():
        assert (tmp_path / name).read_bytes() == (DATA_DIR / name).read_bytes(), name


def test_synthetic_rig_split_sums_to_the_true_force() -> None:
    """Noise-free tow: f_m1 + f_m2 - f_m3 cos(phi) on the plateau equals table P4 drag + P6 bracket drag."""
    table = S.towing_dataset("heave", noise=None, anomalies=False, speeds=[0.5], repeats=1)
    plateau = (table["t"] > 4.0) & (table["t"] < 9.0)
    total = table["f_m1"] + table["f_m2"] - table["f_m3"] * np.cos(np.deg2rad(table["phi_deg"]))
    c1, c2 = S.P4_DRAG["heave"]
    np.testing.assert_allclose(total[plateau], c1 * 0.25 + c2 * 0.5 + 25.06 * 0.25 + 4 * 0.5, rtol=1e-12)
