"""A long run of the two-BlueROV + bracket morphology under constant thrust (issue 9, item 4), the short version
of benchmarks/longrun.py (one minute simulated instead of one hour): streamed to disk, welds held, quaternions
unit, and the energy balance closes (thruster work = change of kinetic + potential energy + damping
dissipation, murkit.sim.energy; exact without current up to the integration error). In the steady climbing surge
reached after ~30 s (the thrust pitches the pair nose-up) the kinetic energy is constant, so the thrusters' work
goes into damping and into potential energy only."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.results import read_csv
from murkit.scenario.morphology import load_scenario
from murkit.sim import SimOptions, Simulation

EXAMPLE = "examples/bluerov-pair-straight.yaml"
#: The example's surge command (t1, t2 forward, t3, t4 reversed, spec 07 X row), held from t = 0, us.
SURGE_PWM = [1700, 1700, 1300, 1300, 1500, 1500]
DURATION_S = 60.0

#: Drift projection after every step keeps the welds at round-off (measured ~1e-14 m).
RESIDUAL_BOUND_M = 1e-10
RESIDUAL_BOUND_RAD = 1e-10
#: Quaternions are renormalised after each step: unit to round-off in memory; the CSV keeps 10 significant
#: digits, so a norm recomputed from the file is unit to ~1e-10.
QUAT_MEMORY_TOL = 1e-14
QUAT_CSV_TOL = 1e-9
#: Powers integrated with the RK4 weights of each step: the balance closes to the global RK4 error, measured
#: ~1e-10 of the thruster work; the tolerance leaves two orders of margin.
ENERGY_RTOL = 1e-8
#: In the last 10 s the velocity has settled (time constants of a few s; measured change of the kinetic energy
#: ~1e-5 J of 14.6 J): the kinetic energy changes by less than 1e-4 of the thruster work over that time.
STEADY_RTOL = 1e-4


def test_one_minute_under_thrust(tmp_path):
    sc = load_scenario(EXAMPLE)
    opts = SimOptions(dt=sc.options.dt, output_every=sc.options.output_every, energy=True)
    out = tmp_path / "run"
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, options=opts, stream_to=out)
    for name in ("port_rov", "starboard_rov"):
        sim.set_pwm(name, SURGE_PWM)
    sim.run_until(DURATION_S - 10.0)
    e50 = sim.energy()
    sim.run_until(DURATION_S)
    e60 = sim.energy()
    tr = sim.trajectory()
    sim.close()

    assert tr.rows == round(DURATION_S / opts.dt / opts.output_every) + 1
    assert tr.max_residuals[0] < RESIDUAL_BOUND_M and tr.max_residuals[1] < RESIDUAL_BOUND_RAD
    assert np.all(np.abs(np.linalg.norm(sim.X[:, 3:7], axis=1) - 1.0) < QUAT_MEMORY_TOL)

    data = read_csv(out / "trajectory.csv")
    assert data["t"].size == tr.rows and data["t"][-1] == pytest.approx(DURATION_S)
    for name in sim.names:
        q = np.column_stack([data[f"{name}.q{c}"] for c in "wxyz"])
        assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < QUAT_CSV_TOL, name
    res = read_csv(out / "residuals.csv")
    assert res["position_m"].max() < RESIDUAL_BOUND_M and res["angle_rad"].max() < RESIDUAL_BOUND_RAD

    assert e60.thruster_work.sum() > 1e3 and e60.dissipated.sum() > 0.9 * e60.thruster_work.sum()
    assert e60.relative_error < ENERGY_RTOL, e60.to_dict()
    assert abs(e60.error) < ENERGY_RTOL * e60.thruster_work.sum()
    # steady climb: what the thrusters put in over the last 10 s went into damping and height, not speed
    w_in = e60.thruster_work.sum() - e50.thruster_work.sum()
    w_out = e60.dissipated.sum() - e50.dissipated.sum()
    assert abs(e60.kinetic - e50.kinetic) < STEADY_RTOL * w_in
    assert w_in - w_out == pytest.approx(e60.potential - e50.potential, rel=STEADY_RTOL)
    assert e60.potential - e50.potential > 0.01 * w_in  # it climbs: a real share of the work
