"""`murkit demo` end to end (shortened docking phase): one continuous timeline, the weld made at capture with the
velocities projected, the straight run and the turn, the undock, and every file the spec names."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from murkit.results import read_csv


def test_demo_writes_a_continuous_timeline(tmp_path):
    out = tmp_path / "demo"
    murkit = Path(sys.executable).with_name("murkit")
    r = subprocess.run([str(murkit), "demo", "--out", str(out), "--docking-samples", "40"],
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "report.html" in r.stdout
    for name in ("trajectory.csv", "summary.json", "bearings.csv", "report.html", "docking/summary.json"):
        assert (out / name).exists(), name
    data = read_csv(out / "trajectory.csv")
    t = data["t"]
    assert np.all(np.diff(t) > 0)  # one clock, strictly increasing across the phases
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "demo"
    assert [p["name"] for p in summary["phases"]] == ["docking", "straight", "turn", "undocked"]
    assert "planar" in summary["docking_plant"]
    types = [e["type"] for e in summary["events"]]
    assert "connect" in types and "disconnect" in types
    t_conn = next(e["t"] for e in summary["events"] if e["type"] == "connect")
    t_disc = next(e["t"] for e in summary["events"] if e["type"] == "disconnect")
    # while welded the two CoMs keep their 3-D distance (rigid connection); the residual is reported
    welded = (t > t_conn + 0.1) & (t < t_disc - 0.1)
    d = np.sqrt(sum((data[f"v1.{c}"] - data[f"v2.{c}"]) ** 2 for c in "xyz"))
    assert np.ptp(d[welded]) < 1e-6
    assert summary["max_constraint_residuals"]["position_m"] < 1e-8
    # the straight run moves the pair forward; the turn (v1's thrusters only) changes its heading
    straight = next(p for p in summary["phases"] if p["name"] == "straight")
    turn = next(p for p in summary["phases"] if p["name"] == "turn")
    yaw = np.unwrap(data["v1.yaw"])
    i0, i1, i2 = (np.searchsorted(t, straight["t0"] + 0.5), np.searchsorted(t, straight["t1"]),
                  np.searchsorted(t, turn["t1"]) - 1)  # fmt: skip
    travelled = np.hypot(data["v1.x"][i1] - data["v1.x"][i0], data["v1.y"][i1] - data["v1.y"][i0])
    assert travelled > 1.0
    assert abs(yaw[i2] - yaw[i1]) > abs(yaw[i1] - yaw[i0]) + 0.2
    # depth hold keeps the pair near z = 0 (6-DOF phase)
    assert np.nanmax(np.abs(data["v1.z"][t > t_conn])) < 0.2
