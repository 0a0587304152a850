"""Solver faults in the docking controller (issue 9, item 5): a diverging solve and a NaN in a neighbour's
message are each handled with the fallback of spec 05 ("Robustness") and reported (the infeasible start is
``test_docking_p7.test_infeasible_problem_falls_back_and_is_counted``).

References: with zero input and zero initial velocity the planar model ``M ν̇ = τ − D ν`` stays at rest
exactly (ν = 0 is its equilibrium, and RK4 of a zero right-hand side is exact); a message the receiver refuses
must leave the algorithm exactly where a lost message leaves it (spec 05: a missing neighbour's multipliers are
not updated), so the two runs are compared bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pytest

from murkit.control.mpc import Fallback
from murkit.docking.dmpc import AgentMessage
from murkit.docking.results import docking_summary, write_docking_results
from murkit.docking.run import FALLBACK_CODES, run_docking
from murkit.docking.transport import DistributedDockingController, InProcessTransport
from murkit.results import read_csv
from murkit.scenario.docking import CONFIGURATIONS, load_docking_scenario

P7 = "examples/docking-p7.yaml"
SHORT = [*CONFIGURATIONS["ipopt"], "controller.horizon=5", "controller.rounds=2", "simulation.samples=8"]
"""Table P7 shortened for the test budget: horizon 5 instead of 30, 2 rounds instead of 15, 8 samples (0.4 s);
the IPOPT configuration these tests were written for (the default before issue 17)."""


def test_diverging_solves_fall_back_to_zero_thrust_and_report_the_status() -> None:
    """IPOPT's divergence test set to |x| > 1 (``diverging_iterates_tol``; the vehicles start 4-5 m from the
    origin, so every iterate 'diverges'): every solve fails with IPOPT's status ``Diverging_Iterates``, no plan
    ever succeeds, so every sample applies zero thrust (Fallback.ZERO), the vehicles stay exactly at rest where
    they started (reference above), nothing raises, and the summary names the status of every failed solve."""
    sc = load_docking_scenario(P7, [*SHORT, "controller.solver.options={diverging_iterates_tol: 1.0}"])
    res = run_docking(sc)
    n, rounds = 8, 2
    for v in sc.vehicles:
        np.testing.assert_array_equal(res.inputs[v.name], np.zeros((n, 3)))
        np.testing.assert_array_equal(res.states[v.name], np.tile(v.x0, (n + 1, 1)))
        assert list(res.fallbacks[v.name]) == [FALLBACK_CODES[Fallback.ZERO]] * n
        assert res.failure_statuses[v.name] == {"Diverging_Iterates": n * rounds}
    s = docking_summary(res)
    assert s["failed_solves"] == 2 * n * rounds and s["fallbacks"] == 2 * n
    assert s["failed_solve_statuses"] == {v: {"Diverging_Iterates": n * rounds} for v in ("v1", "v2")}
    assert not s["docked"]


class _FaultyLink(InProcessTransport):
    """The in-process broadcast, except that v2's message to v1 in the chosen (sample, round) pairs is either
    corrupted (one number NaN, or an infinity) or dropped."""

    def __init__(self, graph, hits: set[tuple[int, int]], mode: str) -> None:
        super().__init__(graph)
        self.hits, self.mode = hits, mode

    def exchange(self, outgoing: Mapping[str, AgentMessage]) -> dict[str, dict[str, AgentMessage]]:
        inbox = super().exchange(outgoing)
        msg = inbox["v1"].get("v2")
        if msg is not None and (msg.sample, msg.round) in self.hits:
            if self.mode == "drop":
                del inbox["v1"]["v2"]
            else:
                X = np.array(msg.X)
                X[2, 0] = math.nan if self.mode == "nan" else math.inf
                inbox["v1"]["v2"] = AgentMessage(
                    sender="v2", sample=msg.sample, round=msg.round, X=X, theta=msg.theta
                )
        return inbox


@pytest.mark.parametrize("mode", ["nan", "inf"])
def test_a_corrupted_neighbour_message_is_refused_like_a_lost_one(mode: str, tmp_path, capfd) -> None:
    """A NaN (or an infinity) in v2's predicted trajectory reaches v1 in three rounds. v1 refuses each such
    message: the run is bit-identical to one in which those three messages were lost (reference above), every
    state and multiplier stays finite, the refusals are counted per sample in solver.csv and in summary.json,
    and each is reported on stderr naming the sender."""
    hits = {(2, 0), (2, 1), (5, 1)}
    runs = {}
    for m in (mode, "drop"):
        sc = load_docking_scenario(P7, SHORT)
        ctl = DistributedDockingController(sc, _FaultyLink(sc.graph, hits, m))
        runs[m] = run_docking(sc, controller=ctl)
    bad, lost = runs[mode], runs["drop"]
    for v in ("v1", "v2"):
        np.testing.assert_array_equal(bad.states[v], lost.states[v])
        np.testing.assert_array_equal(bad.inputs[v], lost.inputs[v])
        assert np.all(np.isfinite(bad.states[v]))
    assert np.all(np.isfinite(bad.multipliers))
    np.testing.assert_array_equal(bad.multipliers, lost.multipliers)
    assert list(bad.rejected_messages["v1"]) == [0, 0, 2, 0, 0, 1, 0, 0]
    assert list(bad.rejected_messages["v2"]) == [0] * 8 and list(lost.rejected_messages["v1"]) == [0] * 8
    err = capfd.readouterr().err
    assert err.count("agent v1: ignored the message from v2") == 3 and "non-finite" in err
    (tmp_path / "out").mkdir()
    write_docking_results(bad, tmp_path / "out", figures=False)
    solver = read_csv(tmp_path / "out" / "solver.csv")
    assert list(solver["v1.rejected_messages"]) == [0, 0, 2, 0, 0, 1, 0, 0]
    s = docking_summary(bad)
    assert s["rejected_messages"] == 3 and s["rejected_messages_by_vehicle"] == {"v1": 3, "v2": 0}
    assert s["fallbacks"] == 0  # the receiver's own solves are unaffected: no fallback is needed


def test_message_problem_names_each_defect() -> None:
    """The receiver's check refuses wrong shapes, a wrong sender, a future sample, non-numbers and non-finite
    values, and accepts a well-formed message (hand-built cases)."""
    sc = load_docking_scenario(P7, SHORT)
    agent = DistributedDockingController(sc).agents["v1"]
    X, th = np.zeros((6, 6)), np.zeros((6, 3))
    ok = AgentMessage(sender="v2", sample=1, round=0, X=X, theta=th)
    assert agent.message_problem("v2", ok, 1) is None
    cases = {
        "shapes": AgentMessage(sender="v2", sample=1, round=0, X=np.zeros((5, 6)), theta=th),
        "not the neighbour": AgentMessage(sender="v1", sample=1, round=0, X=X, theta=th),
        "future sample": AgentMessage(sender="v2", sample=2, round=0, X=X, theta=th),
        "not numbers": AgentMessage(sender="v2", sample=1, round=0, X=X.astype(str), theta=th),
        "non-finite": AgentMessage(sender="v2", sample=1, round=0, X=X, theta=np.full((6, 3), np.nan)),
    }
    for words, msg in cases.items():
        problem = agent.message_problem("v2", msg, 1)
        assert problem is not None and words in problem, (words, problem)
