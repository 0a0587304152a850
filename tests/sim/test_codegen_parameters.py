"""Module parameters as an input of the compiled step (issue 17, build item 3; decision 021).

References: the graphs with the parameters baked in as constants (murkit's code before this change and the
default outside sweeps, ``build_stepper(..., baked=True)``) and the NumPy engine (an independent implementation of spec 02's
loop). The parameterised step must give the same states as both, in CasADi's virtual machine and in compiled C,
on chains, a tree, a ring, a forest and composite bodies; and morphologies that differ only in their module
parameters must share one set of graphs and one C library (the C source does not contain the numbers).
"""

import dataclasses
import shutil

import numpy as np
import pytest
from test_sparse_uk import GRAPHS, welded

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params import ModuleParams
from murkit.params.preset import load_preset
from murkit.params.vehicle import Environment
from murkit.sim import ModuleInput, SimOptions, Simulation
from murkit.sim.codegen import StepRunner, build_stepper
from murkit.sim.codegen.driver import generate_source
from murkit.sim.codegen.parameters import TEMPLATES, Lift, parameter_values, parameters_as_inputs
from murkit.sim.system import ConstraintOptions, MorphologySystem

#: Same arithmetic, only the constants read from memory instead of folded into the code: agreement to the
#: last digits (issue 17.3 asks for 1e-12).
SAME_ATOL = 1e-12
#: The compiled engines against the NumPy reference: the trajectory tolerance of issue 7
#: (tests/sim/test_compiled_equals_reference.py).
TRAJECTORY_ATOL = 1e-9
STEPS = 200

HAS_CC = shutil.which("gcc") is not None or shutil.which("cc") is not None


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Compiled libraries go to a temporary cache."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def system_of(graph, method="auto"):
    """A welded morphology of ``test_sparse_uk`` (distinct modules) with a constraint method, and its state."""
    n, edges = GRAPHS[graph]
    system, X, _ = welded(n, edges, seed=5)
    return dataclasses.replace(system, options=ConstraintOptions(method=method)), X


def run_steps(stepper, X, codegen, steps=STEPS):
    """``steps`` RK4 steps under a fixed wrench on every module, projecting every step above 1e-12."""
    runner = StepRunner(stepper, codegen=codegen)
    if codegen == "always":
        assert runner.mode == "c"
    n = stepper.n_modules
    W = np.tile([1.0, -0.5, 0.3, 0.02, -0.01, 0.03], n)
    U = np.zeros(max(1, sum(stepper.n_thrusters)))[: sum(stepper.n_thrusters)]
    x, out = X.reshape(-1).copy(), []
    left = steps
    while left:
        done, _ = runner.advance(x, W, U, min(left, 100), check_every=1, tol=1e-12)
        assert done == min(left, 100)
        out.append(runner.out[:done].copy())
        x = runner.out[done - 1].copy()
        left -= done
    return np.concatenate(out), runner


CASES = [(g, "auto") for g in GRAPHS] + [("tree", "composite"), ("chain", "composite"), ("ring", "composite")]


@pytest.mark.parametrize(("graph", "method"), CASES)
@pytest.mark.parametrize("codegen", ["never", pytest.param("always", marks=pytest.mark.skipif(not HAS_CC, reason="no C compiler"))])  # fmt: skip
def test_parameterised_step_equals_the_baked_step(graph, method, codegen):
    """The step with the parameters as an input gives the states of the step with them baked in (same
    arithmetic), in the virtual machine and in C, with the drift projection inside the loop."""
    system, X = system_of(graph, method)
    ref, _ = run_steps(build_stepper(system, 0.01, baked=True), X, codegen)
    got, runner = run_steps(build_stepper(system, 0.01, baked=False), X, codegen)
    assert np.max(np.abs(got - ref)) <= SAME_ATOL
    # and the recorded quantities (constraint wrenches f_c = M (a_c - a_u) use the lifted mass matrices)
    W = np.tile([1.0, -0.5, 0.3, 0.02, -0.01, 0.03], system.n)[None].repeat(5, 0)
    U = np.zeros((5, 0))
    base = StepRunner(build_stepper(system, 0.01, baked=True), codegen=codegen)
    for a, b in zip(runner.outputs(got[:5], W, U), base.outputs(got[:5], W, U), strict=True):
        assert np.max(np.abs(a - b), initial=0.0) <= SAME_ATOL * max(1.0, np.max(np.abs(b), initial=0.0))


def bluerov_pair(mass_scale=1.0, damping_x=None):
    """Two welded BlueROVs side by side (thrusters on), one module's mass and surge damping changed."""
    rov = load_preset("bluerov-tank")
    pB = rov.params
    if damping_x is not None:
        d = np.array(pB.linear_damping, dtype=float)
        d[0] = damping_x
        pB = dataclasses.replace(pB, linear_damping=d)
    pB = dataclasses.replace(pB, mass=pB.mass * mass_scale)
    mods = (
        Module(name="A", params=rov.params, thrusters=rov.thrusters),
        Module(name="B", params=pB, thrusters=rov.thrusters),
    )
    X = np.array([state_vector((0, 0, 0), (1, 0, 0, 0), (0.1, 0, 0, 0, 0, 0.05)),
                  state_vector((0, 0.4, 0), (1, 0, 0, 0), (0.1, 0, 0, 0, 0, 0.05))])  # fmt: skip
    conn = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], (0.0, 0.2, 0.0))
    return Morphology(modules=mods, connections=(conn,)), X


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_simulation_with_drawn_parameters_equals_the_numpy_reference(backend):
    """Through :class:`Simulation`: a BlueROV pair whose B module has another mass and surge damping (the
    values a sweep draws) follows the NumPy engine; the compiled run uses the parameterised library."""
    mor, X = bluerov_pair(mass_scale=1.07, damping_x=7.5)
    pwm = {
        "A": ModuleInput(
            pwm_times=np.array([0.0]), pwm_values=np.array([[1600, 1550, 1450, 1400, 1500, 1500]])
        ),
        "B": ModuleInput(pwm_times=np.array([0.0]), pwm_values=np.array([[1580.0] * 6])),
    }
    runs = {}
    for b in ("numpy", backend):
        opts = SimOptions(dt=0.01, backend=b, codegen="always" if HAS_CC else "never")
        with parameters_as_inputs():
            sim = Simulation(mor, X, inputs=pwm, options=opts)
            sim.run_until(2.0)
        if b == "compiled":
            assert sim.runner is not None and sim.runner.stepper.kind  # the parameterised step ran
        runs[b] = sim.trajectory("t").data
    assert np.max(np.abs(runs[backend] - runs["numpy"])) <= TRAJECTORY_ATOL


