"""Numerical faults (issue 9, item 2): a run stops at the first bad step with a diagnostic naming the time, the
module and the term, keeps every row before it, and the compiled multi-step C loop finds the same step as the
NumPy reference that checks every step in Python (an independent implementation)."""

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.errors import ScenarioError, SolverError
from murkit.kinematics.rotations import quat_from_euler
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.params.vehicle import ModuleParams
from murkit.sim import SimOptions, Simulation
from murkit.sim.system import ConstraintOptions

#: (backend, codegen): the NumPy reference, CasADi's virtual machine, the generated C (many steps per call).
PATHS = [("numpy", "never"), ("compiled", "never"), ("compiled", "always")]
PATH_IDS = ["numpy", "vm", "c"]
#: The weld residual faults are those of the Udwadia–Kalaba integration, asked for by name: the default composite
#: rigid body rebuilds the welds every step (decision 013), so it has no residual to grow.
UK = ConstraintOptions(method="udwadia-kalaba")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def modules():
    p = load_preset("bluerov-tank")
    return tuple(Module(name=n, params=p.params, thrusters=p.thrusters) for n in ("A", "B"))


def free_pair():
    X = np.array([state_vector((0, 0, 0)), state_vector((0, 2, 0))])
    return Morphology(modules=modules()), X


def welded_pair():
    X = np.array([state_vector((0, 0, 0)), state_vector((0, 0.5, 0))])
    conn = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], np.array([0, 0.25, 0]))
    return Morphology(modules=modules(), connections=(conn,)), X


def run_to_fault(mor, X, t_end, setup, **opts):
    sim = Simulation(mor, X, options=SimOptions(**opts))
    setup(sim)
    with np.errstate(all="ignore"), pytest.raises(SolverError) as err:
        sim.run_until(t_end)
    return sim, str(err.value)


def absurd_force_after(t_on, force_N):
    """A controller that holds a surge force on B from ``t_on`` (s) on."""

    def controller(t, sim):
        if t >= t_on:
            sim.set_wrench("B", [force_N, 0, 0, 0, 0, 0])

    return controller


def test_blow_up_is_found_at_the_same_step_on_every_path():
    """An absurd but valid-looking surge force (1e6 N on a 11 kg vehicle, within the scenario limit of 1e9 N)
    from t = 2 s: the quadratic surge damping's eigenvalue 2 X_|u|u |u| / m at the speed it drives is far
    outside RK4's stability interval (|lambda dt| <= 2.785), so the state overflows within a few steps. Every
    path stops at the same first non-finite step, past the first 256-step call of the compiled loop, names
    module B (A has no force and stays finite) and keeps the rows before it, all finite."""
    mor, X = free_pair()
    faults = []
    for backend, codegen in PATHS:
        sim = Simulation(mor, X, options=SimOptions(backend=backend, codegen=codegen, output_every=1))
        sim.set_controller(absurd_force_after(2.0, 1e6), 0.5)
        with np.errstate(all="ignore"), pytest.raises(SolverError) as err:
            sim.run_until(10.0)
        msg = str(err.value)
        f = sim.fault
        assert f is not None and f.kind == "non-finite state" and f.module == "B"
        assert "module 'B'" in msg and f"t = {f.t:.6g} s" in msg and "non-finite" in msg
        assert sim.steps == f.step - 1 and sim.t == pytest.approx(f.t_good)
        tr = sim.trajectory()
        assert tr.rows == f.step and np.isfinite(tr.states("B")).all()
        assert tr.t[-1] == pytest.approx(f.t_good)
        faults.append((f.step, f.terms))
    assert faults[0] == faults[1] == faults[2]
    assert 400 < faults[0][0] < 500  # after the force came on at step 400


def tumbling_pair():
    """Two undamped, neutrally buoyant bodies welded at different attitudes, tumbling (tests/multibody's case)."""
    shape = {"inertia": [0.2, 0.3, 0.4], "added_mass": [1, 2, 3, 0.05, 0.06, 0.07]}
    mods = (Module(name="A", params=ModuleParams(mass=5.0, **shape)),
            Module(name="B", params=ModuleParams(mass=3.0, **shape)))  # fmt: skip
    X = np.array([state_vector((0, 0, 0), quat_from_euler(0.3, -0.2, 0.5)),
                  state_vector((0, 0.6, 0), quat_from_euler(-0.4, 0.1, 1.2))])  # fmt: skip
    conn = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], np.array([0, 0.3, 0]))
    X[0, 7:13] = [0.2, 0.1, -0.1, 0.8, -0.6, 0.5]
    return Morphology(modules=mods, connections=(conn,)), X


def test_residual_over_the_bound_without_drift_control():
    """drift: none lets the weld residual of a tumbling welded pair grow with the RK4 error (~2e-9 m after
    300 s at dt = 0.05 s); with a bound of 1e-9 m the run stops at the first step over it (thousands of steps
    in), names the connection, and the C loop (checked after each call, the step located among the stored
    states) agrees with the NumPy reference to the step. The rows kept are all within the bound."""
    bound = 1e-9
    steps = []
    for backend, codegen in PATHS:
        mor, X = tumbling_pair()
        sim = Simulation(mor, X, options=SimOptions(dt=0.05, drift="none", backend=backend, codegen=codegen,
                                                    residual_bound=(bound, np.inf), constraints=UK))  # fmt: skip
        with pytest.raises(SolverError, match="position residual of the connection 'A'-'B'"):
            sim.run_until(600.0)
        f = sim.fault
        assert f.kind == "residual" and f.connection == ("A", "B") and f.value > bound
        tr = sim.trajectory()
        assert tr.residuals[:, 1].max() <= bound and tr.t[-1] == pytest.approx(f.t_good)
        steps.append(f.step)
    assert steps[0] == steps[1] == steps[2] and steps[0] > 1000


