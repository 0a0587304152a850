"""Closed-loop docking of Table P7 under the distributed MPC, against spec 05's expectations and references.

Runs are shortened for the test budget (IPOPT costs ~5-20 ms per local solve, so the full 800 samples x 2
vehicles x 15 rounds takes minutes): every shortening is stated in the fixture that makes it.
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.control.mpc import Fallback
from murkit.docking.centralised import CentralisedDockingController
from murkit.docking.dmpc import FLOAT_BITS, AgentMessage
from murkit.docking.results import docking_summary
from murkit.docking.run import DockingResult, DockingRun, consensus_point, run_docking
from murkit.docking.transport import DistributedDockingController
from murkit.scenario.docking import CONFIGURATIONS, load_docking_scenario

P7 = "examples/docking-p7.yaml"

IPOPT = list(CONFIGURATIONS["ipopt"])
"""The configuration these tests were written for (the default before issue 17 made the real-time one the
default): IPOPT on the stage-wise problem, 200 iterations, sub-gradient multiplier updates."""

D_MAX_TOL = 1e-6
"""m: d_max is a hard local constraint of v1's problem; IPOPT satisfies it to ~1e-8 at the prediction's first
stage, and the plant (same RK4 model) reproduces the prediction exactly."""

CONE_OVERSHOOT = np.radians(1.5)
"""rad: the negotiated cones are enforced only through multipliers after a finite number of rounds, so the
bearings may overshoot the limit slightly (spec 05); with 3 rounds per sample the overshoot measured is below
0.7°; the purely local cone on O_A is hard and gets no allowance."""

LOCAL_CONE_TOL = 1e-6
"""rad: the cone on O_A is a hard constraint of v1's own problem (exact in its heading)."""

RENDEZVOUS_TOL = 0.15
"""m: DMPC and centralised MPC share the constraints but not the cost weighting (Σ_i |η_i - θ|²_P against the
Laplacian |η_1 - η_2|²_P, twice as stiff), so they take different paths to the meeting point; 0.15 m is three
capture tolerances and a tenth of the initial separation."""


@pytest.fixture(scope="module")
def constrained() -> DockingResult:
    """P7 geometry and tuning, shortened: input weight R reduced 10 -> 0.01 so the vehicles move fast enough for
    the cones and the distance limit to become active within 120 samples (6 s; with Table P7's R = 10 the
    vehicles close only ~0.4 m in 40 s), and 3 negotiation rounds instead of 15 (5x fewer solves)."""
    sc = load_docking_scenario(
        P7,
        [*IPOPT, "controller.weights.R=[0.01, 0.01, 0.01]", "controller.rounds=3", "simulation.samples=120"],
    )
    return run_docking(sc)


def test_v1_stays_within_d_max_and_it_binds(constrained: DockingResult) -> None:
    """|p_OA - p_1| ≤ d_max = 3 m at every sample (D_MAX_TOL), and the limit is reached (it pulls on v1)."""
    d = constrained.distances["v1.O_A"]
    assert np.max(d) <= 3.0 + D_MAX_TOL
    assert np.max(d) > 3.0 - 1e-3


def test_bearings_stay_in_their_cones(constrained: DockingResult) -> None:
    """Every bearing stays within ±25° plus CONE_OVERSHOOT (negotiated) or LOCAL_CONE_TOL (local, hard)."""
    alpha = np.radians(25.0)
    for key, b in constrained.bearings.items():
        bound = alpha + (LOCAL_CONE_TOL if key == "v1.front" else CONE_OVERSHOOT)
        assert np.nanmax(np.abs(b)) <= bound, (key, np.degrees(np.nanmax(np.abs(b))))
    # the negotiated cones are actually pressed: some bearing comes within 1° of its limit
    near = [np.nanmax(np.abs(b)) for k, b in constrained.bearings.items() if k != "v1.front"]
    assert max(near) > alpha - np.radians(1.0)


def test_vehicles_converge(constrained: DockingResult) -> None:
    """The separation shrinks at every sample, and in 6 s by more than one vehicle alone could close at full
    thrust on both axes (√2 u_max / D · 6 s = 1.41 m): both move towards each other. The consensus copies
    agree."""
    p1, p2 = constrained.states["v1"][:, 0:2], constrained.states["v2"][:, 0:2]
    d = np.hypot(*(p1 - p2).T)
    assert np.all(np.diff(d) < 0.0)
    one_alone = np.sqrt(2.0) * 5.0 / 30.0 * 6.0
    assert d[0] - d[-1] > one_alone
    towards = (p2[0] - p1[0]) / d[0]
    assert np.dot(p1[-1] - p1[0], towards) > 0.0 and np.dot(p2[-1] - p2[0], -towards) > 0.0
    gap = np.max(np.abs(constrained.consensus["v1"][-1] - constrained.consensus["v2"][-1]))
    assert gap < 0.05


