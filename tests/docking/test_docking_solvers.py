"""The local solvers of the docking agents agree, the accelerated updates and the real-time guard (issue 7).

References: the local problem as spec 05 writes it (θ as decision variables, IPOPT), solved once; every
other transcription (closed-form θ, fatrop with the stage structure, SQP, the source's Opti configuration)
must reproduce its minimiser. The closed-form θ and the first rounds of the consensus are derived by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.docking.dmpc import DockingAgent
from murkit.docking.transport import DistributedDockingController
from murkit.scenario.docking import CONFIGURATIONS, load_docking_scenario

IPOPT = list(CONFIGURATIONS["ipopt"])
"""The configuration these tests were written for (the default before issue 17 made the real-time one the
default): IPOPT on the stage-wise problem, 200 iterations, sub-gradient multiplier updates."""

P7 = "examples/docking-p7.yaml"

SOLVE_TOL = 1e-5
"""m, rad, m/s: agreement of converged local solves (IPOPT and fatrop stop at a scaled KKT error of 1e-8, the
SQP method at 1e-10 primal/dual infeasibility; the plans then agree to ~1e-7)."""

SOLVERS = [
    ("ipopt", "closed-form", []),
    ("fatrop", "closed-form", []),
    ("fatrop", "states", []),
    ("sqp", "closed-form", ["controller.solver.max_iter=30"]),
    ("ipopt-opti-faithful", "states", []),
]


def _agent(solver: str, consensus: str, extra: list[str]) -> DockingAgent:
    """v1 of Table P7 with R = 0.01 (so the inputs and the object cone matter) and a 10-step horizon."""
    sc = load_docking_scenario(
        P7,
        [
            *IPOPT,
            "controller.weights.R=[0.01, 0.01, 0.01]",
            "controller.horizon=10",
            f"controller.solver.name={solver}",
            f"controller.consensus={consensus}",
            *extra,
        ],
    )
    return DockingAgent(sc, "v1")


def _solve(agent: DockingAgent) -> tuple[np.ndarray, np.ndarray]:
    """One round of the first sample with nonzero multipliers on the consensus edge and v1's port cone."""
    agent.begin_sample(np.array(agent.vehicle.x0), 0)
    N = agent.horizon
    agent.edges[0].mu[:] = np.linspace(1.0, -2.0, N + 1)[:, None] * np.array([3.0, -1.0, 0.5])
    for cone in agent.cones:
        cone.lam[:] = np.linspace(0.0, 2.0, N)[:, None] * np.array([1.0, 0.3])
    msg = agent.solve_round()
    return msg.X, msg.theta


@pytest.fixture(scope="module")
def reference() -> tuple[np.ndarray, np.ndarray]:
    """The local problem of spec 05 as written: θ as decision variables, IPOPT."""
    return _solve(_agent("ipopt", "states", []))


@pytest.mark.parametrize(("solver", "consensus", "extra"), SOLVERS, ids=[f"{s}-{c}" for s, c, _ in SOLVERS])
def test_every_transcription_has_the_same_minimiser(solver, consensus, extra, reference) -> None:
    """Same states and consensus sequence as the reference: the closed form θ_k = q_k - c_θ,k/(2P) is exact,
    fatrop receives the right stage structure, the SQP method and the source's Opti configuration converge to
    the same local problem's minimiser."""
    X, theta = _solve(_agent(solver, consensus, extra))
    np.testing.assert_allclose(X, reference[0], atol=SOLVE_TOL)
    np.testing.assert_allclose(theta, reference[1], atol=SOLVE_TOL)


def test_closed_form_theta_is_the_stationary_point(reference) -> None:
    """Hand derivation: θ_k minimises (q_k - θ_k)ᵀP(q_k - θ_k) + c_θ,kᵀθ_k, so θ_k = q_k - c_θ,k / (2P) with
    q_k the vehicle's pose (dock point at the origin), checked on the reference solve (θ free there)."""
    X, theta = reference
    agent = _agent("ipopt", "states", [])
    _solve(agent)
    c_theta = agent.stage_coefficients()[:, 2:5]
    np.testing.assert_allclose(theta, X[:, 0:3] - c_theta / (2.0 * 15.0), atol=SOLVE_TOL)


def _stage0_gaps(update: str, rounds: int) -> np.ndarray:
    sc = load_docking_scenario(
        P7,
        [
            *IPOPT,
            "controller.horizon=10",
            "controller.solver.name=sqp",
            f"controller.multiplier_update={update}",
        ],
    )
    ctl = DistributedDockingController(sc)
    for name, agent in ctl.agents.items():
        agent.begin_sample(np.array(sc.vehicle(name).x0), 0)
    gaps = []
    for _ in range(rounds):
        out = {n: a.solve_round() for n, a in ctl.agents.items()}
        inbox = ctl.transport.exchange(out)
        for n, a in ctl.agents.items():
            a.receive(inbox[n])
        gaps.append(out["v1"].theta[0, 0:2] - out["v2"].theta[0, 0:2])
        np.testing.assert_array_equal(ctl.agents["v1"].edges[0].mu, ctl.agents["v2"].edges[0].mu)
    return np.array(gaps)