def test_a_kind_is_built_once_and_its_source_does_not_hold_the_parameters():
    """Two morphologies that differ only in module parameters share the graphs (one build in the process) and
    the C source, hence one library; their parameter vectors differ exactly where the parameters do."""
    TEMPLATES.clear()
    s1 = MorphologySystem(morphology=bluerov_pair(1.0, 4.0)[0], env=Environment())
    s2 = MorphologySystem(morphology=bluerov_pair(1.05, 6.0)[0], env=Environment())
    a, b = build_stepper(s1, 0.01, baked=False), build_stepper(s2, 0.01, baked=False)
    assert a.kind == b.kind and a.step_p is b.step_p
    assert not np.array_equal(a.params, b.params)
    assert generate_source(a) == generate_source(b)
    baked = [generate_source(build_stepper(s, 0.01, baked=True)) for s in (s1, s2)]
    assert baked[0] != baked[1]  # the old path: one source (one library) per parameter set
    # another structure is another kind: no thrusters on B, or a coefficient that is zero (a structural zero
    # of the lifted constant: the preset's surge damping X_u is 0)
    assert (
        build_stepper(
            MorphologySystem(morphology=bluerov_pair()[0], env=Environment()), 0.01, baked=False
        ).kind
        != a.kind
    )
    mods = (s1.morphology.modules[0], dataclasses.replace(s1.morphology.modules[1], thrusters=()))
    s3 = MorphologySystem(morphology=Morphology(modules=mods, connections=s1.morphology.connections),
                          env=Environment())  # fmt: skip
    assert build_stepper(s3, 0.01, baked=False).kind != a.kind


def test_parameter_vector_follows_the_lifted_constants():
    """The parameter vector holds the nonzeros of each lifted constant (column-major, CasADi's order): a
    module's mass enters its mass matrix M and its weight W, so scaling the mass changes those entries."""
    lift = Lift("numeric")
    M = np.array([[2.0, 0.0], [0.5, 3.0]])
    lift(M)
    lift(4.0)
    lift(np.zeros(3))
    assert lift.concatenated().tolist() == [2.0, 0.5, 3.0, 4.0]
    sym = Lift("symbolic")
    s = sym(M)
    assert s.nnz() == 3 and sym.vector().numel() == 3
    with pytest.raises(ValueError, match="mode"):
        Lift("other")
    s1 = MorphologySystem(morphology=bluerov_pair()[0], env=Environment())
    s2 = MorphologySystem(morphology=bluerov_pair(1.1)[0], env=Environment())
    p1, pat1 = parameter_values(s1, lambda s: [])
    p2, pat2 = parameter_values(s2, lambda s: [])
    assert pat1 == pat2 and p1.shape == p2.shape
    assert 0 < np.count_nonzero(p1 != p2) < p1.size


def test_simulations_outside_a_sweep_keep_the_baked_step():
    """Outside :func:`parameters_as_inputs` the default stays the baked graphs (their rounding is what the
    chaotic reference runs pin, decision 021); inside it the default is the parameterised step."""
    system = MorphologySystem(morphology=bluerov_pair()[0], env=Environment())
    assert build_stepper(system, 0.01).kind == ""
    with parameters_as_inputs():
        assert build_stepper(system, 0.01).kind != ""
        with parameters_as_inputs(False):
            assert build_stepper(system, 0.01).kind == ""
    assert build_stepper(system, 0.01).kind == ""


def test_free_module_without_thrusters_has_its_mass_as_parameter():
    """A single free module: one kind function, its terms in P; doubling the mass halves the acceleration under
    the same wrench (Newton's second law with the mass matrix M = m I + M_A, no added mass here)."""

    def step_of(mass):
        p = ModuleParams(mass=mass, inertia=np.diag([0.2, 0.3, 0.4]))
        mor = Morphology(modules=(Module(name="m", params=p),))
        return build_stepper(MorphologySystem(morphology=mor, env=Environment()), 0.01, baked=False)

    a, b = step_of(10.0), step_of(20.0)
    assert a.step_p is b.step_p
    x0 = state_vector((0, 0, 0), (1, 0, 0, 0), (0, 0, 0, 0, 0, 0))
    W = np.array([2.0, 0, 0, 0, 0, 0])
    va = float(np.asarray(a.step(x0, W, np.zeros(0))).reshape(-1)[7])
    vb = float(np.asarray(b.step(x0, W, np.zeros(0))).reshape(-1)[7])
    assert va == pytest.approx(2.0 / 10.0 * 0.01, rel=1e-9)
    assert vb == pytest.approx(va / 2.0, rel=1e-9)
