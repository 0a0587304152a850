"""The composite rigid body (issue 17.2, murkit.multibody.composite): each welded component as one 6-DOF body.

References: the dense Udwadia–Kalaba pseudo-inverse of spec 02 (an independent implementation of the constrained
accelerations), the parallel-axis theorem for the composite mass matrix, the NumPy reference simulation with the
default projection (chains with thrusters and a controller, a tree, a ring), and conservation of the
world-frame impulse of the modules at an impulsive connect.
"""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from test_compiled_equals_reference import FORCE_ATOL, assert_same, run
from test_energy import BALANCE_RTOL, EXAMPLE, PATHS_RTOL, SURGE_PWM
from test_sparse_uk import GRAPHS, welded

from murkit.backend import NUMPY
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import R_from_quat, quat_from_euler, skew
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.multibody.composite import component_states, module_accelerations, module_states
from murkit.multibody.udwadia_kalaba import inverse_sqrt_spd, solve_pinv
from murkit.params import ModuleParams
from murkit.params.preset import load_preset
from murkit.scenario.morphology import load_scenario
from murkit.sim import Event, SimOptions, Simulation
from murkit.sim.constraint_methods import CompositeSolve, ConstantProjection
from murkit.sim.system import ConstraintOptions, MorphologySystem

#: Composite solve vs the dense pseudo-inverse: both round-off on 6x6 solves (the dense path's own error is
#: ~1e-13 relative for these well-conditioned mass matrices).
SOLVE_ATOL = 1e-11
#: Trajectory agreement with the reference demanded by issue 17 (the two differ by floating-point association
#: and by the reference's own ~1e-12 pose projections).
TRAJECTORY_ATOL = 1e-9


def composite(system):
    return MorphologySystem(morphology=system.morphology, env=system.env,
                            options=ConstraintOptions(method="composite"))  # fmt: skip


@pytest.mark.parametrize("graph", GRAPHS)
def test_composite_accelerations_equal_dense_udwadia_kalaba(graph):
    """Chains, a tree, a ring (loop: redundant rows) and a forest: Ad_i M_c^-1 sum Ad_j^T M_j a_u,j equals the
    dense pseudo-inverse solve of the stacked body rows, constraint wrenches included."""
    n, edges = GRAPHS[graph]
    system, X, rng = welded(n, edges, seed=11)
    comp = composite(system)
    assert isinstance(comp.uk_solver, CompositeSolve)
    a_u = rng.normal(0, 1, 6 * n)
    M_inv_sqrt = scipy.linalg.block_diag(*[inverse_sqrt_spd(t.M) for t in system.terms])
    ref = solve_pinv(a_u, system.M, M_inv_sqrt, system.Phi_body, np.zeros(system.Phi_body.shape[0]))
    got = comp.constrained(X, a_u)
    assert np.allclose(got.nu_dot, ref.nu_dot, atol=SOLVE_ATOL, rtol=0)
    assert np.allclose(got.f_c, ref.f_c, atol=SOLVE_ATOL * 100, rtol=0)
    # the module states rebuilt from the component states are the (welded) states themselves
    comps = comp.components
    assert comps.n_components == len(set(system.forest.roots))
    assert np.allclose(module_states(NUMPY, comps, component_states(NUMPY, comps, X)), X, atol=1e-14)


def test_composite_mass_matrix_is_the_parallel_axis_merged_body():
    """Two rigid bodies without added mass, B at r in A's frame with axes C: M_c in A's frame is the merged
    body's [m I, -m S(c); m S(c), I_A + C I_B C^T + parallel-axis terms] about A's origin (Steiner)."""
    pa = ModuleParams(mass=4.0, inertia=[0.1, 0.2, 0.15])
    pb = ModuleParams(mass=6.0, inertia=[0.3, 0.1, 0.25])
    q_a, q_b = quat_from_euler(0.3, -0.2, 0.5), quat_from_euler(-0.4, 0.1, 1.2)
    R_a, R_b = R_from_quat(NUMPY, q_a), R_from_quat(NUMPY, q_b)
    r = np.array([0.1, 0.5, -0.05])
    xa, xb = state_vector((1, 2, 3), q_a), state_vector(np.array([1, 2, 3]) + R_a @ r, q_b)
    mor = Morphology(
        modules=(Module(name="A", params=pa), Module(name="B", params=pb)),
        connections=(connection_from_poses("A", "B", xa[:3], q_a, xb[:3], q_b, xa[:3] + R_a @ r / 2),),
    )
    comps = MorphologySystem(morphology=mor, env=composite_env(),
                             options=ConstraintOptions(method="composite")).components  # fmt: skip
    C = R_a.T @ R_b
    m = pa.mass + pb.mass
    c = pb.mass * r / m
    S_r = skew(NUMPY, r)
    I_a, I_b = np.diag([0.1, 0.2, 0.15]), np.diag([0.3, 0.1, 0.25])
    I_o = I_a + C @ I_b @ C.T - pb.mass * S_r @ S_r  # about A's origin
    expected = np.block([[m * np.eye(3), -m * skew(NUMPY, c)], [m * skew(NUMPY, c), I_o]])
    assert comps.M_c.shape == (1, 6, 6)
    assert np.allclose(comps.M_c[0], expected, atol=1e-12)


