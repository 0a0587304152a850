"""Docking over acoustic- and optical-class links: compact messages, event triggers, stale data (issue 18, 2).

References: the linear-interpolation error bound (``a h² / 8`` for acceleration a over knots h apart) and
half a quantum for rounding; the algorithm of spec 05, which a perfect link must reproduce exactly
(:class:`~murkit.docking.transport.InProcessTransport`); the issue's link classes (acoustic: 1 s, 20 % loss,
10 kbit/s; optical: 1 Mbit/s, 10 ms) and its "done when" (P7 with R = 0.01 docks within 60 s over the
acoustic link, under the cap).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from murkit.docking.agents.network import load_network, network_from_dict
from murkit.docking.compact import CompactCodec, CompactFormat, knots, message_bits
from murkit.docking.dmpc import AgentMessage, DockingAgent
from murkit.docking.link_transport import LinkTransport
from murkit.docking.message_policy import StalePolicy, predict_forward
from murkit.docking.neighbour_consensus import neighbour_consensus
from murkit.docking.results import docking_summary
from murkit.docking.run import DockingResult, run_docking
from murkit.docking.setup import DockingScenario
from murkit.docking.transport import DistributedDockingController, InProcessTransport
from murkit.errors import ScenarioError
from murkit.scenario.docking import load_docking_scenario

P7 = "examples/docking-p7.yaml"
ACOUSTIC = "examples/docking-p7-network-acoustic.yaml"
DT = 0.05
N = 30

FAST = [
    "controller.weights.R=[0.01, 0.01, 0.01]",
    "controller.rounds=1",
    "simulation.samples=1200",
    "simulation.stop_at_capture=true",
]
"""P7 with the docking input weight R = 0.01 (Table P7's R = 10 does not dock, docs/reproduce.md), one
negotiation round per sample (over a 1 s link the neighbour's data do not change within a sample, so more
rounds only re-use them; it also keeps each run near 20 s), 60 s at most, stopped at capture."""


def _p7() -> DockingScenario:
    return load_docking_scenario(P7, FAST)


def _message(sender: str, sample: int, X: np.ndarray, theta: np.ndarray, rnd: int = 0) -> AgentMessage:
    return AgentMessage(sender=sender, sample=sample, round=rnd, X=X, theta=theta)


def _accelerating(a: float, psi0: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A plan of constant acceleration a (m/s²) along heading psi0 from rest at (1, 2), and a fixed θ."""
    t = np.arange(N + 1) * DT
    s = 0.5 * a * t**2
    X = np.zeros((N + 1, 6))
    X[:, 0], X[:, 1], X[:, 2] = 1.0 + s * np.cos(psi0), 2.0 + s * np.sin(psi0), psi0
    X[:, 3] = a * t
    theta = np.tile([0.5, -0.25, 0.1], (N + 1, 1))
    return X, theta


# -- send less: the compact encoding ---------------------------------------------------------------------
def test_compact_reconstruction_within_interpolation_bound() -> None:
    """Constant acceleration a = 0.5 m/s² (P7's u_max / m): stride 5 rebuilds every stage within
    a h²/8 + quantum/2 (h = 5 δt), the knots within quantum/2 (+ float32 base), the headings exactly."""
    a, stride, q = 0.5, 5, 1e-3
    X, theta = _accelerating(a)
    codec = CompactCodec(("v1", "v2"), CompactFormat(stride=stride, quantum_m=q, quantum_rad=q, dt=DT))
    data = codec.encode(_message("v1", 7, X, theta))
    back = codec.decode(data)
    assert len(data) * 8 == message_bits(codec.fmt, N + 1) == 8 * (13 + 6 * (4 + 2 * 7))
    h = stride * DT
    bound = a * h**2 / 8 + q / 2 + 1e-6
    err = np.max(np.abs(back.X[:, 0:2] - X[:, 0:2]), axis=0)
    assert np.all(err <= bound), (err, bound)
    assert np.max(err) > q / 2  # the interpolation error is really there (the bound is not vacuous)
    idx = knots(N + 1, stride)
    assert np.max(np.abs(back.X[idx, 0:2] - X[idx, 0:2])) <= q / 2 + 1e-6
    assert np.allclose(back.theta, theta, atol=q / 2 + 1e-6)
    assert back.sample == 7 and back.sender == "v1"


def test_compact_velocities_of_straight_motion() -> None:
    """Uniform motion at 0.2 m/s along heading 0.3 rad is rebuilt as surge 0.2 m/s, no sway, no yaw rate."""
    t = np.arange(N + 1) * DT
    X = np.zeros((N + 1, 6))
    X[:, 0], X[:, 1], X[:, 2] = 0.2 * t * np.cos(0.3), 0.2 * t * np.sin(0.3), 0.3
    codec = CompactCodec(("v1",), CompactFormat(stride=1, quantum_m=1e-5, quantum_rad=1e-5, dt=DT))
    back = codec.decode(codec.encode(_message("v1", 0, X, np.zeros((N + 1, 3)))))
    assert np.allclose(back.X[:, 3], 0.2, atol=1e-3)
    assert np.allclose(back.X[:, 4:6], 0.0, atol=1e-3)


def test_compact_refuses_out_of_range() -> None:
    """A plan that moves 40 m within its horizon does not fit int16 offsets of 1 mm: a clear error."""
    X, theta = _accelerating(0.5)
    X[-1, 0] += 40.0
    codec = CompactCodec(("v1",), CompactFormat())
    with pytest.raises(ValueError, match="quantisation range"):
        codec.encode(_message("v1", 0, X, theta))


# -- predict more --------------------------------------------------------------------------------------------
def test_predict_forward_aligns_stages_and_keeps_the_stamp() -> None:
    """A plan n samples old predicts the present in its stage n; the last stage is held; the stamp stays."""
    X, theta = _accelerating(0.5)
    old = predict_forward(_message("v2", 10, X, theta), 4)
    assert np.array_equal(old.X[0], X[4]) and np.array_equal(old.X[-1], X[-1])
    assert old.sample == 10


def test_stale_policy_gain() -> None:
    """Full step up to fresh_s, fresh_s / age beyond, frozen beyond max_age_s."""
    p = StalePolicy(fresh_s=0.5, max_age_s=3.0)
    assert p.gain(0.2) == 1.0 and p.gain(1.0) == pytest.approx(0.5) and p.gain(3.5) == 0.0


# -- the link model ----------------------------------------------------------------------------------------
def test_perfect_link_is_the_in_process_algorithm() -> None:
    """Perfect link, raw float64, no trigger: every round's inbox equals InProcessTransport's, bit for bit."""
    sc = _p7()
    link = LinkTransport(sc, network_from_dict({"murkit": 1}, sc))
    ref = InProcessTransport(sc.graph)
    rng = np.random.default_rng(0)
    for k in range(3):
        out = {
            v: _message(v, k, rng.normal(size=(N + 1, 6)), rng.normal(size=(N + 1, 3)))
            for v in sc.vehicle_names()
        }
        got, want = link.exchange(out), ref.exchange(out)
        for v in want:
            assert set(got[v]) == set(want[v])
            for s in want[v]:
                assert np.array_equal(got[v][s].X, want[v][s].X)
                assert np.array_equal(got[v][s].theta, want[v][s].theta)


def test_trigger_holds_back_an_unchanged_plan() -> None:
    """A plan that only moved along its own prediction (shifted) is not sent again, until the heartbeat."""
    sc = _p7()
    net = network_from_dict({"murkit": 1, "message": {"send_threshold_m": 1e-3, "max_interval_s": 0.2}}, sc)
    link = LinkTransport(sc, net)
    X = np.zeros((N + 1, 6))
    X[:, 0] = np.arange(N + 1) * 0.01  # moves 1 cm per stage and stops at the horizon's end
    theta = np.zeros((N + 1, 3))
    sent = []
    for k in range(6):
        shifted = predict_forward(_message("v1", 0, X, theta), k)
        msg = _message("v1", k, shifted.X, theta)
        link.exchange({"v1": msg, "v2": _message("v2", k, np.zeros((N + 1, 6)), theta)})
        sent.append(link.bits_by_sender_last_round["v1"] > 0)
    assert sent == [True, False, False, False, True, False]  # heartbeat at 0.2 s = 4 samples


def test_network_file_message_keys() -> None:
    """The acoustic example loads (1e-3 is a number); an unknown key and an inconsistent pair name the key."""
    sc = _p7()
    net = load_network(ACOUSTIC, sc)
    assert net.message.encoding == "compact" and net.message.quantum_m == 1e-3
    assert net.message.stale is not None and net.message.update_on == "new_data"
    assert net.as_dict()["message"]["stride"] == 5
    with pytest.raises(ScenarioError, match="message"):
        network_from_dict({"murkit": 1, "message": {"strides": 5}}, sc)
    with pytest.raises(ScenarioError, match="stale_fresh_s"):
        network_from_dict({"murkit": 1, "message": {"stale_max_age_s": 2.0}}, sc)
    assert network_from_dict({"murkit": 1}, sc).message.encoding == "raw"


# -- closed loop -----------------------------------------------------------------------------------------------
def _run(sc: DockingScenario, net: dict[str, Any] | None) -> DockingResult:
    if net is None:
        return run_docking(sc)
    spec = network_from_dict(net, sc) if "murkit" in net else load_network(net["file"], sc)
    return run_docking(sc, controller=DistributedDockingController(sc, LinkTransport(sc, spec)))


@pytest.fixture(scope="module")
def ideal() -> DockingResult:
    """P7 (FAST) over the ideal in-process exchange."""
    return _run(_p7(), None)


def test_optical_link_docks_as_the_ideal_one(ideal: DockingResult) -> None:
    """1 Mbit/s and 10 ms one way: a 17952-bit float64 message takes 18 ms + 10 ms, inside the 50 ms round,
    so every message is fresh and the closed loop is the ideal one: the same docking time."""
    sc = _p7()
    optical = {"murkit": 1, "defaults": {"latency_s": 0.01, "bandwidth_bps": 1e6}}
    result = _run(sc, optical)
    assert ideal.docking_time is not None
    assert result.docking_time == pytest.approx(ideal.docking_time, abs=1e-9)
    summary = docking_summary(result)
    assert summary["max_bit_rate_per_direction"] < 1e6


def test_acoustic_link_docks_within_60_s_under_the_cap(tmp_path: Path) -> None:
    """1 s latency, 20 % loss, 10 kbit/s (the issue's test): P7 with R = 0.01 docks within 60 s and each
    direction carries under 10 kbit/s, measured from the bytes the transport sent."""
    sc = _p7()
    result = _run(sc, {"file": ACOUSTIC})
    summary = docking_summary(result)
    assert result.docking_time is not None and result.docking_time <= 60.0
    rates = summary["bit_rate_per_direction"]
    assert set(rates) == {"v1->v2", "v2->v1"}
    assert 0.0 < max(rates.values()) < 10_000.0


# -- robust over the acoustic link: the neighbour's consensus rebuilt from its pose --------------------------
ROBUST = "examples/docking-p7-network-acoustic-rebuilt.yaml"
CONE_MARGIN = ["controller.cone_margin_deg=5"]
"""The cones negotiated 5° inside the cameras' 25° half-angle: "held within their margin" means the bearing
never leaves the field of view itself."""
COPY_AGREEMENT = 2.0
"""Largest difference of the two ends' stage-0 consensus multipliers at capture (measured 1.2 on seed 2; the
sent-consensus configuration has them 5.5 apart at the same time on the same seed and 9.6 apart at its
capture on seed 3, with the multipliers themselves up to 40)."""


def test_rebuilt_consensus_is_the_local_minimiser() -> None:
    """θ enters v2's local problem only through ``(q - θ)ᵀP(q - θ) - µᵀθ`` (v2 is the edge's head), whose
    minimiser is ``q + P⁻¹µ/2``. Independent check: the stage-wise problem that carries θ as decision
    variables (``consensus: states``), solved to convergence by IPOPT, gives the θ that v1 rebuilds from v2's
    states and its own copy of µ, to round-off."""
    sc = load_docking_scenario(
        P7,
        [
            *FAST,
            "controller.consensus=states",
            "controller.solver.name=ipopt",
            "controller.solver.max_iter=200",
            "controller.multiplier_update=subgradient",
        ],
    )
    agent = DockingAgent(sc, "v2")
    edge = agent.edges[0]
    assert (edge.tail, edge.head) == ("v1", "v2")
    rng = np.random.default_rng(1)
    mu = np.tile([3.0, -4.0, 0.5], (N + 1, 1)) + rng.normal(size=(N + 1, 3))
    edge.mu = mu.copy()
    agent.begin_sample(sc.vehicle("v2").x0, 0)
    msg = agent.solve_round(final=True)
    rebuilt = neighbour_consensus(sc, "v1")[edge.index].theta(msg.X, mu)
    assert np.max(np.abs(rebuilt - msg.theta)) < 1e-8
    assert np.max(np.abs(msg.theta - msg.X[:, 0:3])) > 0.1  # µ really moved θ off the pose (not vacuous)


def test_rebuilt_only_where_every_multiplier_is_known() -> None:
    """Three vehicles on one rendezvous slot (a complete graph): v2's slot also carries the edge v2-v3, whose
    multiplier v1 does not hold, so v1 rebuilds nobody's θ; with two vehicles each rebuilds the other's."""
    sc = _p7()
    assert set(neighbour_consensus(sc, "v1")) == set(neighbour_consensus(sc, "v2")) == {0}
    three = load_docking_scenario(
        P7,
        [
            *FAST,
            "vehicles.v3={model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}, "
            "initial: {position: [1, 6], yaw: 0.0, velocity: [0, 0, 0]}}",
            "links=[[v1, v2], [v2, v3], [v1, v3]]",
        ],
    )
    assert neighbour_consensus(three, "v1") == {}


def test_neighbour_consensus_key() -> None:
    """``message.neighbour_consensus`` is ``sent`` by default, ``rebuilt`` in the robust example; another
    value is refused naming the key."""
    sc = _p7()
    assert network_from_dict({"murkit": 1}, sc).message.neighbour_consensus == "sent"
    net = load_network(ROBUST, sc)
    assert net.message.neighbour_consensus == "rebuilt" and net.message.update_on == "every_round"
    assert LinkTransport(sc, net).consensus_from_pose
    with pytest.raises(ScenarioError, match="neighbour_consensus"):
        network_from_dict({"murkit": 1, "message": {"neighbour_consensus": "guessed"}}, sc)


@pytest.fixture(scope="module")
def robust_seed2() -> tuple[DockingResult, DistributedDockingController]:
    """P7 (FAST, 5° cone margin) over the acoustic link with rebuilt consensus, loss seed 2 (the seed on
    which the sent-consensus configuration does not dock within 60 s)."""
    sc = load_docking_scenario(P7, [*FAST, *CONE_MARGIN])
    spec = replace(load_network(ROBUST, sc), seed=2)
    ctl = DistributedDockingController(sc, LinkTransport(sc, spec))
    return run_docking(sc, controller=ctl), ctl


def test_acoustic_docking_robust_to_the_loss_seed(
    robust_seed2: tuple[DockingResult, DistributedDockingController],
) -> None:
    """Issue 18's "done when" on the seed that failed: 1 s latency, 20 % loss, 10 kbit/s; P7 (R = 0.01) docks
    within 60 s, each direction under the 10 kbit/s cap (bytes sent), and the two ends' copies of the
    consensus multiplier agree at capture (their difference decays: module murkit.docking.neighbour_consensus)."""
    result, ctl = robust_seed2
    assert result.docking_time is not None and result.docking_time <= 60.0
    rates = docking_summary(result)["bit_rate_per_direction"]
    assert 0.0 < max(rates.values()) < 10_000.0
    mu1, mu2 = ctl.agents["v1"].edges[0].mu, ctl.agents["v2"].edges[0].mu
    assert np.max(np.abs(mu1[0] - mu2[0])) < COPY_AGREEMENT


def test_acoustic_cones_held_within_their_margin(
    robust_seed2: tuple[DockingResult, DistributedDockingController],
) -> None:
    """Near capture the negotiated cones are linearised on one-second-old data; with the 5° margin the bearing
    of each coupled camera stays inside the camera's own field of view (25°) at every sample up to capture."""
    result, _ = robust_seed2
    sc = result.scenario
    for v, cam in sc.cameras():
        if cam.target in sc.objects:
            continue
        excess = np.abs(result.bearings[f"{v.name}.{cam.name}"]) - cam.half_angle
        assert np.max(excess) <= 0.0, (v.name, cam.name, np.max(excess))
