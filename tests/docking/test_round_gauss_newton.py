"""The default configuration's rounds as Gauss–Newton condensed steps (issue 17, item 4; decision 027).

Reference: the same agent on ``sqpmethod`` (one exact-Hessian SQP iteration per round, its line search). The
rounds' iterates differ (the Gauss–Newton Hessian drops the curvature of the dynamics and the constraints), but
the final round (``sqpmethod`` in both) converges both to the same minimiser of the local problem, so the applied
inputs and the final plans must agree to the SQP method's tolerances, those of ``test_round_qp_step.py``.
"""

from __future__ import annotations

from test_round_qp_step import assert_same_applied_plans

from murkit.control.condensed_step import CondensedStep
from murkit.docking.dmpc import DockingAgent
from murkit.scenario.docking import load_docking_scenario

P7 = "examples/docking-p7.yaml"


def test_default_rounds_are_gauss_newton_steps_and_the_applied_plan_is_sqpmethods() -> None:
    """v1 of P7 (R = 0.01, so the O_A cone and d_max rows are in its QP) alone under a fixed consensus pull,
    5 samples of 6 rounds, the plan's next state as the next measurement: the default's rounds are condensed
    Gauss–Newton steps, the reference's ``sqpmethod`` iterations; both final rounds end at the same plan."""
    base = ["controller.weights.R=[0.01, 0.01, 0.01]", "controller.rounds=6"]
    gn = DockingAgent(load_docking_scenario(P7, base), "v1")
    sqp = DockingAgent(
        load_docking_scenario(P7, [*base, "controller.solver.options.min_step_size=1e-10"]), "v1"
    )
    assert gn.mpc is not None and isinstance(gn.mpc._packed, CondensedStep)
    assert gn.mpc._packed.n_path == 3  # the O_A cone (2 rows) and d_max (1) at every stage
    assert_same_applied_plans(gn, sqp)
