"""The negotiation's early stop at convergence (issue 17, item 4; decision 027; spec 05, "Algorithm").

A sample's dual-decomposition rounds end after the round whose multiplier update finds the consensus gap
``max |θ_v1 - θ_v2|`` at most ``controller.stop_gap`` and no line-of-sight multiplier moved by more than
``controller.stop_step``; the round after it is the final one, ``rounds`` the cap.

References: the gap is recomputed here from the two broadcast messages of each round (what travelled, not the
agents' own arrays); both ends of the link must hold bit-identical multiplier copies (they update them from
the same two plans); and the fixed-round run (``stop_gap`` off, the source's L = 15) is the closed loop the
early stop must reproduce within the benchmark's noise (docking time, worst cone, d_max).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pytest

from murkit.docking.message import AgentMessage
from murkit.docking.run import run_docking
from murkit.docking.setup import DockingScenario
from murkit.docking.transport import DistributedDockingController, InProcessTransport
from murkit.scenario.docking import load_docking_scenario

P7 = "examples/docking-p7.yaml"
R_DOCKS = "controller.weights.R=[0.01, 0.01, 0.01]"
FIXED = "controller.stop_gap="
"""The early stop off: every sample runs ``rounds`` rounds."""

CONE_TOL = math.radians(0.01)
"""rad: the benchmark's noise allowance on the worst cone (benchmarks/docking_speed.py, ``CONE_TOL``)."""

DISTANCE_TOL = 1e-6
"""m: the benchmark's noise allowance on the d_max excess (``DISTANCE_TOL``)."""


class _RecordingTransport(InProcessTransport):
    """In-process broadcast that keeps every round's outgoing messages, in order."""

    def __init__(self, scenario: DockingScenario) -> None:
        super().__init__(scenario.graph)
        self.sent: list[dict[str, AgentMessage]] = []

    def exchange(self, outgoing: Mapping[str, AgentMessage]) -> dict[str, dict[str, AgentMessage]]:
        self.sent.append(dict(outgoing))
        return super().exchange(outgoing)


def test_stops_after_the_round_whose_gap_is_met_and_both_ends_agree() -> None:
    """P7 (R = 0.01), default configuration, 40 samples: some samples stop before L = 15, some reach it; in
    every stopped sample the round before the final one has a gap within ``stop_gap`` from the broadcast
    θ sequences, and both agents hold identical consensus and cone multipliers after every sample."""
    sc = load_docking_scenario(P7, [R_DOCKS, "simulation.samples=40"])
    tol, cap = sc.controller.stop_gap, sc.controller.rounds
    assert tol is not None and tol > 0.0
    transport = _RecordingTransport(sc)
    ctl = DistributedDockingController(sc, transport)
    v1, v2 = ctl.agents["v1"], ctl.agents["v2"]
    rounds_run: list[int] = []
    state = {v.name: np.array(v.x0, dtype=float) for v in sc.vehicles}
    for sample in range(40):
        start = len(transport.sent)
        out = ctl.compute(sample, state)
        sent = transport.sent[start:]
        rounds_run.append(out.rounds_run)
        assert len(sent) == out.rounds_run
        gaps = [float(np.max(np.abs(m["v1"].theta - m["v2"].theta))) for m in sent]
        if out.rounds_run < cap:
            assert gaps[-2] <= tol, (sample, gaps)
        np.testing.assert_array_equal(v1.edges[0].mu, v2.edges[0].mu)
        np.testing.assert_array_equal(v1.cones[0].lam, v2.cones[0].lam)
        state = {n: plan[1] for n, plan in out.plans.items()}  # the plant follows the plans exactly
    assert min(rounds_run) < cap and max(rounds_run) == cap, rounds_run
    assert ctl.truncated_samples == 0  # the early stop is not the real-time guard


def test_a_zero_tolerance_changes_nothing() -> None:
    """``stop_gap: 0`` (never met on a moving consensus) gives the fixed-round run bit for bit."""
    base = [R_DOCKS, "controller.horizon=8", "simulation.samples=6"]
    fixed = run_docking(load_docking_scenario(P7, [*base, FIXED]))
    zero = run_docking(load_docking_scenario(P7, [*base, "controller.stop_gap=0"]))
    np.testing.assert_array_equal(fixed.rounds_run, 15)
    np.testing.assert_array_equal(zero.rounds_run, fixed.rounds_run)
    for v in ("v1", "v2"):
        np.testing.assert_array_equal(zero.inputs[v], fixed.inputs[v])


@pytest.mark.slow
def test_closed_loop_of_p7_as_with_the_fixed_rounds() -> None:
    """P7 (R = 0.01) to capture: the early stop docks at the same time as the fixed L = 15 rounds, its worst
    cone within 0.01° and its d_max excess within 1e-6 m of theirs, no failed solve, in fewer rounds."""
    base = [R_DOCKS, "simulation.stop_at_capture=true"]
    fixed = run_docking(load_docking_scenario(P7, [*base, FIXED]))
    early = run_docking(load_docking_scenario(P7, base))
    assert fixed.docking_time is not None and early.docking_time is not None
    assert abs(early.docking_time - fixed.docking_time) <= 0.05 + 1e-9  # one sample
    assert max(early.cone_violation().values()) <= max(fixed.cone_violation().values()) + CONE_TOL
    assert max(early.distance_violation().values()) <= max(fixed.distance_violation().values()) + DISTANCE_TOL
    assert all(int(np.sum(early.failed_solves[v])) == 0 for v in ("v1", "v2"))
    assert float(np.mean(early.rounds_run)) < 0.9 * float(np.mean(fixed.rounds_run))
