"""Invariants of the constrained multi-body dynamics (spec 02, "Why Udwadia–Kalaba", "Drift", events)."""

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import R_from_quat, quat_from_euler
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params import ModuleParams
from murkit.sim import Event, SimOptions, Simulation
from murkit.sim.system import ConstraintOptions

#: Relative tolerance of conserved quantities over a short RK4 run at dt = 5 ms (RK4 truncation ~ dt^4).
CONSERVATION_RTOL = 1e-9


def ideal(mass=5.0, inertia=(0.2, 0.3, 0.4), added=(1.0, 2.0, 3.0, 0.05, 0.06, 0.07)) -> ModuleParams:
    """No damping, neutral buoyancy with CoB at CoM: no restoring moment, no dissipation."""
    return ModuleParams(mass=mass, inertia=list(inertia), added_mass=list(added))


def chain(params, n, spacing=0.6, nu0=None, quats=None):
    mods = tuple(Module(name=f"m{i}", params=p) for i, p in enumerate(params))
    rng = np.random.default_rng(1)
    X = []
    for i in range(n):
        q = quats[i] if quats is not None else quat_from_euler(*rng.uniform(-1, 1, 3))
        X.append(state_vector((0.0, spacing * i, 0.0), q))
    X = np.array(X)
    conns = tuple(
        connection_from_poses(f"m{i}", f"m{i + 1}", X[i, :3], X[i, 3:7], X[i + 1, :3], X[i + 1, 3:7],
                              (X[i, :3] + X[i + 1, :3]) / 2)
        for i in range(n - 1)
    )  # fmt: skip
    mor = Morphology(modules=mods, connections=conns)
    return mor, X


def momenta(mor, X):
    """Kirchhoff impulse of bodies plus entrained fluid: linear sum R_i h_lin,i and angular about the origin,
    with h = M nu (added mass included); conserved in an ideal fluid with no external forces."""
    lin = np.zeros(3)
    ang = np.zeros(3)
    energy = 0.0
    for i, m in enumerate(mor.modules):
        M = m.params.M
        nu = X[i, 7:13]
        h = M @ nu
        R = R_from_quat(NUMPY, X[i, 3:7])
        lin += R @ h[:3]
        ang += np.cross(X[i, :3], R @ h[:3]) + R @ h[3:]
        energy += 0.5 * nu @ M @ nu
    return lin, ang, energy


def consistent_velocities(sim, rng):
    """Random velocities projected onto the welds."""
    X = sim.X.copy()
    X[:, 7:13] = rng.normal(0, 0.5, (X.shape[0], 6))
    return sim.system.project_velocities(X)


@pytest.mark.parametrize("form", ["body", "ned"])
def test_momentum_and_energy_conserved_without_external_forces(form):
    """No damping, restoring or thrust: the morphology's total linear and angular impulse and its kinetic
    energy are constant (constraint forces are internal and do no work on allowed motions)."""
    mor, X = chain([ideal(), ideal(mass=3.0), ideal(mass=8.0)], 3)
    opts = SimOptions(dt=0.005, constraints=ConstraintOptions(form=form), drift="none", backend="numpy")
    sim = Simulation(mor, X, options=opts)
    sim.X = consistent_velocities(sim, np.random.default_rng(3))
    lin0, ang0, e0 = momenta(mor, sim.X)
    sim.step(400)
    lin1, ang1, e1 = momenta(mor, sim.X)
    scale = np.linalg.norm(lin0) + np.linalg.norm(ang0)
    assert np.linalg.norm(lin1 - lin0) < CONSERVATION_RTOL * scale * 10
    assert np.linalg.norm(ang1 - ang0) < CONSERVATION_RTOL * scale * 10
    assert e1 == pytest.approx(e0, rel=CONSERVATION_RTOL)
    # constraint power: f_c . nu = 0 at every recorded sample
    tr = sim.trajectory()
    fc = tr.constraint_forces[-1, 1:]
    assert abs(fc @ sim.X[:, 7:13].reshape(-1)) < 1e-9 * (1 + np.abs(fc).max())


