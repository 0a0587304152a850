"""Docking over an acoustic-class link from the installed command (issue 18, item 2; decision 018).

The user's path: ``murkit dock --network FILE`` without ``--agents processes`` runs the agents in this process
over the network file's link model. References: the issue's link (1 s latency, 20 % loss, 10 kbit/s) and its
done-when (P7 with R = 0.01 docks within 60 s with the measured bit rate under the link's capacity); the agents
over Zenoh do not carry out the compact/triggered/stale-data keys, so they must refuse them rather than ignore
them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
LINK_CAPACITY_BPS = 10_000.0
"""The acoustic example's bandwidth per direction (10 kbit/s)."""
P7_R = ["--set", "controller.weights.R=[0.01, 0.01, 0.01]", "--set", "controller.rounds=1"]


def _dock(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    murkit = Path(sys.executable).with_name("murkit")
    cmd = [str(murkit), "dock", str(EXAMPLES / "docking-p7.yaml"), "--network",
           str(EXAMPLES / "docking-p7-network-acoustic.yaml"), *extra]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=tmp_path)


def test_p7_docks_over_the_acoustic_link_within_60_s_under_its_capacity(tmp_path: Path) -> None:
    out = tmp_path / "acoustic"
    proc = _dock(tmp_path, *P7_R, "--samples", "1200", "--set", "simulation.stop_at_capture=true",
                 "--out", str(out), "--no-figures")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["docked"] and summary["docking_time"] <= 60.0
    rates = summary["bit_rate_per_direction"]
    assert set(rates) == {"v1->v2", "v2->v1"}
    assert 0.0 < max(rates.values()) < LINK_CAPACITY_BPS


def test_the_agents_over_zenoh_refuse_the_in_process_message_keys(tmp_path: Path) -> None:
    proc = _dock(tmp_path, "--agents", "processes", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "in-process link model only" in proc.stderr and "encoding" in proc.stderr
    assert not (tmp_path / "o").exists()
