"""A connect between modules that do not touch is refused (issue 15, item 6; murkit.sim.weld_reach).

Measured on 499f2c6: two BlueROVs 500 m apart were welded at t = 0.5 s without a word (exit 0, "completed").
Reference: geometry. Two hull boxes of half-diagonals r_a, r_b whose centres are d apart cannot touch when
d > r_a + r_b; boxes in contact always satisfy d <= r_a + r_b, so the shipped dock/undock example (hulls
overlapping at the capture) must still weld.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.multibody import Module, Morphology, initial_state
from murkit.sim import SimOptions
from murkit.sim.simulation import Simulation
from murkit.sim.weld_reach import WELD_REACH

FAR = """\
murkit: 1
name: far-weld
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 500, 0]}
events:
  - {at: 0.5, connect: [A, B]}
simulation: {duration: 1.0, dt: 0.005}
"""

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _pair(gap: float) -> Simulation:
    a, b = Module.from_preset("bluerov-tank", "A"), Module.from_preset("bluerov-tank", "B")
    r = 0.5 * float(np.linalg.norm(a.size))
    mor = Morphology(modules=(a, b))
    X0 = initial_state(mor)
    X0[1, 1] = 2 * r + gap
    return Simulation(mor, X0, options=SimOptions(dt=0.01, codegen="never"))


def test_a_weld_across_500_m_fails_the_run_naming_the_gap(tmp_path: Path) -> None:
    scenario = tmp_path / "far.yaml"
    scenario.write_text(FAR)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "murkit", "simulate", str(scenario), "--out", str(out), "--no-figures"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "connect A B at t = 0.5 s" in proc.stderr and "499 m apart" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "weld needs them in contact" in summary["message"]
    assert summary["t_reached"] == pytest.approx(0.5)


def test_bounding_spheres_just_within_reach_weld_and_just_beyond_are_refused() -> None:
    _pair(0.9 * WELD_REACH).connect("A", "B")
    with pytest.raises(ScenarioError, match="apart"):
        _pair(1.1 * WELD_REACH).connect("A", "B")


def test_a_weld_point_outside_both_hulls_is_refused() -> None:
    sim = _pair(-0.2)  # overlapping hulls
    with pytest.raises(ScenarioError, match="outside module 'A'"):
        sim.connect("A", "B", point_n=np.array([0.0, 0.0, 5.0]))


def test_the_shipped_dock_undock_example_still_welds(tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "murkit", "simulate", str(EXAMPLES / "bluerov-dock-undock.yaml"), "--out",
           str(out), "--no-figures"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    events = json.loads((out / "summary.json").read_text())["events"]
    assert [e["type"] for e in events] == ["connect", "disconnect"]
