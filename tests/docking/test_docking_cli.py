"""``murkit dock``: result folder of spec 00 / issue 5, and exit status 2 for bad scenarios (subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from murkit.results import MODULE_FIELDS, read_csv

P7 = Path("examples/docking-p7.yaml").resolve()


def _murkit(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_dock_writes_the_result_folder(tmp_path: Path) -> None:
    """P7 shortened by the scenario override (4 samples, 2 rounds: only the files are checked here): exit 0,
    every file present with the contract's columns, summary with the report keys."""
    out = tmp_path / "res"
    proc = _murkit(
        "dock", str(P7), "--samples", "4", "--set", "controller.rounds=2", "--out", str(out), cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    for name in (
        "trajectory.csv",
        "bearings.csv",
        "multipliers.csv",
        "solver.csv",
        "inputs.csv",
        "summary.json",
    ):
        assert (out / name).is_file(), name
    for png in ("trajectories.png", "bearings.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    traj = read_csv(out / "trajectory.csv")
    assert list(traj) == ["t"] + [f"{v}.{f}" for v in ("v1", "v2") for f in MODULE_FIELDS]
    assert traj["t"].size == 5 and traj["t"][1] == pytest.approx(0.05)
    assert traj["v1.x"][0] == 4.0 and traj["v1.y"][0] == 3.0 and traj["v1.yaw"][0] == -0.2
    assert all(traj[f"v2.{f}"][0] == 0.0 for f in ("z", "roll", "pitch", "w", "p", "q"))
    bear = read_csv(out / "bearings.csv")
    cams = ("v1.front", "v1.port", "v2.starboard")
    assert list(bear) == ["t"] + [f"{c}.{k}" for c in cams for k in ("bearing", "limit_lo", "limit_hi")]
    solver = read_csv(out / "solver.csv")
    assert {"v1.solve_time.r0", "v1.solve_time.r1", "v2.fallback", "bits.r0", "bits.r1"} <= set(solver)
    assert "v1-v2.mu_N" in read_csv(out / "multipliers.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "dock" and summary["docking_time"] == "not docked"
    assert summary["modules"] == {"v1": {"size": [0.46, 0.34, 0.25]}, "v2": {"size": [0.46, 0.34, 0.25]}}
    assert summary["objects"] == {"O_A": [6.1, 3.0]}
    assert {c["name"] for c in summary["cameras"]} == {"front", "port", "starboard"}
    assert summary["events"] == [] and summary["fallbacks"] == 0
    assert set(summary["bearings"]) == set(cams) and "v1.O_A" in summary["distance_to_object"]
    # the same folder again is refused (exit 2, nothing clobbered)
    again = _murkit("dock", str(P7), "--samples", "1", "--out", str(out), cwd=tmp_path)
    assert again.returncode == 2 and "already exists" in again.stderr


BAD = {
    "unknown key": (("controller:\n", "controller:\n  kapa: 30\n"), "controller.kapa"),
    "wrong type": (("dt: 0.05", "dt: fast"), "controller.dt"),
    "1e3 is a number": (("samples: 800", "samples: 1e3"), "simulation.samples"),
    "missing version": (("murkit: 1\n", ""), "murkit"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_scenario_exits_2_naming_file_and_key(tmp_path: Path, case: str) -> None:
    """Exit status 2 and a one-paragraph message naming the file and the key, no traceback. For ``1e3`` the
    message shows the value read as the number 1000.0 (refused only because samples must be an integer)."""
    (old, new), key = BAD[case]
    text = P7.read_text()
    assert old in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(old, new, 1))
    proc = _murkit("dock", str(bad), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert proc.returncode == 2
    assert "bad.yaml" in proc.stderr and key in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    if case == "1e3 is a number":
        assert "1000.0" in proc.stderr