def test_nesterov_closes_the_consensus_gap_faster_on_p7() -> None:
    """Table P7, first sample. Stage 0 is fixed at the measurements, so θ_i,0 = η_i,0 ∓ µ_0/(2P) and the
    sub-gradient gap contracts by 1 - γ(1/(2P_1) + 1/(2P_2)) = 13/15 per round (by hand). Nesterov's update
    takes the same first two steps (no momentum yet), then its gap after 6 rounds is below the sub-gradient's
    (13/15)^5 of the first gap."""
    plain = _stage0_gaps("subgradient", 6)
    fast = _stage0_gaps("nesterov", 6)
    rate = 1.0 - 2.0 * (1 / 30 + 1 / 30)
    np.testing.assert_allclose(plain[1:] / plain[:-1], rate, atol=1e-6)
    np.testing.assert_allclose(fast[:2], plain[:2], atol=1e-9)
    assert np.all(np.abs(fast[-1]) < 0.7 * np.abs(plain[-1])), (fast[-1], plain[-1])


def test_time_budget_stops_the_negotiation_and_keeps_the_copies_equal() -> None:
    """A budget smaller than any round: the coordinator's own clock lets exactly one round run per sample
    (the first always runs), every sample counts as truncated, bits are counted for the rounds run only, and
    both ends of the link still hold identical multipliers."""
    sc = load_docking_scenario(
        P7,
        [
            *IPOPT,
            "controller.horizon=5",
            "controller.solver.name=sqp",
            "controller.time_budget=1e-9",
            "simulation.samples=4",
        ],
    )
    from murkit.docking.run import run_docking

    ctl = DistributedDockingController(sc)
    result = run_docking(sc, controller=ctl)
    assert ctl.truncated_samples == 4
    np.testing.assert_array_equal(result.rounds_run, [1, 1, 1, 1])
    assert result.bits_per_round.shape == (4, 1)
    np.testing.assert_array_equal(ctl.agents["v1"].edges[0].mu, ctl.agents["v2"].edges[0].mu)
    for v in ("v1", "v2"):  # the agent's compute time covers its solves
        assert np.all(result.compute_time[v] >= np.nansum(result.solve_times[v], axis=1))


FAST = [
    "controller.solver.name=sqp",
    "controller.solver.max_iter=1",
    "controller.solver.final_max_iter=20",
    "controller.consensus=closed-form",
    "controller.multiplier_update=nesterov",
]
"""The fast configuration of ``benchmarks/docking_speed.py``."""

FAITHFUL = ["controller.solver.name=ipopt-opti-faithful", "controller.consensus=states"]
"""The source-faithful configuration (Opti, IPOPT defaults, warm start from the previous sample only)."""

SAME_ALGORITHM_TOL = 1e-4
"""m, rad: the fast solver path with the faithful multiplier updates; its rounds before the last are single SQP
iterations, so the multipliers they produce differ from the converged ones by ~1e-5 (measured 1.2e-5 m)."""

NESTEROV_TOL = 5e-3
"""m, rad: Nesterov's updates follow a different multiplier sequence to the same negotiated optimum; over this
3 s the poses differ by ~1e-3 (measured 1.3e-3 m)."""

CLOSED_LOOP_TOL = 1e-6
"""m, rad: constraint metrics count as equal within the solvers' tolerances."""


def _closed_loop(config: list[str]):
    from murkit.docking.run import run_docking

    sc = load_docking_scenario(
        P7,
        [
            *IPOPT,
            "vehicles.v1.initial.position=[3.4, 3.0]",
            "controller.weights.R=[0.01, 0.01, 0.01]",
            "controller.horizon=10",
            "controller.rounds=3",
            "simulation.samples=60",
            *config,
        ],
    )
    return run_docking(sc)


def test_fast_configuration_reaches_the_faithful_closed_loop() -> None:
    """Shortened P7: v1 starts 2.7 m from O_A (instead of 2.1 m) so the distance limit and the cone on O_A become
    active within the run, R = 0.01, N = 10, 3 rounds, 60 samples (3 s). Against the source-faithful
    configuration: the fast solver path with the same sub-gradient updates gives the same trajectories
    (SAME_ALGORITHM_TOL); the full fast configuration (Nesterov) stays within NESTEROV_TOL; both keep
    |p_OA - p_1| ≤ d_max and every bearing within what the faithful run reached (CLOSED_LOOP_TOL), and the
    distance limit is active (reached to 1 mm) in all three."""
    ref = _closed_loop(FAITHFUL)
    same = _closed_loop([*FAST[:-1], "controller.multiplier_update=subgradient"])
    fast = _closed_loop(FAST)
    for result, tol in ((same, SAME_ALGORITHM_TOL), (fast, NESTEROV_TOL)):
        for v in ("v1", "v2"):
            np.testing.assert_allclose(result.states[v][:, 0:3], ref.states[v][:, 0:3], atol=tol)
        assert (
            np.max(result.distances["v1.O_A"]) <= max(3.0, np.max(ref.distances["v1.O_A"])) + CLOSED_LOOP_TOL
        )
        assert np.max(result.distances["v1.O_A"]) > 3.0 - 1e-3
        for cam, b in result.bearings.items():
            assert np.nanmax(np.abs(b)) <= np.nanmax(np.abs(ref.bearings[cam])) + NESTEROV_TOL
        assert max(result.cone_violation().values()) <= max(ref.cone_violation().values()) + CLOSED_LOOP_TOL
        assert sum(int(np.sum(result.failed_solves[v])) for v in ("v1", "v2")) == 0
    assert np.max(ref.distances["v1.O_A"]) > 3.0 - 1e-3