def test_residual_before_projection_is_located_by_re_running_the_chunk():
    """With drift projection the stored states are projected, so an excursion over the bound is only seen
    before the projection: a yaw moment of 5e4 N m from t = 2 s spins the welded pair up until, some 60 steps
    later, one step moves the weld apart by more than 1 mm before its projection. The C loop reports the worst
    pre-projection residual after its call; the step is found by re-running that chunk step by step in CasADi's
    VM, and it is the step the NumPy reference (checking every step in Python) finds."""

    def controller(t, sim):
        if t >= 2.0:
            sim.set_wrench("B", [0, 0, 0, 0, 0, 5e4])

    steps = []
    for backend, codegen in PATHS:
        mor, X = welded_pair()
        sim = Simulation(mor, X, options=SimOptions(backend=backend, codegen=codegen, constraints=UK))
        sim.set_controller(controller, 2.0)
        with np.errstate(all="ignore"), pytest.raises(SolverError, match="before the drift projection"):
            sim.run_until(6.0)
        assert sim.fault.kind == "residual" and sim.fault.value > 1e-3
        assert sim.trajectory().residuals[:, 1].max() <= 1e-3  # kept rows: within the bound
        steps.append(sim.fault.step)
    assert steps[0] == steps[1] == steps[2] and 420 < steps[0] < 600


def test_nan_from_a_controller_stops_the_run_naming_the_module_and_term():
    """A controller that commands a NaN moment (K) on module A at t = 0.5 s: the run stops there (the state is
    still finite), the diagnostic names the module, the term and the time, and the rows up to 0.5 s stay."""

    def controller(t, sim):
        sim.set_pwm("A", [1600, 1600, 1400, 1400, 1500, 1500])
        if t >= 0.5:
            sim.set_wrench("A", [0, 0, 0, np.nan, 0, 0])

    for backend, codegen in PATHS:
        mor, X = welded_pair()
        sim = Simulation(mor, X, options=SimOptions(backend=backend, codegen=codegen))
        sim.set_controller(controller, 0.1)
        with pytest.raises(SolverError, match=r"module 'A' \(K\)"):
            sim.run_until(2.0)
        f = sim.fault
        assert f.kind == "non-finite input" and f.terms == ("K",) and f.t == pytest.approx(0.5)
        tr = sim.trajectory()
        assert tr.t[-1] == pytest.approx(0.5) and np.isfinite(tr.data[:, 1:33]).all()


def test_wrong_shapes_are_input_errors_not_faults():
    """A wrong number of values is bad input (ScenarioError, exit 2 in the CLI), not a numerical fault."""
    mor, X = welded_pair()
    sim = Simulation(mor, X)
    with pytest.raises(ScenarioError):
        sim.set_wrench("A", [1, 2, 3])
    with pytest.raises(ScenarioError):
        sim.set_pwm("A", [1500] * 5)
    with pytest.raises(SolverError, match="pwm3"):
        sim.set_pwm("A", [1500, 1500, np.inf, 1500, 1500, 1500])
    assert sim.fault is not None and sim.fault.terms == ("pwm3",)


def test_residual_bound_is_validated():
    """The bound must be two positive numbers; NaN or zero is refused at its key."""
    for bad in ((0.0, 1e-3), (np.nan, 1e-3), (1e-3,)):
        with pytest.raises(ScenarioError, match="residual_bound"):
            SimOptions(residual_bound=bad)


SPIN_SCENARIO = """\
murkit: 1
name: spin
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  B: {wrench: [0, 0, 0, 0, 0, 200]}
simulation: {duration: 0.5, dt: 0.01, drift: none, codegen: never, uk_method: udwadia-kalaba%s}
"""
"""Two BlueROVs welded port to starboard (ports at ±0.169 m), one spun up by a 200 N m yaw moment, without drift
control: the weld residual of the Udwadia–Kalaba integration (asked for by name, :data:`UK`) grows with the RK4
error by ~5e-8 m per step at first."""


@pytest.mark.parametrize(
    ("bound", "status", "code"), [(None, "completed", 0), ("[1.0e-7, 1000]", "failed", 1)]
)
def test_residual_bound_from_the_scenario_file(tmp_path, bound, status, code):
    """``simulation.residual_bound`` in a scenario file reaches the run: the default (1 mm, 1 mrad) lets the
    0.5 s spin-up finish; a bound of 1e-7 m stops it as failed (exit 1) naming the connection and that bound."""
    import json
    import subprocess
    import sys

    path = tmp_path / "spin.yaml"
    path.write_text(SPIN_SCENARIO % ("" if bound is None else f", residual_bound: {bound}"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "murkit.cli", "simulate", str(path), "--out", str(out), "--no-figures"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == code, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == status
    if status == "failed":
        assert "connection 'A'-'B'" in summary["message"] and "bound 1e-07 m" in summary["message"]
    else:
        assert summary["max_constraint_residuals"]["position_m"] < 1e-3


@pytest.mark.parametrize("bound", ["[0, 1]", "[1.0e-3]", "[1.0e7, 1]", "[1, -1]"])
def test_residual_bound_key_is_validated_in_the_file(tmp_path, bound):
    """Non-positive, missing or absurd bounds in the file are refused at ``simulation.residual_bound``."""
    from murkit.scenario.morphology import load_scenario

    path = tmp_path / "spin.yaml"
    path.write_text(SPIN_SCENARIO % f", residual_bound: {bound}")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key is not None and info.value.key.startswith("simulation.residual_bound")
