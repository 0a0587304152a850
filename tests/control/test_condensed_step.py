"""The Gauss–Newton step condensed over the inputs (:mod:`murkit.control.condensed_step`; decision 027).

References: (1) a linear-quadratic problem with the same diagonal weights on every stage is its own
Gauss–Newton QP, so one step from any guess is the optimum: the finite-horizon Riccati plan (a backward
recursion, independent of the NLP); (2) on a nonlinear pendulum with input bounds and a rate limit, the same
Gauss–Newton QP written out stage-wise here (states kept as variables, the dynamics as equality rows, an own
transcription) and solved by qpOASES (CasADi's ``conic``, an active-set method of its own) gives the same step.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from murkit.control.condensed_step import CONDENSED_STEP_STATUS, CondensedStep
from murkit.control.mpc import MPC, OcpDefinition

SQP_ONE = {"qpsol": "hpipm", "max_iter": 1, "print_time": False, "qpsol_options": {"error_on_fail": False}}
"""``sqpmethod`` with one iteration: the solver a direct step replaces (its QP solver is not used here)."""

H_STEP = 0.1
"""s: the discretisation step of both test problems."""

N = 12
"""Horizon of both test problems."""

STEP_TOL = 1e-7
"""The two QPs are the same convex problem solved by two active-set methods to their default tolerances."""

Q, R = np.array([2.0, 0.5]), np.array([0.1])
"""Diagonal stage weights of the linear-quadratic problem (cost ``xᵀ diag(Q) x + uᵀ diag(R) u``)."""


def _lq() -> OcpDefinition:
    A = ca.DM([[1.0, H_STEP], [0.0, 1.0]])
    B = ca.DM([[0.5 * H_STEP**2], [H_STEP]])
    return OcpDefinition(
        nx=2,
        nu=1,
        horizon=N,
        step=lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u),
        stage_cost=lambda x, u, pk, p: ca.dot(ca.DM(Q) * x, x) + ca.dot(ca.DM(R) * u, u),
        terminal_cost=lambda x, pk, p: ca.dot(ca.DM(Q) * x, x),
        u_lo=np.array([-1e3]),
        u_hi=np.array([1e3]),
    )


def _riccati(x0: np.ndarray) -> np.ndarray:
    A = np.array([[1.0, H_STEP], [0.0, 1.0]])
    B = np.array([[0.5 * H_STEP**2], [H_STEP]])
    Qm, Rm = np.diag(Q), np.diag(R)
    P, gains = Qm, []
    for _ in range(N):
        K = np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A)
        P = Qm + A.T @ P @ (A - B @ K)
        gains.append(K)
    x, us = x0.copy(), []
    for K in reversed(gains):
        u = -K @ x
        us.append(u)
        x = A @ x + B @ u
    return np.array(us)


def test_one_step_of_a_linear_quadratic_problem_is_the_riccati_plan() -> None:
    """From a held-state guess with nonzero inputs, one condensed step is the LQR plan (inactive bounds)."""
    mpc = MPC(_lq(), solver="sqpmethod", solver_options=SQP_ONE, qp_step=True, gauss_newton=(2 * Q, 2 * R))
    assert isinstance(mpc._packed, CondensedStep)
    x0 = np.array([1.0, -0.5])
    mpc.set_guess(np.tile(x0, (N + 1, 1)), np.full((N, 1), 0.3))
    sol = mpc.solve(x0)
    assert sol.success and sol.status == CONDENSED_STEP_STATUS
    np.testing.assert_allclose(sol.u, _riccati(x0), atol=1e-9)


def _pendulum() -> OcpDefinition:
    """``θ'' = -sin θ - 0.1 θ' + u`` (explicit Euler), |u| ≤ 0.8, to θ = 1 rad under ``θ' ≤ p``."""
    h = H_STEP
    return OcpDefinition(
        nx=2,
        nu=1,
        horizon=N,
        step=lambda x, u: ca.vertcat(x[0] + h * x[1], x[1] + h * (-ca.sin(x[0]) - 0.1 * x[1] + u[0])),
        stage_cost=lambda x, u, pk, p: (x[0] - 1.0) ** 2 + 0.1 * x[1] ** 2 + 0.05 * u[0] ** 2,
        terminal_cost=lambda x, pk, p: (x[0] - 1.0) ** 2 + 0.1 * x[1] ** 2,
        u_lo=np.array([-0.8]),
        u_hi=np.array([0.8]),
        n_param=1,
        path_constraint=lambda x, pk, p: x[1:2] - p[0],
        n_path=1,
    )


def _reference_step(X: np.ndarray, U: np.ndarray, x0: np.ndarray, limit: float) -> np.ndarray:
    """The pendulum's Gauss–Newton QP at the guess (X, U), stage-wise, by qpOASES: the new inputs."""
    h = H_STEP
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    F = ca.Function(
        "F", [x, u], [ca.vertcat(x[0] + h * x[1], x[1] + h * (-ca.sin(x[0]) - 0.1 * x[1] + u[0]))]
    )
    Fx, Fu = (
        ca.Function("Fx", [x, u], [ca.jacobian(F(x, u), x)]),
        ca.Function("Fu", [x, u], [ca.jacobian(F(x, u), u)]),
    )
    n = 3 * N + 2  # dx_0 … dx_N (2 each), du_0 … du_{N-1}
    ix = lambda k: slice(2 * k, 2 * k + 2)  # noqa: E731
    iu = lambda k: 2 * (N + 1) + k  # noqa: E731
    Hd, g = np.zeros(n), np.zeros(n)
    rows, lo, hi = [], [], []
    for k in range(N + 1):
        Hd[ix(k)] = [2.0, 0.2]
        g[ix(k)] = [2.0 * (X[k, 0] - 1.0), 0.2 * X[k, 1]]
        if k < N:
            Hd[iu(k)], g[iu(k)] = 0.1, 0.1 * U[k, 0]
    e0 = np.zeros((2, n))
    e0[:, ix(0)] = np.eye(2)
    rows.append(e0)
    lo.append(x0 - X[0])
    hi.append(x0 - X[0])
    for k in range(N):  # dx_{k+1} - A dx_k - B du_k = F(x̄_k, ū_k) - x̄_{k+1}
        r = np.zeros((2, n))
        r[:, ix(k + 1)] = np.eye(2)
        r[:, ix(k)] = -np.asarray(Fx(X[k], U[k]))
        r[:, iu(k)] = -np.asarray(Fu(X[k], U[k])).ravel()
        gap = np.asarray(F(X[k], U[k])).ravel() - X[k + 1]
        rows.append(r)
        lo.append(gap)
        hi.append(gap)
    for k in range(1, N + 1):  # rate limit
        r = np.zeros((1, n))
        r[0, 2 * k + 1] = 1.0
        rows.append(r)
        lo.append(np.array([-np.inf]))
        hi.append(np.array([limit - X[k, 1]]))
    A = np.vstack(rows)
    lbx, ubx = np.full(n, -np.inf), np.full(n, np.inf)
    lbx[2 * (N + 1) :], ubx[2 * (N + 1) :] = -0.8 - U[:, 0], 0.8 - U[:, 0]
    qp = ca.conic(
        "ref",
        "qpoases",
        {"h": ca.DM(np.diag(Hd)).sparsity(), "a": ca.DM(A).sparsity()},
        {"printLevel": "none"},
    )
    res = qp(h=np.diag(Hd), g=g, a=A, lba=np.concatenate(lo), uba=np.concatenate(hi), lbx=lbx, ubx=ubx)
    assert qp.stats()["success"], qp.stats()["return_status"]
    return np.asarray(res["x"]).ravel()[2 * (N + 1) :] + U[:, 0]


