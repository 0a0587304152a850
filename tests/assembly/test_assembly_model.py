"""The composite model from the simulator's physics: agreement with the independent NED-form Udwadia–Kalaba
solve, the composite mass by the parallel-axis rule, the hover wrench by hand, the linearisation against a
nonlinear simulation, and closed-loop stability of the LQR for 1- to 4-module morphologies."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from assembly_morphologies import WIDTH, build

from murkit.assembly.controller import design_assembly
from murkit.assembly.frame import assembly_frame
from murkit.assembly.linearise import component_system, composite_rhs
from murkit.assembly.lqr import zoh
from murkit.assembly.mpc import AssemblyMpc
from murkit.backend import NUMPY
from murkit.kinematics.rotations import R_from_quat, quat_from_euler
from murkit.params.vehicle import Environment
from murkit.sim.simulation import SimOptions, Simulation
from murkit.sim.system import ConstraintOptions, MorphologySystem

#: Two solves of the same constrained dynamics (constant body rows + projection vs NED rows + Cholesky).
RHS_ATOL = 1e-9
ENV = Environment()


def _composite(name):
    morph, X = build(name)
    return morph, X, design_assembly(morph, X, morph.names, env=ENV)


@pytest.mark.parametrize("name", ["side-pair", "l-triple", "ring4"])
def test_composite_rhs_matches_the_ned_form_solve(name):
    """At a tumbling, drifting state in a current, the composite f(z, tau) equals the simulator's NED-form
    Udwadia–Kalaba accelerations (spec 02's reference path, solved independently of P_body), mapped to {a}."""
    morph, _, built = _composite(name)
    frame = built.frame
    env = Environment(current_n=np.array([0.15, -0.1, 0.05]))
    f = composite_rhs(component_system(morph, frame, env), frame)
    rng = np.random.default_rng(3)
    for _ in range(3):
        z = np.concatenate([rng.normal(size=3), rng.uniform(-0.5, 0.5, 3), rng.normal(scale=0.3, size=6)])
        tau = rng.normal(scale=5.0, size=6)
        q = quat_from_euler(*z[3:6])
        Xs = frame.module_states(z[0:3], q, z[6:12])
        ned = MorphologySystem(morphology=morph, env=env, options=ConstraintOptions(form="ned"))
        w = (frame.G_pinv.T @ tau).reshape(frame.k, 6)
        Xdot, _ = ned.rhs(Xs, w)
        nu_dot_a = frame.G_pinv @ Xdot[:, 7:13].reshape(-1)
        got = np.asarray(f(z, tau)).reshape(-1)
        np.testing.assert_allclose(got[6:12], nu_dot_a, atol=RHS_ATOL)
        np.testing.assert_allclose(got[0:3], _R(q) @ z[6:9], atol=RHS_ATOL)


def _R(q):
    return np.asarray(R_from_quat(NUMPY, q))


def test_composite_mass_by_the_parallel_axis_rule(preset):
    """Side-by-side pair about its combined CoM (hand values): surge 2 (m + X_udot) = 28.0 kg; roll
    2 (I_xx + K_pdot) + 2 (m + Z_wdot) (0.169 m)^2 = 1.9389 kg m^2 (a roll about x moves each vehicle in
    heave); yaw 2 (I_zz + N_rdot) + 2 (m + X_udot) (0.169 m)^2 (a yaw moves them in surge); pitch has no
    lever arm (both CoMs on the y axis)."""
    _, _, built = _composite("side-pair")
    M = built.model.M
    p = preset.params
    m = p.mass
    Xu, Yv, Zw, Kp, Mq, Nr = p.added_mass
    d = WIDTH / 2
    assert M[0, 0] == pytest.approx(2 * (m + Xu), rel=1e-12)
    assert M[1, 1] == pytest.approx(2 * (m + Yv), rel=1e-12)
    assert M[3, 3] == pytest.approx(2 * (p.inertia[0, 0] + Kp) + 2 * (m + Zw) * d**2, rel=1e-12)
    assert M[4, 4] == pytest.approx(2 * (p.inertia[1, 1] + Mq), rel=1e-12)
    assert M[5, 5] == pytest.approx(2 * (p.inertia[2, 2] + Nr) + 2 * (m + Xu) * d**2, rel=1e-12)


def test_hover_wrench_balances_net_buoyancy():
    """Single bluerov-tank: B - W = 9.81 (1000 * 0.0115 - 11.4) = 0.981 N up, so hover needs 0.981 N down (+z),
    level (CoB above CoM, no moment); a pair needs twice that."""
    for name, k in (("single", 1), ("side-pair", 2)):
        _, _, built = _composite(name)
        np.testing.assert_allclose(built.model.tau_eq, [0, 0, k * 0.981, 0, 0, 0], atol=1e-9)
        np.testing.assert_allclose(built.model.z_eq[3:5], 0.0, atol=1e-9)


def test_linearisation_predicts_the_nonlinear_simulation():
    """From hover, a small wrench step (0.5 N surge, 0.4 N sway, 0.05 N m yaw) on the welded pair in the
    simulator (its own Udwadia–Kalaba path) follows the linear model's step response to 5 % after 1 s (the
    quadratic drag it neglects is ~2 % at these speeds)."""
    morph, X, built = _composite("side-pair")
    frame, model = built.frame, built.model
    sim = Simulation(morph, X, env=ENV, options=SimOptions(dt=0.005))
    dtau = np.array([0.5, 0.4, 0.0, 0.0, 0.0, 0.05])
    w = (frame.G_pinv.T @ (model.tau_eq + dtau)).reshape(frame.k, 6)
    for i, n in enumerate(frame.names):
        sim.set_wrench(n, w[i])
    sim.run_until(1.0)
    Xs = np.array([sim.state(n) for n in sim.names])
    p, _ = frame.pose(Xs)
    nu = frame.twist(Xs)
    _, Bd = zoh(model.A, model.B, 1.0)
    dz = Bd @ dtau
    p0, _ = frame.pose(X)
    np.testing.assert_allclose(p - p0, dz[0:3], atol=0.05 * np.max(np.abs(dz[0:3])))
    np.testing.assert_allclose(nu, dz[6:12], atol=0.05 * np.max(np.abs(dz[6:12])))


@pytest.mark.parametrize(
    ("name", "channels"),
    [
        ("single", (0, 1, 2, 5, 3)),  # no pitch integrator: steady pitch is tied to surge force
        ("side-pair", (0, 1, 2, 5, 3)),
        ("l-triple", (0, 1, 2, 5, 3, 4)),
        ("ring4", (0, 1, 2, 5, 3, 4)),
    ],
)
def test_closed_loop_is_stable_for_one_to_four_modules(name, channels):
    """The linearised loop (ZOH plant at 20 Hz with integrators, discrete LQR) has every eigenvalue inside the
    unit circle for 1-, 2-, 3- and 4-module morphologies built by the controller's own path; integral action on
    pitch only where pitch is independently actuated."""
    _, _, built = _composite(name)
    d = built.design
    assert d.channels == channels
    # recompute the closed loop independently of the design's stored eigenvalues: ZOH of [A, B U] by expm
    n = 12 + d.n_integral
    big = np.zeros((n + d.basis.shape[1],) * 2)
    big[:n, :n] = d.A_aug
    big[:n, n:] = d.B_aug
    E = scipy.linalg.expm(big * d.period)
    eig = np.linalg.eigvals(E[:n, :n] - E[:n, n:] @ d.K)
    assert np.max(np.abs(eig)) < 1.0
    assert np.max(np.abs(eig)) == pytest.approx(d.spectral_radius, abs=1e-9)


def test_mpc_equals_lqr_without_active_bounds():
    """With the Riccati solution as terminal cost and no active bound, the MPC's first input is the LQR input
    (dynamic programming), here for a 5 cm / 3 deg offset of the pair."""
    _, _, built = _composite("side-pair")
    d = built.design
    c_eq = np.linalg.lstsq(d.basis, built.model.tau_eq, rcond=None)[0]
    mpc = AssemblyMpc(d, c_eq, horizon=10)
    x = np.zeros(12 + d.n_integral)
    x[0], x[1], x[5] = 0.05, -0.03, np.radians(3.0)
    u = mpc.input(x)
    np.testing.assert_allclose(u, -d.K @ x, rtol=1e-4, atol=1e-6 * np.max(d.u_max))


def test_frame_pose_and_twist_round_trip():
    """module_states(pose, twist) followed by pose/twist returns them (rigid kinematics of spec 02)."""
    morph, X, _ = _composite("l-triple")
    frame = assembly_frame(morph, X, morph.names)
    q = quat_from_euler(0.1, -0.2, 2.0)
    nu = np.array([0.1, -0.2, 0.05, 0.02, -0.03, 0.3])
    Xs = frame.module_states(np.array([1.0, 2.0, 3.0]), q, nu)
    full = X.copy()
    full[list(frame.indices)] = Xs
    p, q2 = frame.pose(full)
    np.testing.assert_allclose(p, [1.0, 2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(q2 * np.sign(q2[0]), q * np.sign(q[0]), atol=1e-12)
    np.testing.assert_allclose(frame.twist(full), nu, atol=1e-12)
