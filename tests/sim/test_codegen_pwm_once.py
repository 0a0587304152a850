"""The PWM-only part of the thruster chain once per step in the generated code (issue 17; decision 026).

The PWM (and the supply voltage) is held over a step, so the ESC map with its power law and the propeller's
inflow-free factors (:func:`murkit.propulsion.thrust.thrust_command`) are evaluated once per step, outside the
integrator stages; only the inflow-dependent rest is evaluated at each stage. References:

* the stage-wise form of the generated code before this change (``build_stepper(..., per_step=False)``
  rebuilds it): the same operations on the same numbers, so the states are **bit-identical** in CasADi's
  virtual machine; in compiled C equal to 1e-12 relative (gcc may contract ``a * b + c`` differently in two
  differently scheduled sources on targets with fused multiply-add; on x86-64 they are bit-identical too);
* the NumPy engine (an independent implementation of spec 02's loop, which evaluates the whole chain at every
  stage): equal to the trajectory tolerance of issue 7 (``test_compiled_equals_reference``), with a 50 Hz
  controller changing the PWM between steps, for the Udwadia–Kalaba projection and the composite bodies, with
  the parameters baked in and as inputs.

Other explicit Runge–Kutta tableaux of :mod:`murkit.sim.integrators` (the simulator's compiled engine uses
RK4) must keep the equality: the command part enters every stage of any tableau as the same input.
"""

import dataclasses
import shutil

import casadi as ca
import numpy as np
import pytest
from test_compiled_equals_reference import TRAJECTORY_ATOL, assert_same, pair_with_bracket, run

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.params.vehicle import Environment
from murkit.propulsion.params import StaticPwmMap
from murkit.sim import ModuleInput, SimOptions, Simulation
from murkit.sim.codegen import StepRunner, build_stepper, cache
from murkit.sim.codegen.driver import generate_source
from murkit.sim.codegen.parameters import parameters_as_inputs
from murkit.sim.integrators import HEUN3, RK4
from murkit.sim.system import ConstraintOptions, MorphologySystem

HAS_CC = shutil.which("gcc") is not None or shutil.which("cc") is not None
#: Compiled C of the two forms: equal to the last digits (module docstring: bit-identical where no FMA).
C_RTOL = 1e-12
STEPS = 120
CODEGEN = ["never", pytest.param("always", marks=pytest.mark.skipif(not HAS_CC, reason="no C compiler"))]


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Compiled libraries go to a temporary cache."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def thruster_chain(n=3, mixed=False):
    """n BlueROVs welded side by side, tilted and moving (inflow on every thruster); ``mixed``: the middle
    one with the static PWM map on its first thruster (a layout of two models, evaluated thruster by
    thruster)."""
    rov = load_preset("bluerov-tank")
    mods = []
    for i in range(n):
        thr = rov.thrusters
        if mixed and i == n // 2:
            thr = (dataclasses.replace(thr[0], model=StaticPwmMap()), *thr[1:])
        mods.append(Module(name=f"m{i}", params=rov.params, thrusters=thr))
    X = np.array([state_vector((0.0, 0.338 * i, 0.0), (0.995, 0.0, 0.0998, 0.0), (0.3, -0.1, 0.05, 0.02, 0.0, 0.1))
                  for i in range(n)])  # fmt: skip
    conns = tuple(
        connection_from_poses(f"m{i}", f"m{i + 1}", X[i, :3], X[i, 3:7], X[i + 1, :3], X[i + 1, 3:7],
                              (X[i, :3] + X[i + 1, :3]) / 2)
        for i in range(n - 1)
    )  # fmt: skip
    return Morphology(modules=tuple(mods), connections=conns), X


def pwm_rows(n, steps):
    """A PWM row per step that changes every step (a controller's output), around the benchmark's set."""
    base = np.tile([1650.0, 1600.0, 1350.0, 1400.0, 1560.0, 1460.0], n)
    k = np.arange(steps)[:, None]
    return base + 180.0 * np.sin(0.37 * k + np.arange(6 * n)[None, :])  # through the dead zone and back


def trajectory(system, X, codegen, **kw):
    """``STEPS`` steps with a new PWM row every step and a wrench on every module (drift projection on)."""
    runner = StepRunner(build_stepper(system, 0.005, **kw), codegen=codegen)
    assert runner.mode == ("c" if codegen == "always" else "vm")
    n = system.n
    W = np.tile([0.5, -0.2, 0.3, 0.01, -0.02, 0.03], n)
    done, _ = runner.advance(X.reshape(-1).copy(), W, pwm_rows(n, STEPS), STEPS, check_every=1, tol=1e-10)
    assert done == STEPS
    return runner.out[:STEPS].copy()