def composite_env():
    from murkit.params.vehicle import Environment

    return Environment()


#: The heading controller of the reference scenario commands 300 us of PWM per rad/s of yaw-rate error
#: (test_compiled_equals_reference.heading_controller): a state agreement of 1e-9 allows 300 x 1e-9 us of PWM.
PWM_PER_YAW_RATE = 300.0


def assert_same_controlled(ref, sim):
    """The recorded rows of a run of ``run`` against the reference: everything to 1e-9 but the controller's PWM,
    to its gain times that, and the constraint wrenches to FORCE_ATOL."""
    ta, tb = ref.trajectory(), sim.trajectory()
    assert ta.data.shape == tb.data.shape
    pwm = np.array(["pwm" in c for c in ta.columns()])
    d = np.abs(ta.data - tb.data)
    assert np.array_equal(np.isnan(ta.data), np.isnan(tb.data))
    assert np.nanmax(d[:, ~pwm]) < TRAJECTORY_ATOL
    assert np.nanmax(d[:, pwm]) < PWM_PER_YAW_RATE * TRAJECTORY_ATOL
    assert np.abs(ta.constraint_forces - tb.constraint_forces).max() < FORCE_ATOL
    assert np.allclose(ref.X, sim.X, atol=TRAJECTORY_ATOL, rtol=0)


def test_composite_equals_reference_with_thrusters_controller_and_table():
    """Two BlueROVs and the bracket (3 modules), thrusters through a 50 Hz controller and a PWM table, an
    external wrench: the composite rigid body, NumPy and compiled, equals the Udwadia–Kalaba reference (states,
    angles, thrusts to 1e-9; the controller's PWM to its gain times that)."""
    ref = run("numpy")
    for backend in ("numpy", "compiled"):
        sim = run(backend, method="composite")
        assert sim.system.components is not None and sim.system.components.n_components == 1
        assert_same_controlled(ref, sim)
    # the composite body stays on the welds by construction: no drift projection was needed
    assert sim.runner is not None and sim.runner.projections == 0
    assert sim.max_residuals[0] < 1e-12


def test_composite_follows_the_reference_across_disconnect_and_connect_events():
    """A disconnect at t = 0.5 s and a new weld at t = 1.2 s: the components change at the events (two bodies,
    then one again with the momentum-consistent velocity) and the compiled composite run follows the
    reference."""
    events = (Event(t=0.5, kind="disconnect", a="K", b="B"), Event(t=1.2, kind="connect", a="K", b="B"))
    ref = run("numpy", steps=300, events=events)
    sim = run("compiled", steps=300, events=events, method="composite")
    assert [e["t"] for e in sim.event_log] == pytest.approx([0.5, 1.2])
    assert sim.system.components.n_components == 1
    assert_same_controlled(ref, sim)


