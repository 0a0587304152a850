"""The default configuration's rounds as direct QP steps (issue 17, item 4; decision 022).

Reference: the same agent on ``sqpmethod`` (one SQP iteration per round, its line search; kept there by an
option outside :data:`murkit.docking.local_solvers.QP_STEP_OPTIONS`). The rounds may differ where the line search
shortens a step, but the final round converges both to the same minimiser of the local problem, so the applied
inputs and the final plans must agree to the SQP method's tolerances.
"""

from __future__ import annotations

import numpy as np

from murkit.control.buffered_call import BufferedCall
from murkit.control.qp_step import QpStep
from murkit.docking.dmpc import DockingAgent
from murkit.scenario.docking import load_docking_scenario

P7 = "examples/docking-p7.yaml"

CONVERGED_U_TOL = 1e-6
"""N: inputs of two converged final rounds (primal tolerance 1e-6, stationarity 1e-2 on cost gradients of order
1e3); measured at most 4e-8 N."""

CONVERGED_X_TOL = 1e-5
"""m, rad, m/s: the final plans, propagated over 30 steps from those inputs (measured at most 7e-6)."""


def test_default_rounds_are_qp_steps_and_the_applied_plan_is_sqpmethods() -> None:
    """v1 of P7 (R = 0.01) alone under a fixed consensus pull, 5 samples of 6 rounds, the plan's next state as
    the next measurement: the default solves its rounds by the direct QP step, the reference by ``sqpmethod``
    (``min_step_size`` 1e-10, CasADi's default, given so that the rule keeps it there); both final rounds end at
    the same plan (CONVERGED_U_TOL, CONVERGED_X_TOL)."""
    base = [
        "controller.weights.R=[0.01, 0.01, 0.01]",
        "controller.rounds=6",
        "controller.solver.round_qp=exact",
    ]
    direct = DockingAgent(load_docking_scenario(P7, base), "v1")
    sqp = DockingAgent(
        load_docking_scenario(P7, [*base, "controller.solver.options.min_step_size=1e-10"]), "v1"
    )
    assert direct.mpc is not None and sqp.mpc is not None
    assert isinstance(direct.mpc._packed, QpStep)
    assert isinstance(sqp.mpc._packed, BufferedCall) and not isinstance(sqp.mpc._packed, QpStep)
    assert_same_applied_plans(direct, sqp)


def assert_same_applied_plans(candidate: DockingAgent, reference: DockingAgent) -> None:
    """Both agents under the same fixed consensus pull (multipliers 200, 60, 0), 5 samples of 6 rounds, the
    candidate's next planned state as the next measurement: every solve succeeds and each sample's applied
    inputs and final plan agree (CONVERGED_U_TOL, CONVERGED_X_TOL), with inputs that are not all zero."""
    x = np.array(candidate.vehicle.x0, dtype=float)
    for agent in (candidate, reference):
        agent.edges[0].mu[:] = np.array([200.0, 60.0, 0.0])
    moved = 0.0
    for sample in range(5):
        steps = []
        for agent in (candidate, reference):
            agent.begin_sample(x, sample)
            for _ in range(6):
                agent.solve_round()
            steps.append(agent.end_sample())
        a, b = steps
        assert bool(np.all(a.successes)) and bool(np.all(b.successes))
        np.testing.assert_allclose(a.u, b.u, atol=CONVERGED_U_TOL)
        np.testing.assert_allclose(a.X, b.X, atol=CONVERGED_X_TOL)
        moved = max(moved, float(np.max(np.abs(a.u))))
        x = np.array(a.X[1])
    assert moved > 1.0  # the pull drives the vehicle (N): the inputs compared are not all zero
