"""Closed loop on the nonlinear simulator: station keeping in a 0.2 m/s current, a dead thruster detected and
isolated, and bumpless rebuilds when a connection is made and broken."""

from __future__ import annotations

import numpy as np
import pytest
from assembly_morphologies import build

from murkit.assembly.controller import AssemblyController, ControllerConfig
from murkit.assembly.thruster_faults import FaultInjector, ThrusterFault
from murkit.backend import NUMPY
from murkit.kinematics.rotations import R_from_quat
from murkit.params.vehicle import Environment
from murkit.propulsion.thrust import thrust
from murkit.sim.simulation import Event, SimOptions, Simulation

DT = 0.01
PERIOD = 0.05
#: Station-keeping bound in a 0.2 m/s current (largest error over the run, start-up transient included), m.
STATION_BOUND = 0.05
#: Largest allowed detection delay of a dead thruster (confirmation 0.2 s plus filter lag), s.
DETECTION_BOUND = 0.5


def _run(name, current, duration, *, faults=(), events=(), record=None):
    morph, X = build(name, depth=1.0)
    env = Environment(current_n=np.asarray(current, dtype=float))
    sim = Simulation(morph, X, env=env, options=SimOptions(dt=DT, output_every=10))
    injector = FaultInjector(list(faults), morph) if faults else None
    ctl = AssemblyController(ControllerConfig(period=PERIOD), faults=injector)
    for ev in events:
        sim.schedule(ev)

    def callback(t, s):
        ctl(t, s)
        if record is not None:
            record(t, s, ctl)

    sim.set_controller(callback, PERIOD)
    sim.run_until(duration)
    log = {k: np.array([r[k] for r in ctl.log]) for k in ctl.log[0]}
    return sim, ctl, log


@pytest.mark.parametrize(
    ("name", "current"),
    [("single", [0.2, 0.0, 0.0]), ("side-pair", [0.1414, 0.1414, 0.0])],
)
def test_station_kept_in_a_current(name, current):
    """A 0.2 m/s current (surge for the single vehicle, diagonal for the pair) that the controller does not know:
    integral action holds the combined CoM within 5 cm over 15 s and within 1 cm at the end; heading within
    1 deg (measured: 2.0 cm and 1.7 cm max)."""
    _, ctl, log = _run(name, current, 15.0)
    assert np.max(log["position_error"]) < STATION_BOUND
    assert log["position_error"][-1] < 0.01
    assert np.max(np.abs(log["yaw_error"])) < np.radians(1.0)
    assert not ctl.detections  # healthy thrusters: no false alarm


def test_dead_thruster_detected_isolated_and_station_kept():
    """Pair in a 0.2 m/s cross current; v0's front-starboard horizontal thruster (t1) dies at 8 s. The residual
    between commanded and estimated wrench isolates exactly that thruster within 0.5 s (measured 0.25 s), the
    allocation then leaves it out (neutral PWM, the wrench still met by the other eleven) and the station stays
    within 5 cm."""
    fault = ThrusterFault(at=8.0, module="v0", thruster=0, kind="dead")
    _, ctl, log = _run("side-pair", [0.0, 0.2, 0.0], 12.0, faults=[fault])
    assert [(d.module, d.thruster) for d in ctl.detections] == [("v0", 0)]
    delay = ctl.detections[0].t - fault.at
    assert 0.0 < delay <= DETECTION_BOUND
    after = log["t"] > ctl.detections[0].t + 0.1
    assert np.max(log["position_error"][log["t"] >= fault.at]) < STATION_BOUND
    assert ctl.commanded["v0"][0] == 1500.0
    unit = ctl.units[0]
    assert ("v0", 0) not in {(th.module, th.index) for th in unit.layout.thrusters}
    np.testing.assert_allclose(
        [log[f"achieved_{k}"][after] for k in "YZN"], [log[f"tau_{k}"][after] for k in "YZN"], atol=0.3
    )  # dead-zone rounding only (0.24 N edge thrust)


