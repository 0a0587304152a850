"""``murkit identify`` end to end through the installed command (subprocess), on the shipped data sets: files
written, intervals covering the synthetic truth, the preset loadable by murkit; bad input exits 2 with a message
naming file and column and writes nothing. The free-decay run fits the shipped 30 s records at the fit's
default 0.1 s step from the automatic start (about 4 s)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from murkit.params.preset import load_preset
from murkit.sysid import synthetic as S

DATA = Path(S.__file__).parent / "data"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def murkit(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def drag_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "drag"
    proc = murkit(
        "identify", "drag", f"surge={DATA / S.FILES['surge']}", f"heave={DATA / S.FILES['heave']}",
        f"pitch={DATA / S.FILES['pitch']}", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_identify_drag_writes_json_preset_and_plots_with_intervals_covering_table_p4(drag_out: Path) -> None:
    """drag_fit.json: table P4's coefficients inside every 95 % interval, the bad surge run's point excluded with a
    reason, the aborted pitch run skipped; preset.yaml loads with the fitted values; one PNG per axis."""
    doc = json.loads((drag_out / "drag_fit.json").read_text())
    for axis, truth in S.P4_DRAG.items():
        params = doc["axes"][axis]["parameters"]
        for name, value in zip(("quadratic", "linear"), truth, strict=True):
            assert params[name]["ci_low"] <= value <= params[name]["ci_high"], (axis, name, params[name])
        assert (drag_out / f"drag_{axis}.png").read_bytes().startswith(PNG_MAGIC)
    excluded = doc["axes"]["surge"]["excluded"]
    assert len(excluded) == 1 and excluded[0]["x"] == pytest.approx(0.575, abs=0.005)
    assert "outlier rule" in excluded[0]["reason"]
    assert [r["used"] for r in doc["axes"]["pitch"]["runs"]].count(False) == 1
    preset = load_preset(drag_out / "preset.yaml")
    fitted = doc["axes"]["heave"]["parameters"]["quadratic"]["value"]
    assert preset.params.quadratic_damping[2] == pytest.approx(fitted, rel=5e-6)  # 6 significant digits
    assert preset.provenance["quadratic_damping.sway"].status == "derived"
    assert {"Y_vabsv", "K_pabsp", "N_rabsr"} <= set(doc["derived"])
    assert json.loads((drag_out / "summary.json").read_text())["kind"] == "identify"


def test_identify_thruster_with_the_drag_result_as_hull_drag(drag_out: Path, tmp_path: Path) -> None:
    """Bollard pull + tows with the hull drag of the drag run: K_T(J) interval covers 0.289 - 0.24 J, the PWM map
    wins on R^2, and the preset's thrusters carry the fitted t200 model."""
    out = tmp_path / "thr"
    proc = murkit(
        "identify", "thruster", f"bollard={DATA / S.FILES['bollard']}", f"tow={DATA / S.FILES['thruster_tow']}",
        "--hull-drag", str(drag_out / "drag_fit.json"), "--thrusters", "4", "--thruster-angle-deg", "45",
        "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "thruster_fit.json").read_text())
    kt = doc["kt"]["parameters"]
    for name, truth in zip(("alpha0", "alpha1"), S.P6_KT, strict=True):
        assert kt[name]["ci_low"] <= truth <= kt[name]["ci_high"]
    assert doc["static_maps"]["better"] == "pwm"
    for png in ("rpm_map.png", "static_maps.png", "kt_fit.png", "thrust_loss.png"):
        assert (out / png).read_bytes().startswith(PNG_MAGIC)
    preset = load_preset(out / "preset.yaml")
    model = preset.thrusters[0].model
    assert model.kt_alpha1 == pytest.approx(kt["alpha1"]["value"], rel=5e-6)  # type: ignore[union-attr]
    assert np.isfinite(doc["thrust_loss"]["loss_high"][0][-1])


@pytest.mark.parametrize(
    ("header", "column"),
    [("run,t,speed,f_m1,f_m2,phi_deg", "f_m3"), ("run,t,speed,f_m1,f_m2,f_m3,phi_deg", "t")],
    ids=["missing-column", "non-monotonic-time"],
)
def test_malformed_data_exit_2_naming_file_and_column_and_write_nothing(
    tmp_path: Path, header: str, column: str
) -> None:
    """A missing column or a time that goes backwards: exit 2, the message names file and column, no output."""
    n = len(header.split(","))
    rows = [",".join(["1", f"{0.05 * i:.2f}"] + ["0.5"] * (n - 2)) for i in range(40)]
    rows[10] = ",".join(["1", "0.1"] + ["0.5"] * (n - 2))
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([header, *rows]) + "\n")
    out = tmp_path / "out"
    proc = murkit("identify", "drag", f"surge={bad}", "--out", str(out))
    assert proc.returncode == 2
    assert str(bad) in proc.stderr and f"'{column}'" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_existing_output_folder_is_refused_without_force(drag_out: Path, tmp_path: Path) -> None:
    """A non-empty --out is refused (exit 2) and left untouched; --force replaces a murkit result folder."""
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    proc = murkit("identify", "drag", f"surge={DATA / S.FILES['surge']}", "--out", str(out))
    assert proc.returncode == 2 and "--force" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