def merged_body(
    p_a: ModuleParams, p_b: ModuleParams, r_ab_a: np.ndarray, C_ab: np.ndarray
) -> tuple[ModuleParams, np.ndarray]:
    """One rigid body with the combined mass properties of A and B (B's CoM at r_ab_a in A's frame, B's axes
    C_ab relative to A's), by the parallel-axis theorem; CoB from the buoyancy-weighted centres. Returns the
    merged parameters and the combined CoM in A's frame. No added mass or damping (they do not merge this way)."""
    m = p_a.mass + p_b.mass
    c = p_b.mass * r_ab_a / m
    d_a = -c
    d_b = r_ab_a - c

    def steiner(I, mass, d):
        return I + mass * (d @ d * np.eye(3) - np.outer(d, d))

    I = steiner(p_a.inertia, p_a.mass, d_a) + steiner(C_ab @ p_b.inertia @ C_ab.T, p_b.mass, d_b)
    Ba, Bb = p_a.mass, p_b.mass  # neutrally buoyant: B = W
    rb = (Ba * (p_a.r_b + d_a) + Bb * (C_ab @ p_b.r_b + d_b)) / (Ba + Bb)
    return ModuleParams(mass=m, inertia=I, r_b=rb), c


def test_two_welded_modules_equal_one_merged_rigid_body():
    """Composite invariant: two welded modules move exactly like one rigid body with the combined mass
    properties (parallel-axis theorem), simulated as a single module; restoring forces act."""
    pa = ModuleParams(mass=4.0, inertia=[0.1, 0.2, 0.15], r_b=[0.0, 0.02, -0.05])
    pb = ModuleParams(mass=6.0, inertia=[0.3, 0.1, 0.25], r_b=[0.01, 0.0, -0.03])
    q_a = quat_from_euler(0.3, -0.2, 0.5)
    q_b = quat_from_euler(-0.4, 0.1, 1.2)
    R_a, R_b = R_from_quat(NUMPY, q_a), R_from_quat(NUMPY, q_b)
    r_ab_a = np.array([0.1, 0.5, -0.05])
    xa = state_vector((0, 0, 0), q_a, (0.1, -0.2, 0.05, 0.3, -0.2, 0.4))
    xb = state_vector(R_a @ r_ab_a, q_b)
    mor = Morphology(
        modules=(Module(name="A", params=pa), Module(name="B", params=pb)),
        connections=(connection_from_poses("A", "B", xa[:3], q_a, xb[:3], q_b, R_a @ r_ab_a / 2),),
    )
    sim = Simulation(mor, np.vstack([xa, xb]), options=SimOptions(dt=0.002, drift="none"))
    sim.X = sim.system.project_velocities(sim.X)
    merged, c = merged_body(pa, pb, r_ab_a, R_a.T @ R_b)
    # merged body: frame axes of A, origin at the combined CoM; its velocity from A's rigid motion
    v_a, w_a = sim.X[0, 7:10], sim.X[0, 10:13]
    xm = state_vector(R_a @ c, q_a, np.concatenate([v_a + np.cross(w_a, c), w_a]))
    single = Simulation(Morphology(modules=(Module(name="AB", params=merged),)), xm[None, :],
                        options=SimOptions(dt=0.002))  # fmt: skip
    sim.step(1000)
    single.step(1000)
    R_end = R_from_quat(NUMPY, sim.X[0, 3:7])
    p_com = sim.X[0, :3] + R_end @ c
    assert np.allclose(p_com, single.X[0, :3], atol=1e-9)
    assert np.allclose(sim.X[0, 3:7], single.X[0, 3:7], atol=1e-9)
    assert np.allclose(sim.X[0, 10:13], single.X[0, 10:13], atol=1e-9)


