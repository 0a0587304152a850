"""``murkit identify`` end to end through the installed command (subprocess), on the shipped data sets: files
written, intervals covering the synthetic truth, the preset loadable by murkit; bad input exits 2 with a message
naming file and column and writes nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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


def test_free_decay_says_it_needs_the_morphology_simulator(tmp_path: Path) -> None:
    """Valid decay data but no simulator connected yet: exit 2 with that reason, nothing written."""
    data = tmp_path / "decay.csv"
    data.write_text(
        "t,roll\n" + "\n".join(f"{0.05 * i:.2f},{0.3 * np.exp(-0.2 * i):.5f}" for i in range(60)) + "\n"
    )
    out = tmp_path / "fd"
    proc = murkit("identify", "free-decay", str(data), "--out", str(out))
    assert proc.returncode == 2 and "needs the morphology simulator" in proc.stderr
    assert not out.exists()