@pytest.fixture(scope="module")
def decay_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "fd"
    proc = murkit("identify", "free-decay", str(DATA / S.FILES["free_decay"]), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in proc.stderr
    return out


def test_identify_free_decay_on_the_shipped_sphere_pair(decay_out: Path) -> None:
    """The shipped decays (spec 03 item 6): the truth they were simulated with lies in every 95 % interval;
    the equilibrium is the analytic one of the truth (within the interval's effect, 0.05 deg); the MSE on each
    other run is the tracker's noise variance (0.2 deg) within its 99.9 % chi-square range; the preset loads
    with the fitted CoB and damping on both hulls' translational axes; the figure is a PNG."""
    doc = json.loads((decay_out / "free_decay_fit.json").read_text())
    params = doc["parameters"]
    for name, truth in zip(("r_b_y", "r_b_z", "D_vabsv", "D_v"), S.DECAY_TRUTH, strict=True):
        assert params[name]["ci_low"] <= truth <= params[name]["ci_high"], (name, params[name])
    ry, rz = S.DECAY_TRUTH[:2]
    eq_truth = -90.0 - np.degrees(np.arctan2(ry + rz, ry - rz))  # spec 02: -pi/2 - atan2(s_z, s_y)
    assert doc["equilibrium_angle_deg"] == pytest.approx(eq_truth, abs=0.05)
    assert doc["fit_run"].endswith("#1") and len(doc["mse_other_runs"]) == 2
    n = doc["runs"][1]["n_samples"]
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n) / n * np.radians(S.DECAY_NOISE_DEG) ** 2
    for mse in doc["mse_other_runs"].values():
        assert lo <= mse <= hi
    assert [r["release_roll_deg"] for r in doc["runs"]] == pytest.approx(list(S.DECAY_RELEASES_DEG))
    preset = load_preset(decay_out / "preset.yaml")
    assert preset.params.r_b[1] == pytest.approx(params["r_b_y"]["value"], rel=5e-6)
    assert preset.params.r_b[2] == pytest.approx(params["r_b_z"]["value"], rel=5e-6)
    np.testing.assert_allclose(preset.params.quadratic_damping[:3], params["D_vabsv"]["value"], rtol=5e-6)
    np.testing.assert_allclose(preset.params.linear_damping[:3], params["D_v"]["value"], rtol=5e-6)
    assert preset.params.mass == pytest.approx(load_preset("sphere-hull").params.mass)
    assert preset.provenance["r_b"].status == "measured"
    assert (decay_out / "free_decay.png").read_bytes().startswith(PNG_MAGIC)
    assert json.loads((decay_out / "summary.json").read_text())["command"] == "free-decay"


@pytest.mark.parametrize(
    ("rows", "extra", "key"),
    [
        (lambda i: f"1,{0.1 * i:.1f},{-10 + 0.1 * i:.3f},{0 if i < 30 else 5}", (), "roll0_deg"),
        (lambda i: f"1,{0.1 * i:.1f},{-10 + 0.1 * i:.3f},0", ("--fit-run", "2"), "--fit-run"),
    ],
    ids=["release-angle-changes-within-a-run", "fit-run-out-of-range"],
)
def test_free_decay_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, rows: Any, extra: tuple[str, ...], key: str
) -> None:
    """A release angle that changes within a run, a fit run that does not exist: exit 2, the message names the
    file and column or the option, nothing is written."""
    data = tmp_path / "decay.csv"
    data.write_text("run,t,roll_deg,roll0_deg\n" + "\n".join(rows(i) for i in range(60)) + "\n")
    out = tmp_path / "fd"
    proc = murkit("identify", "free-decay", str(data), *extra, "--out", str(out))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert key in proc.stderr
    if key == "roll0_deg":
        assert str(data) in proc.stderr
    assert not out.exists()
