"""The negotiation's early stop with the agents as separate OS processes (decision 027; issue 8's transport).

Reference: the same scenario with both agents in one process. Each agent process decides on its own when its
sample's negotiation has converged (from its own plan and its neighbour's message, the numbers the in-process
agents use), so without faults the processes must run the same rounds in every sample and apply the same
inputs as the in-process run (to the solver tolerance), and every round they run is complete. Every test ends
with the orphan check of ``conftest.no_orphans``.
"""

from __future__ import annotations

import numpy as np
from dist_cases import P7, SHORT_P7

from murkit.docking.agents.coordinator import ProcessDockingController
from murkit.docking.run import DockingRun, run_docking
from murkit.scenario.docking import load_docking_scenario

EARLY = [*SHORT_P7, "controller.rounds=5", "controller.stop_gap=0.03", "controller.stop_step=1000"]
"""The shortened P7 (``dist_cases.SHORT_P7``) with 5 rounds and a loose stop (a 3 cm / 0.03 rad consensus gap,
no bound on the cone multiplier steps), so that the in-process run stops early in its last samples (after the
capture at sample 46: 2 or 3 rounds instead of 5)."""

SOLVER_TOL = 1e-8
"""m, rad, m/s: IPOPT's convergence tolerance (as in test_agents.py: the processes run the same arithmetic)."""


def test_processes_stop_at_the_same_rounds_as_the_inprocess_run() -> None:
    """Rounds per sample equal to the in-process run's (which stops early in some samples), every round run
    complete, states and inputs equal to the solver tolerance."""
    sc = load_docking_scenario(P7, EARLY)
    reference = run_docking(sc)
    assert int(np.min(reference.rounds_run)) < 5 and int(np.max(reference.rounds_run)) == 5
    with ProcessDockingController(sc) as ctl:
        run = DockingRun(sc, controller=ctl)
        while not run.done:
            run.step()
        res = run.result()
        assert ctl.failures == []
        complete = {v: [s.reports[v]["rounds_complete"] for s in ctl.log] for v in ("v1", "v2")}
    for v in ("v1", "v2"):
        np.testing.assert_array_equal(complete[v], reference.rounds_run)
        np.testing.assert_allclose(res.states[v], reference.states[v], atol=SOLVER_TOL, rtol=0)
        np.testing.assert_allclose(res.inputs[v], reference.inputs[v], atol=SOLVER_TOL, rtol=0)