@pytest.mark.parametrize("tableau", [RK4, HEUN3], ids=lambda t: t.name)
@pytest.mark.parametrize("method", ["udwadia-kalaba", "composite"])
@pytest.mark.parametrize("baked", [True, False], ids=["baked", "parameters-as-inputs"])
@pytest.mark.parametrize("codegen", CODEGEN)
def test_commands_once_per_step_equal_the_stage_wise_step(tableau, method, baked, codegen):
    """Per-step commands give the states of the stage-wise code (bit-identical in the virtual machine)."""
    mor, X = thruster_chain(mixed=method == "composite")
    system = MorphologySystem(morphology=mor, env=Environment(), options=ConstraintOptions(method=method))
    ref = trajectory(system, X, codegen, baked=baked, tableau=tableau, per_step=False)
    got = trajectory(system, X, codegen, baked=baked, tableau=tableau, per_step=True)
    assert np.all(np.isfinite(ref)) and np.ptp(ref[:, 7]) > 0.05  # the thrusters moved the chain
    if codegen == "never":
        assert np.array_equal(got, ref)
    else:
        assert np.max(np.abs(got - ref)) <= C_RTOL * np.max(np.abs(ref))


def powers(fn):
    """Number of power instructions (``x^p``, the ESC map's RPM law) in an expanded function."""
    ops = (ca.OP_POW, ca.OP_CONSTPOW)
    return sum(fn.instruction_id(k) in ops for k in range(fn.n_instructions()))


@pytest.mark.parametrize("tableau", [RK4, HEUN3], ids=lambda t: t.name)
def test_the_esc_map_is_evaluated_once_per_step(tableau):
    """The step holds one ``pow`` per thruster (the ESC map of spec 03 / 07) instead of one per thruster and
    stage; the step's size shrinks accordingly."""
    mor, _ = thruster_chain(n=2)
    system = MorphologySystem(morphology=mor, env=Environment())
    old = build_stepper(system, 0.005, per_step=False, tableau=tableau)
    new = build_stepper(system, 0.005, tableau=tableau)
    assert old.expanded and new.expanded
    assert powers(old.step_p) == tableau.stages * 12
    assert powers(new.step_p) == 12
    assert new.step_p.n_instructions() < old.step_p.n_instructions() - (tableau.stages - 1) * 12 * 10


@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_libraries_of_the_stage_wise_code_are_not_reused():
    """The cache key is the hash of the C source (``cache.library_key``): the per-step code has another key
    than the stage-wise code of the same morphology, so a library compiled before decision 026 is not loaded."""
    mor, _ = thruster_chain(n=2)
    system = MorphologySystem(morphology=mor, env=Environment())
    cc = cache.find_compiler()
    old = generate_source(build_stepper(system, 0.005, per_step=False))
    new = generate_source(build_stepper(system, 0.005))
    assert cache.library_key(old, cc) != cache.library_key(new, cc)


@pytest.mark.parametrize("method", ["udwadia-kalaba", "composite"])
@pytest.mark.parametrize("codegen", CODEGEN)
def test_compiled_with_controller_equals_the_numpy_reference(method, codegen):
    """Two BlueROVs and the bracket, a 50 Hz controller changing A's PWM, a table on B: the compiled engine
    with per-step commands follows the NumPy engine (whole chain at every stage) to issue 7's tolerance."""
    assert_same(run("numpy", method=method), run("compiled", codegen, method=method))


@pytest.mark.parametrize("codegen", CODEGEN)
def test_parameters_as_inputs_with_controller_equal_the_numpy_reference(codegen):
    """The sweep's form (parameters an input of the step) with per-step commands, against the NumPy engine."""
    ref = run("numpy", method="composite")
    with parameters_as_inputs():
        fast = run("compiled", codegen, method="composite")
    assert fast.runner is not None and fast.runner.stepper.kind != ""
    assert_same(ref, fast)


def table_run(switch_s, backend="compiled"):
    """The pair with the bracket, B's PWM switching from neutral to thrust at ``switch_s``, 40 steps."""
    mor, X = pair_with_bracket()
    table = ModuleInput(pwm_times=np.array([0.0, switch_s]),
                        pwm_values=np.array([[1500.0] * 6, [1700, 1600, 1300, 1400, 1550, 1500]]))  # fmt: skip
    sim = Simulation(mor, X, inputs={"B": table},
                     options=SimOptions(dt=0.005, backend=backend, codegen="never"))  # fmt: skip
    sim.step(40)
    return sim.X.copy()


def test_a_pwm_change_inside_a_step_waits_for_the_next_step():
    """The PWM is sampled at the start of each step and held over it (spec 02): a table switching 2.3 ms into
    the step from 10 ms gives exactly the run switching at 15 ms (the next step), not the one at 10 ms; the
    NumPy engine holds it the same way."""
    mid, next_step, this_step = table_run(0.0123), table_run(0.015), table_run(0.010)
    assert np.array_equal(mid, next_step)
    assert np.max(np.abs(mid - this_step)) > 1e-6
    assert np.allclose(table_run(0.0123, "numpy"), mid, atol=TRAJECTORY_ATOL, rtol=0)
