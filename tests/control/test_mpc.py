"""The stage-wise MPC against finite-horizon LQR (Riccati), and its failed-solve fallback (spec 05;

issue 5).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from murkit.control.mpc import MPC, Fallback, MpcController, OcpDefinition

LQR_TOL = 1e-6
"""IPOPT's default tolerance (1e-8 on the scaled KKT error) gives inputs within about 1e-7 of the

Riccati law.
"""

H = 0.1
A = np.array([[1.0, H], [0.0, 1.0]])
B = np.array([[0.5 * H * H], [H]])
Q = np.diag([2.0, 0.5])
R = np.array([[0.1]])
QN = np.diag([10.0, 1.0])
N = 12


def _lq_ocp(u_bound: float) -> OcpDefinition:
    return OcpDefinition(
        nx=2,
        nu=1,
        horizon=N,
        step=lambda x, u: ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u),
        stage_cost=lambda x, u, pk, p: ca.bilin(ca.DM(Q), x, x) + ca.bilin(ca.DM(R), u, u),
        terminal_cost=lambda x, pk, p: ca.bilin(ca.DM(QN), x, x),
        u_lo=np.array([-u_bound]),
        u_hi=np.array([u_bound]),
    )


def _riccati_inputs(x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon discrete LQR by the backward Riccati recursion (independent of the NLP)."""
    P = QN
    gains = []
    for _ in range(N):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
        gains.append(K)
    gains.reverse()
    x = x0.copy()
    us, xs = [], [x0.copy()]
    for K in gains:
        u = -K @ x
        x = A @ x + B @ u
        us.append(u)
        xs.append(x)
    return np.array(us), np.array(xs)


def test_unconstrained_mpc_equals_riccati() -> None:
    """With inactive input bounds the MPC plan is the LQR plan: inputs and predicted states (LQR_TOL)."""
    mpc = MPC(_lq_ocp(1e3))
    x0 = np.array([1.0, -0.5])
    sol = mpc.solve(x0)
    u_ref, x_ref = _riccati_inputs(x0)
    assert sol.success
    np.testing.assert_allclose(sol.u, u_ref, atol=LQR_TOL)
    np.testing.assert_allclose(sol.x, x_ref, atol=LQR_TOL)


def test_input_bounds_hold() -> None:
    """A tight bound saturates the first input at exactly the bound (the LQR law would exceed it)."""
    x0 = np.array([1.0, -0.5])
    u_ref, _ = _riccati_inputs(x0)
    bound = 0.5 * abs(u_ref[0, 0])
    sol = MPC(_lq_ocp(bound)).solve(x0)
    assert sol.success
    assert np.all(np.abs(sol.u) <= bound + 1e-8)
    np.testing.assert_allclose(abs(sol.u[0, 0]), bound, atol=1e-6)


def _limited_ocp() -> OcpDefinition:
    """Scalar integrator x+ = x + H u, |u| ≤ 1, with the state limit x_k ≤ p (p a parameter)."""
    return OcpDefinition(
        nx=1,
        nu=1,
        horizon=6,
        step=lambda x, u: x + H * u,
        stage_cost=lambda x, u, pk, p: (x - 0.5) ** 2 + 0.01 * u**2,
        terminal_cost=lambda x, pk, p: (x - 0.5) ** 2,
        u_lo=np.array([-1.0]),
        u_hi=np.array([1.0]),
        n_param=1,
        path_constraint=lambda x, pk, p: x - p[0],
        n_path=1,
    )


def test_infeasible_solve_falls_back_to_shifted_plan_then_zero() -> None:
    """Forced infeasibility (x ≤ -1 one step after x = 0 with |H u| ≤ 0.1): the controller applies the last
    good plan shifted by the samples since, then zero thrust, and never raises."""
    ctl = MpcController(MPC(_limited_ocp(), solver_options={"max_iter": 100}))
    first = ctl.step(np.array([0.0]), params=np.array([1.0]))
    assert first.fallback is Fallback.NONE and first.solution.success
    plan = first.solution.u[:, 0]
    assert np.ptp(plan) > 1e-3  # a plan whose entries differ, so a wrong shift would show
    applied = []
    for _ in range(7):
        step = ctl.step(np.array([0.0]), params=np.array([-1.0]))
        assert not step.solution.success
        applied.append((step.fallback, float(step.u[0])))
    for k in range(1, 6):
        assert applied[k - 1] == (Fallback.SHIFTED, plan[k])
    assert applied[5] == (Fallback.ZERO, 0.0) and applied[6] == (Fallback.ZERO, 0.0)
    recovered = ctl.step(np.array([0.0]), params=np.array([1.0]))
    assert recovered.solution.success and recovered.fallback is Fallback.NONE


def test_shifted_warm_start_keeps_the_optimum() -> None:
    """Warm-starting from a shifted previous solution gives the same optimum as a cold start (LQR_TOL)."""
    x0 = np.array([1.0, -0.5])
    warm = MPC(_lq_ocp(1e3))
    first = warm.solve(x0)
    x1 = A @ x0 + B @ first.u[0]
    warm.shift()
    again = warm.solve(x1)
    cold = MPC(_lq_ocp(1e3), warm_start=False).solve(x1)
    assert again.success and cold.success
    np.testing.assert_allclose(again.u, cold.u, atol=LQR_TOL)


def test_buffered_solver_call_equals_the_ordinary_call() -> None:
    """Reference: CasADi's ordinary call of the packed solver function (``f(z).full()``, the path before issue
    17) on the same argument. The in-place buffered call the MPC uses must return the same numbers bit for
    bit and the same statistics, also after the argument changed between calls (bounds active at u = ±0.4)."""
    from murkit.control.mpc import _BufferedCall

    mpc = MPC(_lq_ocp(0.4), solver="sqpmethod", solver_options={"qpsol": "qrqp", "print_time": False,
              "print_header": False, "print_iteration": False, "print_status": False,
              "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False}})  # fmt: skip
    buffered = mpc._packed
    assert isinstance(buffered, _BufferedCall)
    rng = np.random.default_rng(3)
    for _ in range(3):
        z = rng.normal(size=int(buffered.function.nnz_in(0)))
        buffered.fill(z[:5], z[5:])
        got = buffered.call()
        status = buffered.stats()["return_status"]
        expected = buffered.function(z).full().ravel()
        np.testing.assert_array_equal(got, expected)
        assert status == buffered.function.stats()["return_status"]