def tree_of_five():
    """A tree of five BlueROV-sized modules with different attitudes (a hub and three arms, one of two)."""
    p = load_preset("bluerov-tank").params
    pos = [(0, 0, 0), (0.6, 0, 0), (-0.6, 0, 0), (0, 0.6, 0.1), (0, 1.2, 0.1)]
    att = [(0, 0, 0), (0.2, 0, 0), (0, 0.3, np.pi), (0, 0, np.pi / 2), (0.1, -0.1, np.pi / 2)]
    X = np.array([state_vector(pos[i], quat_from_euler(*att[i]), (0.1, 0, 0, 0, 0, 0.1 * (i == 0)))
                  for i in range(5)])  # fmt: skip
    edges = [(0, 1), (0, 2), (0, 3), (3, 4)]
    conns = tuple(
        connection_from_poses(f"t{a}", f"t{b}", X[a, :3], X[a, 3:7], X[b, :3], X[b, 3:7], (X[a, :3] + X[b, :3]) / 2)
        for a, b in edges
    )  # fmt: skip
    return Morphology(modules=tuple(Module(name=f"t{i}", params=p) for i in range(5)), connections=conns), X


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_tree_composite_equals_reference(backend):
    """A tree (hub with three arms, rotated modules, restoring moments acting) under wrenches on two modules:
    the composite body equals the reference over 300 steps of RK4."""
    mor, X = tree_of_five()
    sims = []
    for b, m in (("numpy", "udwadia-kalaba"), (backend, "composite")):
        sim = Simulation(mor, X, options=SimOptions(backend=b, codegen="never",
                                                    constraints=ConstraintOptions(method=m)))  # fmt: skip
        sim.set_wrench("t4", [2.0, 0.5, -1.0, 0.1, 0.0, 0.3])
        sim.set_wrench("t2", [0.0, -1.0, 0.0, 0.0, 0.2, 0.0])
        sim.step(300)
        sims.append(sim)
    assert_same(*sims)
    assert np.abs(sims[1].X[:, 10:13]).max() > 0.05  # it turned: not a trivial trajectory


def world_impulse(mor, X):
    """Sum over the modules of the world-frame impulse of M_i nu_i (linear part, and angular about {n}'s origin)."""
    lin, ang = np.zeros(3), np.zeros(3)
    for mod, x in zip(mor.modules, X, strict=True):
        M = np.asarray(MorphologySystem(morphology=Morphology(modules=(mod,)), env=composite_env()).M)
        h = M @ x[7:13]
        R = R_from_quat(NUMPY, x[3:7])
        lin += R @ h[:3]
        ang += R @ h[3:] + np.cross(x[:3], R @ h[:3])
    return lin, ang


def test_connect_conserves_the_impulse_and_disconnect_keeps_module_velocities():
    """Two free BlueROVs meet with different velocities; at the connect the merged body's velocity conserves the
    world-frame impulse sum R_i M_i nu_i (the internal impulse of the new weld cancels), and the module states
    lie on the weld; at the disconnect each module keeps its velocity and then moves on its own."""
    p = load_preset("bluerov-tank").params
    mods = (Module(name="a", params=p), Module(name="b", params=p))
    X = np.array([state_vector((0, 0, 0), quat_from_euler(0, 0, 0.2), (0.3, 0, 0.05, 0, 0, 0.2)),
                  state_vector((0.1, 0.4, 0), quat_from_euler(0.1, 0, -0.3), (-0.1, 0.2, 0, 0.1, 0, 0))])  # fmt: skip
    opts = SimOptions(dt=0.005, constraints=ConstraintOptions(method="composite"))
    sim = Simulation(Morphology(modules=mods), X, options=opts)
    lin0, ang0 = world_impulse(sim.system.morphology, sim.X)
    sim.connect("a", "b")
    lin1, ang1 = world_impulse(sim.system.morphology, sim.X)
    assert np.allclose(lin1, lin0, atol=1e-12) and np.allclose(ang1, ang0, atol=1e-12)
    assert max(sim.system.residuals(sim.X)) < 1e-12  # poses and velocities on the new weld
    assert sim.system.components.n_components == 1
    sim.step(100)
    before = sim.X.copy()
    sim.disconnect("a", "b")
    assert np.array_equal(sim.X, before)  # each module keeps its state
    assert sim.system.components.n_components == 2
    sim.set_wrench("a", [5, 0, 0, 0, 0, 0])
    sim.step(200)
    assert np.abs(sim.X[0, 7:13] - before[0, 7:13]).max() > 1e-2  # a accelerates, b does not follow
    assert abs(sim.X[1, 7] - before[1, 7]) < abs(sim.X[0, 7] - before[0, 7])


