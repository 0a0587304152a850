"""The compiled simulator (k RK4 steps per call, in CasADi's virtual machine or generated C) against the
straightforward NumPy reference (``SimOptions(backend="numpy")``): independent implementations of spec 02's
simulator loop that must give the same trajectory.
"""

import shutil

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import R_from_quat, quat_from_euler
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.sim import Event, ModuleInput, SimOptions, Simulation
from murkit.sim.inputs import table_rows
from murkit.sim.system import ConstraintOptions

#: Trajectory agreement demanded by issue 7 (the two paths differ only by floating-point association).
TRAJECTORY_ATOL = 1e-9
#: Constraint wrenches are ~M a (kg x m/s^2, up to ~100 N): the same relative agreement.
FORCE_ATOL = 1e-7

HAS_CC = shutil.which("gcc") is not None or shutil.which("cc") is not None


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Compiled libraries go to a temporary cache (a cold compile, nothing left in the home folder)."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def pair_with_bracket():
    """Two BlueROVs joined through the bracket module (3 modules, 2 welds), with tilted attitudes so that the
    restoring moments act; thrusters on both vehicles."""
    rov, bracket = load_preset("bluerov-tank"), load_preset("bluerov-bracket")
    q = quat_from_euler(0.2, -0.1, 0.4)
    mods = (
        Module(name="A", params=rov.params, thrusters=rov.thrusters),
        Module(name="K", params=bracket.params),
        Module(name="B", params=rov.params, thrusters=rov.thrusters),
    )
    R = np.asarray(R_from_quat(NUMPY, q))
    X = np.array(
        [state_vector(R @ np.array([0.0, 0.391 * i, 0.0]), q, (0.1, 0, 0, 0, 0, 0.05)) for i in range(3)]
    )
    conns = tuple(
        connection_from_poses(a, b, X[i, :3], q, X[i + 1, :3], q, (X[i, :3] + X[i + 1, :3]) / 2)
        for i, (a, b) in enumerate((("A", "K"), ("K", "B")))
    )
    return Morphology(modules=mods, connections=conns), X


def heading_controller(t, sim):
    """A 50 Hz yaw-rate loop on A (changes A's PWM every call) driving it off a straight line."""
    r = sim.state("A")[12]
    d = float(np.clip(-300.0 * (r - 0.15 * np.sin(t)), -150, 150))
    sim.set_pwm("A", [1650 + d, 1620 - d, 1350 + d, 1380 - d, 1560, 1450])


def run(backend, codegen="never", steps=400, output_every=3, events=(), method="udwadia-kalaba"):
    mor, X = pair_with_bracket()
    table = ModuleInput(pwm_times=np.array([0.0, 0.7, 1.3]),
                        pwm_values=np.array([[1500.0] * 6, [1700, 1600, 1300, 1400, 1550, 1500],
                                             [1600, 1700, 1400, 1300, 1450, 1550]]))  # fmt: skip
    sim = Simulation(mor, X, inputs={"B": table},
                     options=SimOptions(dt=0.005, backend=backend, codegen=codegen, output_every=output_every,
                                        constraints=ConstraintOptions(method=method)))  # fmt: skip
    sim.set_wrench("K", [0.5, 0.0, 0.2, 0.0, 0.0, 0.05])
    sim.set_controller(heading_controller, 0.02)
    for ev in events:
        sim.schedule(ev)
    sim.step(steps)
    return sim


def assert_same(a, b):
    ta, tb = a.trajectory(), b.trajectory()
    assert ta.data.shape == tb.data.shape
    assert np.array_equal(np.isnan(ta.data), np.isnan(tb.data))
    assert np.nanmax(np.abs(ta.data - tb.data)) < TRAJECTORY_ATOL
    assert np.abs(ta.constraint_forces - tb.constraint_forces).max() < FORCE_ATOL
    assert np.abs(ta.residuals - tb.residuals).max() < TRAJECTORY_ATOL
    assert np.allclose(a.X, b.X, atol=TRAJECTORY_ATOL, rtol=0)