@pytest.mark.parametrize("limit", [0.35, 10.0])
def test_step_equals_the_stage_wise_gauss_newton_qp_by_qpoases(limit: float) -> None:
    """Five receding-horizon steps of the pendulum (the state moved by the applied input): every step's inputs
    equal the reference QP's (STEP_TOL), the input bound active, and with the limit 0.35 rad/s the rate
    limit too."""
    mpc = MPC(
        _pendulum(),
        solver="sqpmethod",
        solver_options=SQP_ONE,
        qp_step=True,
        gauss_newton=(np.array([2.0, 0.2]), np.array([0.1])),
    )
    x = np.array([0.0, 0.0])
    mpc.set_guess(np.tile(x, (N + 1, 1)), np.full((N, 1), 0.2))
    active_u = active_rate = False
    for _ in range(5):
        X, U = mpc.guess()
        ref = _reference_step(np.array(X), np.array(U), x, limit)
        sol = mpc.solve(x, params=np.array([limit]))
        assert sol.success
        np.testing.assert_allclose(sol.u[:, 0], ref, atol=STEP_TOL)
        active_u |= bool(np.max(np.abs(sol.u)) > 0.8 - 1e-9)
        active_rate |= bool(np.max(sol.x[1:, 1]) > limit - 1e-7)
        x = np.array(sol.x[1])
        mpc.shift()
    assert active_u and (active_rate or limit > 1.0)


def test_gauss_newton_needs_the_initial_state_fixed() -> None:
    """A problem with a free initial state entry cannot be condensed: refused with the reason."""
    ocp = OcpDefinition(
        nx=2,
        nu=1,
        horizon=3,
        step=lambda x, u: x + ca.vertcat(u, 0),
        stage_cost=lambda x, u, pk, p: ca.dot(x, x) + ca.dot(u, u),
        terminal_cost=lambda x, pk, p: ca.dot(x, x),
        u_lo=np.array([-1.0]),
        u_hi=np.array([1.0]),
        fixed_initial=(0,),
    )
    with pytest.raises(ValueError, match="initial state fixed"):
        MPC(
            ocp,
            solver="sqpmethod",
            solver_options=SQP_ONE,
            qp_step=True,
            gauss_newton=(np.ones(2), np.ones(1)),
        )
