"""`murkit demo` end to end (shortened docking phase): one continuous timeline, the weld made at capture with the
velocities projected, the docked pair holding station and flying a waypoint leg under the assembly controller,
the undock (the controller rebuilt for two vehicles, each holding station), and every file the spec names."""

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
    assert [p["name"] for p in summary["phases"]] == ["docking", "hold", "waypoints", "undocked"]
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
    phase = {p["name"]: p for p in summary["phases"]}
    # the pair's combined CoM (equal masses: the midpoint of the two CoMs) and heading of v1 (the frame's axes)
    com = np.column_stack([0.5 * (data[f"v1.{c}"] + data[f"v2.{c}"]) for c in "xyz"])
    yaw = np.unwrap(data["v1.yaw"])
    start, goal = (np.array(w["position"]) for w in summary["control"]["waypoints"])
    i_hold = (t >= phase["hold"]["t0"]) & (t <= phase["hold"]["t1"])
    # hold: station kept at the capture pose (the first waypoint) within 5 cm (measured < 1 cm)
    assert np.max(np.linalg.norm(com[i_hold] - start, axis=1)) < 0.05
    # waypoint leg: 2 m ahead with a 90 deg turn; at the end of the phase the pair is within 5 cm of the goal
    assert np.linalg.norm(goal - start) > 1.9
    i_end = np.searchsorted(t, phase["waypoints"]["t1"]) - 1
    assert np.linalg.norm(com[i_end] - goal) < 0.05
    i_turn = np.searchsorted(t, phase["waypoints"]["t0"])
    assert abs(abs(yaw[i_end] - yaw[i_turn]) - np.pi / 2) < np.radians(3.0)
    # the controller tracked its reference throughout (max error from its own log, cross-checked on the CSV)
    assert summary["control"]["tracking"]["max"] < 0.1
    # undocked: the controller rebuilt for two single vehicles, and each holds station within 10 cm
    assert summary["control"]["detections"] == []  # healthy thrusters: no false fault alarm
    rebuilt = [r for r in summary["control"]["rebuilds"] if r["t"] >= t_disc - 1e-9]
    assert sorted(tuple(r["modules"]) for r in rebuilt) == [("v1",), ("v2",)]
    after = t >= t_disc
    for v in ("v1", "v2"):
        pos = np.column_stack([data[f"{v}.{c}"][after] for c in "xyz"])
        assert np.max(np.linalg.norm(pos - pos[0], axis=1)) < 0.1
    # the 6-DOF phases keep the pair near its depth z = 0
    assert np.nanmax(np.abs(data["v1.z"][t > t_conn])) < 0.2
    assert (out / "control.csv").exists()