def test_composite_needs_the_body_form_and_an_inconsistent_loop_uses_the_reference():
    """'composite' with the NED rows or Baumgarte gains is refused; a ring whose last weld disagrees with the
    others (1e-4 rad) is not a rigid body: the Udwadia–Kalaba pseudo-inverse solves it."""
    with pytest.raises(ValueError, match="composite"):
        ConstraintOptions(form="ned", method="composite")
    with pytest.raises(ValueError, match="composite"):
        ConstraintOptions(method="composite", baumgarte=(1.0, 1.0))
    n, edges = GRAPHS["ring"]
    system, _, _ = welded(n, edges)
    conns = list(system.morphology.connections)
    c = conns[-1]
    q = c.q_rel + np.array([0.0, 1e-4, 0.0, 0.0])
    conns[-1] = type(c)(a=c.a, b=c.b, r_a=c.r_a, r_b=c.r_b, q_rel=q / np.linalg.norm(q))
    bad = composite(system).with_connections(tuple(conns))
    assert bad.components is None
    assert isinstance(bad.uk_solver, ConstantProjection)  # the dense projection P of the reference


def test_module_accelerations_of_free_modules_are_their_own():
    """Without welds every module is its own component: the composite solve returns nu_dot_u unchanged."""
    n, _ = GRAPHS["forest with a free module"]
    system, _, rng = welded(n, [])
    comps = composite(system).components
    a_u = rng.normal(0, 1, (n, 6))
    assert np.allclose(module_accelerations(comps, a_u), a_u, atol=1e-13)


def test_energy_balance_closes_for_the_composite_body():
    """Two BlueROVs and the bracket (examples/bluerov-pair-straight.yaml) under surge thrust, composite body in
    both engines: thruster work = change of stored energy + dissipation (the welds do no work), to the
    reference's BALANCE_RTOL, and the two engines integrate the same powers."""
    sc = load_scenario(EXAMPLE)
    runs = []
    for backend in ("numpy", "compiled"):
        opts = dataclasses.replace(sc.options, energy=True, backend=backend, codegen="never",
                                   constraints=ConstraintOptions(method="composite"))  # fmt: skip
        sim = Simulation(sc.morphology, sc.X0, env=sc.env, options=opts)
        for name in ("port_rov", "starboard_rov"):
            sim.set_pwm(name, SURGE_PWM)
        sim.run_until(1.5)
        e = sim.energy()
        assert e.thruster_work.sum() > 10.0 and e.dissipated.sum() > 0.0
        assert e.relative_error < BALANCE_RTOL, e.to_dict()
        runs.append(e)
    assert np.allclose(runs[0].thruster_work, runs[1].thruster_work, rtol=PATHS_RTOL, atol=0.0)
    assert np.allclose(runs[0].dissipated, runs[1].dissipated, rtol=PATHS_RTOL, atol=0.0)


def test_the_default_docks_free_modules_into_a_composite_body_and_says_so():
    """With the default options two free BlueROVs are integrated module by module (nothing welded), become one
    composite body at the connect (decision 013: the default where it applies) with the world-frame impulse
    conserved as in the test above, and ``constraint_summary`` (summary.json's ``constraint_method``) names
    both methods in the order they ran."""
    p = load_preset("bluerov-tank").params
    mods = (Module(name="a", params=p), Module(name="b", params=p))
    X = np.array([state_vector((0, 0, 0), quat_from_euler(0, 0, 0.2), (0.3, 0, 0.05, 0, 0, 0.2)),
                  state_vector((0.1, 0.4, 0), quat_from_euler(0.1, 0, -0.3), (-0.1, 0.2, 0, 0.1, 0, 0))])  # fmt: skip
    sim = Simulation(Morphology(modules=mods), X, options=SimOptions(dt=0.005))
    assert sim.system.components is None and sim.constraint_summary() == {"constraint_method": "none"}
    sim.step(20)
    lin0, ang0 = world_impulse(sim.system.morphology, sim.X)
    sim.connect("a", "b")
    lin1, ang1 = world_impulse(sim.system.morphology, sim.X)
    assert np.allclose(lin1, lin0, atol=1e-12) and np.allclose(ang1, ang0, atol=1e-12)
    assert sim.system.components is not None and sim.system.components.n_components == 1
    sim.step(20)
    assert sim.constraint_summary() == {"constraint_method": "none+composite"}
    assert sim.max_residuals[0] < 1e-12
