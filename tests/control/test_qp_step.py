"""The direct QP step of the real-time iteration (:mod:`murkit.control.qp_step`; issue 17, item 4).

References: the finite-horizon Riccati recursion (a linear-quadratic problem is its own QP, so one full SQP step
from any guess is the optimum) and CasADi's ``sqpmethod`` with ``max_iter = 1`` (the same QP solved inside the
SQP method, whose full step the direct step must reproduce).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from test_mpc import LQR_TOL, _lq_ocp, _riccati_inputs

from murkit.control.mpc import MPC, OcpDefinition
from murkit.control.qp_step import QP_STEP_STATUS, QpStep

SQP_HPIPM = {
    "qpsol": "hpipm",
    "max_iter": 1,
    "print_time": False,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "qpsol_options": {"error_on_fail": False},
}
"""One SQP iteration with HPIPM on the stage structure, silent."""

SAME_QP_TOL = 1e-12
"""The direct step and ``sqpmethod``'s solve the same QP with the same HPIPM options from the same data: they
agree to rounding (measured bit for bit on P7's local problems)."""


def test_one_qp_step_of_a_linear_quadratic_problem_is_the_riccati_plan() -> None:
    """From the held-state guess, one full step of the LQ problem (inactive bounds) is the LQR plan."""
    mpc = MPC(_lq_ocp(1e3), solver="sqpmethod", solver_options=SQP_HPIPM, qp_step=True)
    assert isinstance(mpc._packed, QpStep)
    x0 = np.array([1.0, -0.5])
    sol = mpc.solve(x0)
    u_ref, x_ref = _riccati_inputs(x0)
    assert sol.success and sol.status == QP_STEP_STATUS and sol.iterations == 1
    np.testing.assert_allclose(sol.u, u_ref, atol=LQR_TOL)
    np.testing.assert_allclose(sol.x, x_ref, atol=LQR_TOL)


def _pendulum_ocp() -> OcpDefinition:
    """A damped pendulum ``θ'' = -sin θ - 0.1 θ' + u`` (explicit Euler, 0.1 s), |u| ≤ 0.8, driven to θ = 1 rad
    with the rate limit ``θ' ≤ p`` (a parameter): nonlinear dynamics, active input bounds and path rows."""
    h = 0.1
    return OcpDefinition(
        nx=2,
        nu=1,
        horizon=15,
        step=lambda x, u: ca.vertcat(x[0] + h * x[1], x[1] + h * (-ca.sin(x[0]) - 0.1 * x[1] + u[0])),
        stage_cost=lambda x, u, pk, p: (x[0] - 1.0) ** 2 + 0.1 * x[1] ** 2 + 0.05 * u[0] ** 2,
        terminal_cost=lambda x, pk, p: 10.0 * (x[0] - 1.0) ** 2 + x[1] ** 2,
        u_lo=np.array([-0.8]),
        u_hi=np.array([0.8]),
        n_param=1,
        path_constraint=lambda x, pk, p: x[1:2] - p[0],
        n_path=1,
    )


def test_qp_step_equals_one_sqpmethod_iteration_along_a_receding_horizon() -> None:
    """Ten samples of real-time iteration on the pendulum, the state moved by the applied input: the direct
    step and ``sqpmethod`` (one iteration, full steps here) give the same plans, states and multipliers to
    SAME_QP_TOL at every sample, with the rate limit and the input bound active."""
    ocp = _pendulum_ocp()
    direct = MPC(ocp, solver="sqpmethod", solver_options=SQP_HPIPM, qp_step=True)
    sqp = MPC(ocp, solver="sqpmethod", solver_options=SQP_HPIPM, accept_iteration_limit=True)
    x = np.array([0.0, 0.0])
    limit = np.array([0.35])
    active_rate = active_input = False
    for _ in range(10):
        a, b = direct.solve(x, params=limit), sqp.solve(x, params=limit)
        assert a.success and b.success
        np.testing.assert_allclose(a.u, b.u, atol=SAME_QP_TOL)
        np.testing.assert_allclose(a.x, b.x, atol=SAME_QP_TOL)
        np.testing.assert_allclose(direct._lam_g0, sqp._lam_g0, atol=SAME_QP_TOL)
        np.testing.assert_allclose(direct._lam_x0, sqp._lam_x0, atol=SAME_QP_TOL)
        active_rate |= bool(np.max(a.x[1:, 1]) > limit[0] - 1e-6)
        active_input |= bool(np.max(np.abs(a.u)) > 0.8 - 1e-6)
        x = np.array(a.x[1])
        direct.shift()
        sqp.shift()
    assert active_rate and active_input


def test_qp_step_needs_the_sqp_method() -> None:
    """The step takes ``sqpmethod``'s QP solver: with another NLP solver it is refused."""
    try:
        MPC(_lq_ocp(1.0), solver="ipopt", qp_step=True)
    except ValueError as err:
        assert "sqpmethod" in str(err)
    else:
        raise AssertionError("qp_step with IPOPT was accepted")
