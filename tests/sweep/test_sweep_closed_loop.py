"""Closed-loop sweeps: a scenario with a ``controller:`` section is swept with the controller designed for the
nominal modules while each sample's plant has the drawn parameters (murkit.sweep.plan, module docstring).

Checks: the worker's sample is the closed-loop run of the drawn plant under the controller built for the nominal
model (the same run assembled by hand from the public API; and it differs from the run whose controller knows
the drawn plant, so the design model really is the nominal one); the LQR with integral action holds station
within STATION_TOL despite 40-50 % more surge and sway added mass than it was designed for (robustness of the
issue-10 design, spec 05/06 hover model); and `murkit sweep` runs such a file end to end on a real Dask cluster.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from murkit.assembly.controller import AssemblyController
from murkit.errors import ScenarioError
from murkit.sim.simulation import Simulation
from murkit.sweep.plan import plan_from_dict, sample_scenario
from murkit.sweep.runner import run_sample
from murkit.sweep.sample import sample_job

STATION_TOL = 0.05
"""m: the station-keeping bound of issue 10 (the matched design holds ~2 cm in a 0.2 m/s current)."""

DOC: dict[str, Any] = {
    "murkit": 1,
    "name": "station-sweep",
    "environment": {"current": [0.1, 0.1, 0.0]},
    "modules": {
        "v1": {"preset": "bluerov-tank", "position": [0.0, 0.0, 1.0]},
        "v2": {"preset": "bluerov-tank", "position": [0.0, 0.338, 1.0]},
    },
    "connections": [{"between": ["v1", "v2"], "ports": ["starboard", "port"]}],
    "controller": {"type": "lqr", "period": 0.05, "setpoint": {"position": [0.0, 0.169, 1.0], "yaw_deg": 0.0}},
    "simulation": {"duration": 6.0, "dt": 0.01, "output_every": 5},
    "uncertainties": {
        "seed": 5,
        "parameters": [
            {"key": "added_mass[0]", "modules": ["v1", "v2"], "distribution": "uniform", "low": 0.4,
             "high": 0.5, "relative": True},
            {"key": "added_mass[1]", "modules": ["v1", "v2"], "distribution": "uniform", "low": 0.4,
             "high": 0.5, "relative": True},
        ],
        "bands": ["v1.x", "v1.y", "v1.z"],
        "metrics": ["final.v1.x", "final.v1.y"],
    },
}  # fmt: skip
"""Two welded BlueROVs holding station in a 0.14 m/s current; their surge and sway added mass is 40-50 %
higher than the presets the controller is designed with."""


def _by_hand(plan, k: int, *, knows_plant: bool) -> np.ndarray:
    """Sample k's closed loop assembled from the public API: the drawn scenario as plant, the controller
    designed for the nominal morphology (or, with ``knows_plant``, for the drawn one)."""
    _, sc = sample_scenario(plan, k)
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, inputs=sc.inputs, options=sc.options)
    model = None if knows_plant else plan.scenario.morphology
    assert plan.controller is not None
    sim.set_controller(AssemblyController(plan.controller, model=model), plan.controller.period)
    sim.run_until(sc.duration)
    tr = sim.trajectory(sc.name)
    return np.column_stack([tr.column(c) for c in ("t", "v1.x", "v1.y", "v1.z")])


def test_a_sample_is_the_drawn_plant_under_the_nominal_design() -> None:
    plan = plan_from_dict(copy.deepcopy(DOC), file="station.yaml")
    _, job = sample_job(plan, 0)
    outcome = run_sample(job)
    assert outcome.status == "done", outcome.message
    nominal = _by_hand(plan, 0, knows_plant=False)
    np.testing.assert_array_equal(outcome.data[:, :4], nominal)
    matched = _by_hand(plan, 0, knows_plant=True)
    assert np.max(np.abs(matched[:, 1:] - nominal[:, 1:])) > 1e-6  # the design model matters
    for run in (nominal, matched):
        error = np.hypot(run[:, 1] - 0.0, run[:, 2] - 0.0)  # v1 starts (and is held) at N = E = 0
        assert np.max(error) < STATION_TOL
        assert np.max(np.abs(run[:, 3] - 1.0)) < STATION_TOL


def test_pwm_inputs_cannot_be_uncertain_in_a_closed_loop_sweep() -> None:
    """The controller drives the thrusters, so a PWM input (and thus its uncertainty) contradicts it: refused
    at load, naming the key, before any sample."""
    doc = copy.deepcopy(DOC)
    doc["inputs"] = {"v1": {"pwm": [1500] * 6}}
    with pytest.raises(ScenarioError) as info:
        plan_from_dict(doc, file="station.yaml")
    assert info.value.key == "inputs.v1.pwm"


def test_cli_runs_a_closed_loop_sweep(tmp_path: Path) -> None:
    """``murkit sweep`` on a closed-loop file: exit 0, both samples done on a real LocalCluster, the summary
    says closed loop with the nominal design, and the bands hold station within STATION_TOL."""
    path = tmp_path / "station.yaml"
    path.write_text(json.dumps(DOC))  # JSON is YAML 1.2
    cmd = [sys.executable, "-m", "murkit.cli", "sweep", str(path), "--samples", "2", "--workers", "1",
           "--out", str(tmp_path / "out"), "--no-report"]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["samples_done"] == 2 and summary["samples_failed"] == 0
    assert summary["closed_loop"] == {"controller": "lqr", "designed_for": "nominal modules", "faults": 0}
    from murkit.results import read_csv

    bands = read_csv(tmp_path / "out" / "bands.csv")
    for col, centre in (("v1.x", 0.0), ("v1.y", 0.0), ("v1.z", 1.0)):
        for p in [c for c in bands if c.startswith(col + ".p")]:
            assert np.max(np.abs(bands[p] - centre)) < STATION_TOL, p