def test_bits_per_round_equal_message_size(constrained: DockingResult) -> None:
    """Each round every vehicle broadcasts its state trajectory (N+1) x 6 and consensus sequence (N+1) x 3 as
    64-bit floats (spec 05, "Communication"); counted here from the spec, independently of the transport."""
    N = 30
    per_vehicle = ((N + 1) * 6 + (N + 1) * 3) * 64
    assert np.all(constrained.bits_per_round == 2 * per_vehicle)
    summary = docking_summary(constrained)
    assert summary["bit_rate"] == pytest.approx(2 * per_vehicle * 3 / 0.05)
    # and the wire format carries exactly that many payload bytes after its header
    msg = AgentMessage(sender="v1", sample=0, round=0, X=np.zeros((N + 1, 6)), theta=np.zeros((N + 1, 3)))
    data = msg.to_bytes()
    header = len(data) - msg.payload().nbytes
    assert (len(data) - header) * 8 == per_vehicle == msg.payload_bits
    assert FLOAT_BITS == 64
    back = AgentMessage.from_bytes(data)
    assert back.sender == "v1" and back.X.shape == (N + 1, 6)


def test_no_fallbacks_in_a_feasible_run(constrained: DockingResult) -> None:
    """Every local solve of the feasible P7 run succeeds."""
    for v in ("v1", "v2"):
        assert np.count_nonzero(constrained.fallbacks[v]) == 0
        assert np.sum(constrained.failed_solves[v]) == 0


def test_consensus_gap_contracts_at_the_dual_ascent_rate() -> None:
    """Table P7 as given, first sample, L = 15 rounds. At stage 0 the states are the measurements, so θ_i,0 =
    η_i,0 ∓ µ_0 / (2P) in closed form and the gap contracts by exactly 1 - γ (1/(2P_1) + 1/(2P_2)) = 13/15
    per round (derived by hand from the local Lagrangians of spec 05)."""
    sc = load_docking_scenario(P7, IPOPT)
    ctl = DistributedDockingController(sc)
    for name, agent in ctl.agents.items():
        agent.begin_sample(np.array(sc.vehicle(name).x0), 0)
    gaps = []
    for _ in range(6):
        out = {n: a.solve_round() for n, a in ctl.agents.items()}
        inbox = ctl.transport.exchange(out)
        for n, a in ctl.agents.items():
            a.receive(inbox[n])
        gaps.append(out["v1"].theta[0, 0:2] - out["v2"].theta[0, 0:2])
    ratios = np.array(gaps[1:]) / np.array(gaps[:-1])
    np.testing.assert_allclose(ratios, 1.0 - 2.0 * (1 / 30 + 1 / 30), atol=1e-6)
    np.testing.assert_allclose(gaps[0], [3.0, 5.0], atol=1e-6)  # round 0: µ = 0, θ_i = η_i
    # both ends of the link hold identical multiplier copies
    np.testing.assert_array_equal(ctl.agents["v1"].edges[0].mu, ctl.agents["v2"].edges[0].mu)


def test_dmpc_and_centralised_meet_at_similar_points() -> None:
    """Shortened rendezvous: v2 starts 1.44 m from v1 (instead of 5.8 m), R = 0.01, 3 rounds, 140 samples, so
    both controllers converge within the run. The distributed and the centralised MPC (Laplacian cost, hard
    cones) meet at points within RENDEZVOUS_TOL; headings are not compared (the cost is semidefinite in the
    common heading, spec 05)."""
    ov = [
        "vehicles.v2.initial.position=[3.2, 1.8]",
        "controller.weights.R=[0.01, 0.01, 0.01]",
        "controller.rounds=3",
        "simulation.samples=140",
    ]
    sc = load_docking_scenario(P7, [*IPOPT, *ov])
    dist = run_docking(sc)
    cent = run_docking(sc, controller=CentralisedDockingController(sc))
    for r in (dist, cent):
        assert np.hypot(*(r.states["v1"][-1, 0:2] - r.states["v2"][-1, 0:2])) < 0.05
    np.testing.assert_allclose(consensus_point(dist)[0:2], consensus_point(cent)[0:2], atol=RENDEZVOUS_TOL)
    assert dist.docked and cent.docked


def test_infeasible_problem_falls_back_and_is_counted() -> None:
    """Forced infeasibility after two good samples: v1's d_max cut to 1 m while it is 2.1 m from O_A (it cannot
    close 1.1 m in one step). Horizon 5, 2 rounds (short, so the shifted plan runs out within the test). v1
    applies its last plan shifted, then zero thrust; v2 keeps negotiating; nothing raises; the summary counts
    every fallback sample."""
    sc = load_docking_scenario(
        P7, [*IPOPT, "controller.horizon=5", "controller.rounds=2", "simulation.samples=9"]
    )
    ctl = DistributedDockingController(sc)
    run = DockingRun(sc, controller=ctl)
    good = [run.step() for _ in range(2)]
    plan = good[-1].control.plans["v1"]
    assert plan.shape == (6, 6)
    ctl.agents["v1"].set_distance_limit("O_A", 1.0)
    bad = [run.step() for _ in range(7)]
    kinds = [s.control.fallbacks["v1"] for s in bad]
    assert kinds[:4] == [Fallback.SHIFTED] * 4 and kinds[4:] == [Fallback.ZERO] * 3
    np.testing.assert_array_equal(bad[-1].inputs["v1"], np.zeros(3))
    assert all(s.control.fallbacks["v2"] is Fallback.NONE for s in bad)
    summary = docking_summary(run.result())
    assert summary["fallbacks_by_vehicle"] == {"v1": 7, "v2": 0}
    assert summary["failed_solves_by_vehicle"]["v1"] == 7 * 2
    # and why: IPOPT's own verdict on every failed solve (its restoration phase proves the cut infeasible)
    assert summary["failed_solve_statuses"] == {"v1": {"Infeasible_Problem_Detected": 7 * 2}, "v2": {}}
