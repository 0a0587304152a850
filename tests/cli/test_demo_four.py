"""``murkit demo --vehicles 4``: four vehicles assemble a target morphology (issue 18, "the demo can show four").

The demo's embedded scenarios are the shipped examples (so the assemblies checked in
tests/docking/test_morphology_assembly.py, every pair welded, no hull overlap, cones held, are what the demo
shows). The short CLI run (a capped docking phase) checks the folder and the console against the geometry
written in trajectory.csv: the hull gaps recomputed from the vehicle positions and the hulls' radius
(0.2 m, the example's square vehicles), and the clearance the negotiation keeps.
"""

from __future__ import annotations

import itertools
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import EXAMPLES, RUN_TIMEOUT_S, murkit

from murkit.demo_four import FORMATIONS
from murkit.formats.yaml_io import load_yaml
from murkit.results import read_csv

SHORT_SAMPLES = 100
"""5 s of the block's docking (the first capture comes at 9.5 s, measured): every pair still open."""
HULL_RADIUS = 0.2
"""m, the block example's square vehicles (0.4 m)."""
NOT_PAIRS = (("v1", "v4"), ("v2", "v3"))
"""The block's diagonals: the two couples of vehicles that are not a pair."""


@pytest.mark.parametrize(
    ("formation", "example"), [("block", "docking-2x2.yaml"), ("line", "docking-four-line.yaml")]
)
def test_demo_scenarios_are_the_shipped_examples(formation: str, example: str) -> None:
    """Vehicles, target, controller and simulation keys equal the example file's, read by the YAML loader."""
    shipped = load_yaml(EXAMPLES / example)
    demo = FORMATIONS[formation]
    for key in ("vehicles", "target", "controller", "simulation"):
        assert json.loads(json.dumps(demo[key])) == json.loads(json.dumps(shipped[key])), key


def test_short_four_vehicle_demo_reports_pairs_and_clearance(tmp_path: Path) -> None:
    out = tmp_path / "four"
    exe = Path(sys.executable).with_name("murkit")
    r = subprocess.run([str(exe), "demo", "--vehicles", "4", "--docking-samples", str(SHORT_SAMPLES),
                        "--out", str(out)], capture_output=True, text=True, timeout=RUN_TIMEOUT_S)  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "demo" and summary["status"] == "completed"
    assert summary["formation_target"] == "block"
    assert [row["pair"] for row in summary["formation"]] == [
        "v1.starboard-v2.port", "v3.starboard-v4.port", "v1.back-v3.front", "v2.back-v4.front",
    ]  # fmt: skip
    assert all(row["t"] is None and not row["welded"] for row in summary["formation"])
    assert summary["docking_time"] == "not docked"
    # the hull gaps, recomputed from the positions written in trajectory.csv
    data = read_csv(out / "trajectory.csv")
    assert data["t"].size == SHORT_SAMPLES + 1
    expected = {}
    for a, b in itertools.combinations(("v1", "v2", "v3", "v4"), 2):
        d = np.hypot(data[f"{a}.x"] - data[f"{b}.x"], data[f"{a}.y"] - data[f"{b}.y"])
        expected[f"{a}~{b}"] = float(np.min(d)) - 2 * HULL_RADIUS
    assert summary["hull_gaps"] == pytest.approx(expected, abs=1e-9)
    free = min(expected[f"{a}~{b}"] for a, b in NOT_PAIRS)
    assert summary["min_clearance"] == pytest.approx(free, abs=1e-9)
    assert summary["min_clearance"] >= 0.0  # the hulls of vehicles that are not pairs never overlap
    # the console: each pair open, the smallest clearance as in the summary (3 decimals), the report
    assert "not every pair captured" in r.stdout
    for row in summary["formation"]:
        assert f"{row['pair']} open" in r.stdout
    assert f"not pairs: {summary['min_clearance']:.3f} m (required 0.05 m)" in r.stdout
    assert (out / "report.html").exists() and (out / "formation.png").exists()
    assert "formation-table" in (out / "report.html").read_text(encoding="utf-8")


def test_formation_needs_four_vehicles(tmp_path: Path) -> None:
    r = murkit("demo", "--formation", "line", "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert "--formation" in r.stderr and "--vehicles 4" in r.stderr
    assert not (tmp_path / "x").exists()


def test_sigterm_writes_the_samples_reached(tmp_path: Path) -> None:
    """SIGTERM a second into the negotiation: exit 143 (128 + 15), no traceback; the folder holds the samples
    reached (whole rows, one clock), ``status: interrupted`` and the formation so far (every pair open)."""
    out = tmp_path / "four"
    proc = subprocess.Popen([sys.executable, "-m", "murkit.cli", "demo", "--vehicles", "4", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("docking:"):
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["kind"] == "demo"
    t = read_csv(out / "trajectory.csv")["t"]
    assert t.size >= 2 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(summary["t_reached"])
    assert len(summary["formation"]) == 4