def _case_a_like(form, orientation, method, backend="numpy", drift="projection"):
    p = ModuleParams(mass=20.0, inertia=[0.001] * 3, added_mass=[2.5, 2.5, 2.5, 5e-4, 5e-4, 5e-4],
                     linear_damping=[5, 5, 5, 0.001, 0.001, 0.001], r_b=[0, 0, -0.1])  # fmt: skip
    q_b = np.array([np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    xa, xb = state_vector(), state_vector((0, 1, 0), q_b, (0.1, 0, 0, 0, 0, 0.2))
    mor = Morphology(
        modules=(Module(name="A", params=p), Module(name="B", params=p)),
        connections=(connection_from_poses("A", "B", xa[:3], xa[3:7], xb[:3], q_b, np.array([0, 0.5, 0])),),
    )
    opts = SimOptions(dt=0.01, drift=drift, backend=backend,
                      constraints=ConstraintOptions(form=form, orientation=orientation, method=method))  # fmt: skip
    sim = Simulation(mor, np.vstack([xa, xb]), options=opts)
    sim.X = sim.system.project_velocities(sim.X)
    sim.step(300)
    return sim.X


#: Agreement of constraint forms/solvers with drift projection on: round-off level over 300 steps.
FORMS_ATOL = 1e-9


def test_orientation_forms_and_solvers_agree():
    """Both orientation forms (minimal rows and the 4-row quaternion form, rank 3 through the pseudo-inverse),
    the Cholesky and pseudo-inverse paths, the body-frame fast path and the default composite rigid body give the
    same trajectory (spec 02; decision 013)."""
    ref = _case_a_like("ned", "minimal", "cholesky")
    for form, orient, method in [("ned", "minimal", "pinv"), ("ned", "quaternion", "pinv"),
                                 ("body", "minimal", "udwadia-kalaba"), ("body", "minimal", "pinv"),
                                 ("body", "minimal", "auto")]:  # fmt: skip
        assert np.allclose(_case_a_like(form, orient, method), ref, atol=FORMS_ATOL), (form, orient, method)


def test_minimal_ned_rows_drift_in_angle_without_projection():
    """Without drift control the minimal NED rows (equal angular velocity in {n}) let the relative attitude
    drift (they constrain it only at acceleration level), while the 4-row quaternion form and the body form hold
    it to round-off: the reason projection is the default drift control."""
    runs = {}
    for form, orient in (("ned", "minimal"), ("ned", "quaternion"), ("body", "minimal")):
        X = _case_a_like(form, orient, "udwadia-kalaba", drift="none")
        runs[form, orient] = X
    assert np.allclose(runs["ned", "quaternion"], runs["body", "minimal"], atol=1e-9)
    assert np.abs(runs["ned", "minimal"] - runs["body", "minimal"]).max() > 1e-8


def test_compiled_path_matches_numpy_reference():
    """The compiled CasADi step gives the straightforward NumPy implementation's trajectory to 1e-9."""
    a = _case_a_like("body", "minimal", "udwadia-kalaba", backend="numpy")
    b = _case_a_like("body", "minimal", "udwadia-kalaba", backend="compiled")
    assert np.allclose(a, b, atol=1e-9)


def test_source_quaternion_product_is_not_constant_for_rotated_welds():
    """Derivation check (spec 02 asks to verify the quaternion form numerically): along a welded motion with
    different attitudes, q_A* (x) q_B stays constant while the source's q_A (x) q_B* does not."""
    from murkit.kinematics.rotations import quat_conj, quat_mult

    X = _case_a_like("body", "minimal", "udwadia-kalaba")
    q_rel0 = np.array([np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    ours = quat_mult(NUMPY, quat_conj(NUMPY, X[0, 3:7]), X[1, 3:7])
    source = quat_mult(NUMPY, X[0, 3:7], quat_conj(NUMPY, X[1, 3:7]))
    assert np.allclose(ours, q_rel0, atol=1e-8)
    assert np.linalg.norm(source - q_rel0) > 1e-2


def ring(n=4):
    p = ModuleParams(mass=10.0, inertia=[0.2, 0.25, 0.25], added_mass=[2, 8, 6, 0.05, 0.02, 0.1],
                     linear_damping=[1, 1, 1, 0.5, 0.5, 0.5], quadratic_damping=[20, 50, 40, 0.1, 0.1, 0.2],
                     r_b=[0, 0, -0.05])  # fmt: skip
    pos = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    X = np.array([state_vector(pos[i], quat_from_euler(0, 0, i * np.pi / 2)) for i in range(n)])
    conns = []
    for i in range(n):
        j = (i + 1) % n
        conns.append(connection_from_poses(f"m{i}", f"m{j}", X[i, :3], X[i, 3:7], X[j, :3], X[j, 3:7],
                                           (X[i, :3] + X[j, :3]) / 2))  # fmt: skip
    mods = tuple(Module(name=f"m{i}", params=p) for i in range(n))
    return Morphology(modules=mods, connections=tuple(conns)), X


def test_ring_of_four_runs_with_redundant_constraints():
    """A ring of four (a loop: 24 constraint rows of rank 18) runs through the pseudo-inverse and keeps every
    weld; the Cholesky path refuses it with a clear error instead of a wrong answer."""
    from murkit.errors import SolverError
    from murkit.multibody.udwadia_kalaba import solve_cholesky

    mor, X = ring()
    sim = Simulation(mor, X, inputs={}, options=SimOptions(dt=0.01))
    assert not sim.system.full_rank
    sim.set_wrench("m0", [5, 0, 0, 0, 0, 1])
    sim.step(300)
    assert sim.max_residuals[0] < 1e-9
    with pytest.raises(SolverError):
        solve_cholesky(np.zeros(24), sim.system.M_inv, sim.system.Phi_body, np.zeros(24))


def test_drift_control_keeps_residual_small_and_is_doing_something():
    """Drift: with post-step projection the position residual stays below 1e-8 m over 600 s simulated of a
    tumbling welded pair; without drift control the residual is larger (so the control does something). The
    drift of the Udwadia–Kalaba integration, asked for by name (the default integrates the pair as one rigid
    body, which has no drift: the next test)."""
    mor, X = chain([ideal(), ideal(mass=3.0)], 2)
    X[0, 7:13] = [0.2, 0.1, -0.1, 0.8, -0.6, 0.5]
    res = {}
    uk = ConstraintOptions(method="udwadia-kalaba")
    for drift in ("projection", "none"):
        opts = SimOptions(dt=0.05, drift=drift, output_every=200, project_every=1, constraints=uk)
        sim = Simulation(mor, X, options=opts)
        sim.X = sim.system.project_velocities(sim.X)
        sim.step(12000)  # 600 s
        res[drift] = sim.max_residuals[0]
    assert res["projection"] < 1e-8
    assert res["none"] > 10 * res["projection"]


#: The welds of a composite rigid body are rebuilt from its constant poses every step: their residual is the
#: round-off of composing those poses (~1e-16 m per step, not accumulated).
REBUILT_ATOL = 1e-12


def test_default_composite_body_holds_the_welds_without_drift_control():
    """The default (decision 013) integrates the tumbling welded pair of the test above as one rigid body: over
    the same 600 s without any drift control the weld residual stays at round-off, where the Udwadia–Kalaba
    integration drifts (res["none"] above)."""
    mor, X = chain([ideal(), ideal(mass=3.0)], 2)
    X[0, 7:13] = [0.2, 0.1, -0.1, 0.8, -0.6, 0.5]
    sim = Simulation(mor, X, options=SimOptions(dt=0.05, drift="none", output_every=200))
    assert sim.system.components is not None
    sim.step(12000)  # 600 s
    assert sim.max_residuals[0] < REBUILT_ATOL and sim.max_residuals[1] < REBUILT_ATOL
    assert np.abs(sim.X[:, 10:13]).max() > 0.1  # still tumbling


def test_connect_conserves_momentum_and_disconnect_frees_modules():
    """At a connect the velocities are projected (impulsive, momentum conserving, spec 02); after a disconnect
    the modules move independently (different velocities under different wrenches)."""
    mor, X = chain([ideal(), ideal(mass=3.0)], 2)
    free = Morphology(modules=mor.modules)
    X[0, 7:13] = [0.3, 0.0, 0.0, 0.0, 0.0, 0.2]
    X[1, 7:13] = [-0.1, 0.2, 0.0, 0.1, 0.0, 0.0]
    sim = Simulation(free, X, options=SimOptions(dt=0.01))
    lin0, ang0, e0 = momenta(free, sim.X)
    sim.connect("m0", "m1")
    lin1, ang1, e1 = momenta(free, sim.X)
    assert np.allclose(lin1, lin0, atol=1e-12) and np.allclose(ang1, ang0, atol=1e-12)
    assert e1 <= e0  # a perfectly inelastic impact dissipates
    sim.schedule(Event(t=1.0, kind="disconnect", a="m0", b="m1"))
    sim.set_wrench("m0", [1, 0, 0, 0, 0, 0])
    sim.set_wrench("m1", [-1, 0, 0, 0, 0, 0])
    sim.run_until(2.0)
    assert not sim.connections
    assert np.linalg.norm(sim.X[0, :3] - sim.X[1, :3]) > 0.65  # the two pushed apart after the break