def test_stuck_thruster_is_isolated_and_compensated():
    """v1's t2 sticks at 1650 us (15.4 N that nobody commanded: the T200 map of table P6 at zero inflow) at 6 s:
    it is isolated, its thrust estimated from the residual to 5 % and fed forward, and the pair stays within
    10 cm."""
    fault = ThrusterFault(at=6.0, module="v1", thruster=1, kind="stuck", value=1650.0)
    _, ctl, log = _run("side-pair", [0.0, 0.0, 0.0], 11.0, faults=[fault])
    assert [(d.module, d.thruster) for d in ctl.detections] == [("v1", 1)]
    assert ctl.detections[0].t - fault.at <= DETECTION_BOUND
    est = ctl.units[0].failed_ff[("v1", 1)]
    th = build("single")[0].modules[0].thrusters[1]
    assert est == pytest.approx(float(thrust(NUMPY, 1650.0, 0.0, th.model, 1000.0)), rel=0.05)
    assert np.max(log["position_error"]) < 0.1
    assert log["position_error"][-1] < 0.03


def test_rebuilds_on_connect_and_disconnect_are_bumpless():
    """Two vehicles side by side hold station in a 0.2 m/s cross current, are welded at 4 s and separated at
    9 s. The controller rebuilds at both events (two units -> one pair -> two units); the total commanded force
    in {n} changes by less than 15 % of its value across each switch (integrators carried over, pose errors
    inherited), and every vehicle stays within 5 cm of station."""
    morph, X = build("side-pair", depth=1.0)
    free = morph.with_connections(())
    mid = 0.5 * (X[0, 0:3] + X[1, 0:3])
    events = [
        Event(t=4.0, kind="connect", a="v0", b="v1", point_n=mid),
        Event(t=9.0, kind="disconnect", a="v0", b="v1"),
    ]
    forces = []

    def record(t, sim, ctl):
        total = np.zeros(3)
        for u in ctl.units:
            _, q = u.frame.pose(np.array([sim.state(n) for n in sim.names]))
            total += np.asarray(R_from_quat(NUMPY, q)) @ u.last.wrench_desired[0:3]
        forces.append((t, total))

    env = Environment(current_n=np.array([0.0, 0.2, 0.0]))
    sim = Simulation(free, X, env=env, options=SimOptions(dt=DT, output_every=10))
    ctl = AssemblyController(ControllerConfig(period=PERIOD))
    for ev in events:
        sim.schedule(ev)
    start = {n: sim.state(n)[0:3] for n in sim.names}
    worst = {"d": 0.0}

    def callback(t, s):
        ctl(t, s)
        record(t, s, ctl)
        for n in s.names:
            worst["d"] = max(worst["d"], float(np.linalg.norm(s.state(n)[0:3] - start[n])))

    sim.set_controller(callback, PERIOD)
    sim.run_until(13.0)
    assert [len(r["modules"]) for r in ctl.rebuilds] == [1, 1, 2, 1, 1]
    t = np.array([f[0] for f in forces])
    F = np.array([f[1] for f in forces])
    for t_switch in (4.0, 9.0):
        k = int(np.searchsorted(t, t_switch - 1e-9))
        before, after = F[k - 1], F[k]
        assert np.linalg.norm(before) > 5.0  # the cross current's drag (~8 N) is being held
        assert np.linalg.norm(after - before) < 0.15 * np.linalg.norm(before)
    assert worst["d"] < STATION_BOUND


def test_mpc_option_flies_the_bracket_morphology_with_a_weakened_thruster():
    """The MPC option on the source's validation morphology (two BlueROVs and the passive bracket, from the shipped
    example): it reaches the waypoint 1 m away with a 30 deg turn in a 0.2 m/s current, every solve succeeds,
    and v2's vertical thruster weakened to 30 % at 6 s is isolated within 0.5 s (measured 0.40 s)."""
    from pathlib import Path

    from murkit.scenario.control_sections import control_from_scenario
    from murkit.scenario.morphology import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[2] / "examples" / "station-keeping-mpc.yaml")
    config, faults = control_from_scenario(sc)
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, options=sc.options)
    ctl = AssemblyController(config, faults=FaultInjector(list(faults), sc.morphology))
    sim.set_controller(ctl, config.period)
    sim.run_until(8.0)
    assert ctl.units[0].mpc is not None and ctl.units[0].mpc.fallbacks == 0
    assert [(d.module, d.thruster) for d in ctl.detections] == [("v2", 4)]
    assert ctl.detections[0].t - faults[0].at <= DETECTION_BOUND
    errors = [r["position_error"] for r in ctl.log]
    assert max(errors) < 0.06 and errors[-1] < 0.03
    assert abs(ctl.log[-1]["yaw"] - np.radians(30.0)) < np.radians(2.0)
