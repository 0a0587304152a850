"""``murkit dock`` on a target morphology: the formation timeline in the console, summary.json and
formation.png; refusals with exit status 2 (subprocess; issue 18, build item 1 "murkit dock writes the
formation timeline")."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FAST = ["--set", "controller.dt=0.1", "--set", "controller.horizon=15", "--set", "controller.rounds=3"]
"""The fast configuration of tests/docking/test_morphology_assembly.py (same 1.5 s of prediction)."""


def _murkit(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_dock_writes_the_formation_timeline(tmp_path: Path) -> None:
    """Three vehicles into a chain: both pairs captured and welded, listed in time order in the console and
    in summary.json; the smallest hull gap of v1 and v3 (not a pair) is the run's min_clearance and is not
    negative (their hulls never overlap); formation.png written."""
    out = tmp_path / "chain"
    proc = _murkit("dock", str(EXAMPLES / "docking-chain3.yaml"), *FAST, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "v1.back-v2.front: captured at t =" in proc.stdout
    assert "v2.back-v3.front: captured at t =" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    formation = summary["formation"]
    assert {row["pair"] for row in formation} == {"v1.back-v2.front", "v2.back-v3.front"}
    times = [row["t"] for row in formation]
    assert times == sorted(times) and all(row["welded"] for row in formation)
    assert summary["docked"] and summary["docking_time"] == max(times)
    assert [e["between"] for e in summary["events"]] == [row["between"] for row in formation]
    assert summary["min_clearance"] == summary["hull_gaps"]["v1~v3"] >= 0.0
    assert (out / "formation.png").stat().st_size > 0


def test_target_refuses_agents_as_processes(tmp_path: Path) -> None:
    proc = _murkit("dock", str(EXAMPLES / "docking-2x2.yaml"), "--agents", "processes", cwd=tmp_path)
    assert proc.returncode == 2
    assert "--agents" in proc.stderr and "target morphology" in proc.stderr
    assert "Traceback" not in proc.stderr