@pytest.mark.parametrize(
    "codegen", ["never", pytest.param("always", marks=pytest.mark.skipif(not HAS_CC, reason="no C compiler"))]
)
def test_compiled_multi_step_equals_numpy_reference_with_controller(codegen):
    """3 modules (two BlueROVs and the bracket), thrusters on through a held 50 Hz controller (4 steps of 5 ms
    per compiled call) on A and a PWM table on B, an external wrench on the bracket, drift projection active
    (residual checks every step, projections inside the compiled loop) and output samples every 3 steps (not
    aligned with the control period): every recorded row, constraint wrench and residual equals the NumPy
    reference to 1e-9."""
    ref = run("numpy")
    fast = run("compiled", codegen)
    assert fast.runner is not None and fast.runner.mode == ("c" if codegen == "always" else "vm")
    assert fast.runner.projections > 0  # the drift projection inside the compiled loop was exercised
    assert_same(ref, fast)
    # the controller made the vehicle turn: the trajectory is not a trivial one
    assert abs(fast.trajectory().column("A.yaw")[-1] - fast.trajectory().column("A.yaw")[0]) > 0.05


def test_compiled_equals_reference_across_disconnect_and_connect_events():
    """A disconnect at t = 0.5 s and a new weld at t = 1.2 s (chunks end exactly at the events): the compiled
    path rebuilds its functions per connection set and still follows the reference."""
    events = (Event(t=0.5, kind="disconnect", a="K", b="B"), Event(t=1.2, kind="connect", a="K", b="B"))
    ref = run("numpy", steps=300, events=events)
    fast = run("compiled", steps=300, events=events)
    assert [e["t"] for e in fast.event_log] == pytest.approx([0.5, 1.2])
    assert [e["t"] for e in ref.event_log] == [e["t"] for e in fast.event_log]
    assert_same(ref, fast)


@pytest.mark.parametrize("method", ["udwadia-kalaba", "composite", "auto"])
def test_ring_compiled_equals_reference(method):
    """A ring of four welded modules (a loop: redundant rows, eliminated on its spanning tree in the compiled
    path, pseudo-inverse in the reference; with ``composite`` one rigid body posed along the spanning tree)
    pushed by a wrench on one module."""
    p = load_preset("bluerov-tank").params
    pos = [(0, 0, 0), (0.8, 0, 0), (0.8, 0.8, 0), (0, 0.8, 0)]
    X = np.array([state_vector(pos[i], quat_from_euler(0, 0, i * np.pi / 2)) for i in range(4)])
    conns = tuple(
        connection_from_poses(f"r{i}", f"r{(i + 1) % 4}", X[i, :3], X[i, 3:7], X[(i + 1) % 4, :3],
                              X[(i + 1) % 4, 3:7], (X[i, :3] + X[(i + 1) % 4, :3]) / 2)
        for i in range(4)
    )  # fmt: skip
    mor = Morphology(modules=tuple(Module(name=f"r{i}", params=p) for i in range(4)), connections=conns)
    sims = []
    for backend, m in (("numpy", "udwadia-kalaba"), ("compiled", method)):
        opts = SimOptions(backend=backend, codegen="never", constraints=ConstraintOptions(method=m))
        sim = Simulation(mor, X, options=opts)
        sim.set_wrench("r0", [5.0, 1.0, 0.5, 0.1, 0.2, 1.0])
        sim.step(200)
        sims.append(sim)
    assert sims[1].system.tree is not None and sims[1].system.forest.loops
    assert_same(*sims)
    assert sims[1].max_residuals[0] < 1e-9


def test_vectorised_table_and_residuals_equal_their_scalar_definitions():
    """table_rows equals ModuleInput.pwm_at at every time (hold and linear, before the first row too) and
    residuals_batch equals MorphologySystem.residuals state by state."""
    for interp in ("hold", "linear"):
        inp = ModuleInput(pwm_times=np.array([0.2, 0.5, 0.9]), pwm_values=np.array([[1500.0, 1400], [1600, 1700],
                          [1550, 1450]]), interpolation=interp)  # fmt: skip
        ts = np.linspace(-0.1, 1.2, 57)
        assert np.array_equal(table_rows(inp, ts), np.array([inp.pwm_at(t) for t in ts]))
    sim = run("compiled", steps=50)
    Xs = np.array([sim.X + 0.01 * k * np.random.default_rng(k).normal(size=sim.X.shape) for k in range(4)])
    batch = sim.system.residuals_batch(Xs)
    scalar = np.array([sim.system.residuals(X) for X in Xs])
    assert np.allclose(batch, scalar, rtol=1e-12, atol=1e-15)
