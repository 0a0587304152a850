"""Scenario ``controller:`` and ``faults:`` sections: strict validation (file and dotted key in every refusal),
and ``murkit simulate`` running a controlled scenario with a fault end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.results import read_csv
from murkit.scenario.control_sections import control_from_scenario
from murkit.scenario.morphology import load_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

BASE = """murkit: 1
name: t
environment: {current: [0.0, 0.2, 0.0]}
modules:
  v1: {preset: bluerov-tank, position: [0, 0, 1.0]}
  v2: {preset: bluerov-tank, position: [0, 0.338, 1.0]}
connections:
  - {between: [v1, v2], ports: [starboard, port]}
controller:
  type: lqr
  period: 0.05
  setpoint: {position: [0, 0.169, 1.0], yaw_deg: 0}
faults:
  - {at: 3.0, module: v1, thruster: 1, kind: dead}
simulation: {duration: 5.0, dt: 0.01, output_every: 5}
"""


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_example_sections_parse():
    """The shipped examples' sections become the documented objects (units converted at the edge: deg -> rad,
    1-based thruster -> 0-based index)."""
    cfg, faults = control_from_scenario(load_scenario(EXAMPLES / "station-keeping-fault.yaml"))
    assert cfg.kind == "lqr" and cfg.period == 0.05
    assert faults[0].module == "v1" and faults[0].thruster == 0 and faults[0].kind == "dead"
    cfg, faults = control_from_scenario(load_scenario(EXAMPLES / "station-keeping-pair.yaml"))
    assert not faults
    assert cfg.waypoints[1].yaw == pytest.approx(np.pi / 2)
    assert cfg.yaw_rate == pytest.approx(np.radians(10.0))


REFUSALS = [
    (
        "unknown controller key",
        BASE.replace("period: 0.05", "period: 0.05\n  colour: red"),
        "controller.colour",
    ),
    ("bad type", BASE.replace("type: lqr", "type: pid"), "controller.type"),
    ("missing type", BASE.replace("  type: lqr\n", ""), "controller.type"),
    ("string period", BASE.replace("period: 0.05", "period: '0.05'"), "controller.period"),
    # 0.055 s is 5.5 steps of dt = 0.01 s: the controller would silently run every 0.06 s
    ("period not a multiple of dt", BASE.replace("period: 0.05", "period: 0.055"), "controller.period"),
    (
        "unknown gains key",
        BASE.replace("period: 0.05", "period: 0.05\n  gains: {kp: 3}"),
        "controller.gains.kp",
    ),
    ("gains not auto", BASE.replace("period: 0.05", "period: 0.05\n  gains: manual"), "controller.gains"),
    (
        "negative gain",
        BASE.replace("period: 0.05", "period: 0.05\n  gains: {position: -1}"),
        "controller.gains.position",
    ),
    (
        "setpoint and waypoints",
        BASE.replace("period: 0.05", "period: 0.05\n  waypoints: [{position: [1, 0, 1]}]"),
        "controller",
    ),
    (
        "bad setpoint",
        BASE.replace("position: [0, 0.169, 1.0]", "position: [0, 1.0]"),
        "controller.setpoint.position",
    ),
    (
        "unknown reference",
        BASE.replace("period: 0.05", "period: 0.05\n  reference: v9"),
        "controller.reference",
    ),
    ("mpc with lqr", BASE.replace("period: 0.05", "period: 0.05\n  mpc: {horizon: 10}"), "controller.mpc"),
    ("period below dt", BASE.replace("period: 0.05", "period: 0.001"), "controller.period"),
    (
        "weights count",
        BASE.replace("period: 0.05", "period: 0.05\n  allocation: {weights: {v1: [1, 2]}}"),
        "controller.allocation.weights.v1",
    ),
    ("fault unknown key", BASE.replace("kind: dead}", "kind: dead, colour: red}"), "faults[0].colour"),
    ("fault unknown module", BASE.replace("module: v1", "module: v7"), "faults[0].module"),
    ("fault thruster range", BASE.replace("thruster: 1", "thruster: 9"), "faults[0].thruster"),
    ("fault thruster name", BASE.replace("thruster: 1", "thruster: t9"), "faults[0].thruster"),
    (
        "same thruster, same onset twice",
        BASE.replace("kind: dead}", "kind: dead}\n  - {at: 3.0, module: v1, thruster: t1, kind: stuck}"),
        "faults[1]",
    ),
    (
        "rate limit without the QP",
        BASE.replace("period: 0.05", "period: 0.05\n  allocation: {method: pinv, rate_limit: 100}"),
        "controller.allocation.rate_limit",
    ),
    ("fault thruster zero", BASE.replace("thruster: 1", "thruster: 0"), "faults[0].thruster"),
    ("fault thruster float", BASE.replace("thruster: 1", "thruster: 1.5"), "faults[0].thruster"),
    ("fault kind", BASE.replace("kind: dead", "kind: broken"), "faults[0].kind"),
    ("dead with value", BASE.replace("kind: dead", "kind: dead, value: 1"), "faults[0].value"),
    ("weakened without value", BASE.replace("kind: dead", "kind: weakened"), "faults[0].value"),
    ("stuck bad pwm", BASE.replace("kind: dead", "kind: stuck, value: 5"), "faults[0].value"),
    ("fault after the end", BASE.replace("at: 3.0", "at: 30.0"), "faults[0].at"),
    (
        "faults without controller",
        BASE.split("controller:")[0] + "faults:" + BASE.split("faults:")[1],
        "faults",
    ),
    (
        "pwm inputs with controller",
        BASE + "inputs:\n  v1: {pwm: [1500, 1500, 1500, 1500, 1500, 1500]}\n",
        "inputs.v1.pwm",
    ),
]


@pytest.mark.parametrize(("label", "text", "key"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_name_file_and_key(tmp_path, label, text, key):
    """Every bad controller/faults section is a ScenarioError with the file and the dotted key."""
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        control_from_scenario(load_scenario(path))
    err = info.value
    assert err.file == str(path)
    assert err.key == key, (err.key, err.message)


def test_cli_refusal_exits_2_without_traceback(tmp_path):
    """``murkit simulate`` on a bad controller section: exit status 2, the message names file and key."""
    path = _write(tmp_path, BASE.replace("type: lqr", "type: pid"))
    r = subprocess.run(
        [sys.executable, "-m", "murkit.cli", "simulate", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2
    assert "controller.type" in r.stderr and str(path) in r.stderr
    assert "Traceback" not in r.stderr


def test_cli_runs_the_controller_and_reports_the_fault(tmp_path):
    """A controlled pair with a dead thruster through ``murkit simulate``: control.csv, the detection delay
    (within 0.5 s), tracking error before and after the fault, and fault markers on the report's timeline (the
    figures are drawn from the same summary)."""
    path = _write(tmp_path, BASE)
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "murkit.cli", "simulate", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "detected after" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    det = summary["fault_detection"][0]
    assert det["detected"] and 0.0 < det["detection_time"] <= 0.5
    assert summary["tracking_error"]["before_fault"]["max"] < 0.05
    assert summary["tracking_error"]["after_fault"]["max"] < 0.05
    assert summary["fault_detection_time_s"] == det["detection_time"]
    assert {e["type"] for e in summary["events"]} >= {"fault", "fault_detected"}
    control = read_csv(out / "control.csv")
    assert control["t"].size == 100  # 5 s at 0.05 s
    assert np.all(control["failed"][control["t"] > det["t_detected"]] == 1.0)
    assert (out / "figures" / "positions.png").exists()
