"""A run that leaves physics stops as "failed" (issue 15, item 5, run-time half; murkit.sim.runaway).

Measured before (a2a7955): a 1e5 N surge force on a ``test-module`` (within the scenario limit of 1e9 N) ran
20 s to "completed" at u = 19 765 m/s; a BlueROV under 1000 N at dt = 0.1 s (stable at rest, unstable at the
speed the force gives, where quadratic damping is stiff) "completed" with an energy-balance error of 43 % of
the flows. References: the speed of sound in sea water (about 1500 m/s), beyond which no incompressible
hydrodynamic model holds; the energy balance E(t) - E(0) = W_thr + W_ext - D, which a sound step closes to the
integration error (checked here at dt = 0.005 s on the same scenario).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import SolverError
from murkit.multibody import Module, Morphology, initial_state
from murkit.sim import SimOptions
from murkit.sim.energy import EnergyBalance
from murkit.sim.runaway import ENERGY_ABSOLUTE_FLOOR, SOUND_SPEED, energy_runaway
from murkit.sim.simulation import Simulation

SCENARIO = """\
murkit: 1
name: stiff-at-speed
modules:
  a: {{preset: bluerov-tank, position: [0, 0, 0]}}
inputs:
  a: {{wrench: [1000, 0, 0, 0, 0, 0]}}
simulation: {{duration: 20.0, dt: {dt}}}
"""


def _cli(tmp_path: Path, dt: float) -> tuple[subprocess.CompletedProcess[str], dict]:
    scenario = tmp_path / f"s{dt}.yaml"
    scenario.write_text(SCENARIO.format(dt=dt))
    out = tmp_path / f"out{dt}"
    cmd = [sys.executable, "-m", "murkit", "simulate", str(scenario), "--out", str(out), "--no-figures"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return proc, json.loads((out / "summary.json").read_text())


def test_a_module_beyond_the_speed_of_sound_stops_the_run() -> None:
    """F/m = 1e5 N / 20 kg (plus added mass) = 5000 m/s^2 at most: 1500 m/s is passed within the first second,
    and the run stops at the end of that chunk of steps, every kept row finite."""
    a = Module.from_preset("test-module", "a")
    one = Morphology(modules=(a,))
    sim = Simulation(one, initial_state(one), options=SimOptions(dt=0.02, codegen="never"))
    sim.set_wrench("a", [1e5, 0, 0, 0, 0, 0])
    with pytest.raises(SolverError, match="speed of sound"):
        sim.run_until(20.0)
    fault = sim.fault
    assert fault is not None and fault.kind == "runaway" and fault.module == "a"
    assert fault.value > SOUND_SPEED and sim.t < 2.0
    states = sim.trajectory().states("a")
    assert np.all(np.isfinite(states))
    assert np.linalg.norm(states[-1, 7:10]) > SOUND_SPEED


def test_energy_created_by_a_too_long_step_fails_the_run_and_a_sound_step_completes(tmp_path: Path) -> None:
    proc, summary = _cli(tmp_path, 0.1)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "energy balance no longer closes" in proc.stderr
    assert summary["status"] == "failed" and summary["fault"]["kind"] == "runaway"
    assert summary["fault"]["terms"] == ["energy balance"]
    assert summary["energy"]["relative_error"] > 0.1
    proc, summary = _cli(tmp_path, 0.005)
    assert proc.returncode == 0, proc.stderr
    assert summary["status"] == "completed" and summary["energy"]["relative_error"] < 1e-6


def _balance(change: float, supplied_by_thrusters: float) -> EnergyBalance:
    return EnergyBalance(
        module_names=("a",),
        initial=0.0,
        kinetic=change,
        potential=0.0,
        thruster_work=np.array([supplied_by_thrusters]),
        external_work=np.zeros(1),
        dissipated=np.zeros(1),
        projections=0.0,
        t=1.0,
    )


def test_the_energy_rule_needs_both_a_large_fraction_and_more_than_round_off() -> None:
    assert energy_runaway(_balance(100.0, 99.0), step=1, dt=0.1) is None  # 1 % of the flow
    assert energy_runaway(_balance(0.5 * ENERGY_ABSOLUTE_FLOOR, 0.0), step=1, dt=0.1) is None  # round-off
    fault = energy_runaway(_balance(100.0, 50.0), step=1, dt=0.1)
    assert fault is not None and fault.value == pytest.approx(50.0)
