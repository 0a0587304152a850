"""Message exchange between docking agents, and the coordinator of the negotiation rounds (spec 05).

A :class:`Transport` delivers every agent's broadcast to its graph neighbours and counts what was sent; the
in-process one serialises each message to bytes and back, as a network transport would, so its timing and its
bit count stand for a real link. :class:`DistributedDockingController` runs the algorithm of spec 05 every
sample: for r = 0 … L-1, every agent solves its local problem, the messages are exchanged, and every agent
updates its multipliers; the final multipliers carry over to the next sample and the first inputs are applied.
A process-per-vehicle transport (issue 8) replaces :class:`InProcessTransport` and runs the same agents.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from murkit.control.graph import Graph
from murkit.control.mpc import Fallback
from murkit.docking.dmpc import AgentMessage, AgentStep, DockingAgent
from murkit.docking.setup import DockingScenario
from murkit.docking.target import active_pairs, pair_levels


class Transport(Protocol):
    """Delivers one round of broadcasts."""

    def exchange(self, outgoing: Mapping[str, AgentMessage]) -> dict[str, dict[str, AgentMessage]]:
        """Deliver every sender's message to its neighbours; returns recipient -> {sender: message}."""
        ...

    @property
    def bits_last_round(self) -> int:
        """Payload bits sent in the last :meth:`exchange` (one broadcast per sender)."""
        ...


class InProcessTransport:
    """Broadcast over the communication graph inside one process (messages pass through bytes).

    Parameters
    ----------
    graph : Graph
        Who hears whom.
    """

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self._bits = 0
        self._by_sender: dict[str, int] = {}

    @property
    def bits_last_round(self) -> int:
        """Payload bits sent in the last exchange: one broadcast per sender, 64 bits per number."""
        return self._bits

    @property
    def bits_by_sender_last_round(self) -> dict[str, int]:
        """Payload bits each vehicle broadcast in the last exchange."""
        return dict(self._by_sender)

    def exchange(self, outgoing: Mapping[str, AgentMessage]) -> dict[str, dict[str, AgentMessage]]:
        """Deliver every message to the sender's neighbours."""
        wire = {name: msg.to_bytes() for name, msg in outgoing.items()}
        self._by_sender = {name: msg.payload_bits for name, msg in outgoing.items()}
        self._bits = sum(self._by_sender.values())
        inbox: dict[str, dict[str, AgentMessage]] = {v: {} for v in self.graph.vertices}
        for sender, data in wire.items():
            for recipient in self.graph.neighbours(sender):
                inbox[recipient][sender] = AgentMessage.from_bytes(data)
        return inbox


@dataclass(frozen=True, kw_only=True, slots=True)
class ControlOutput:
    """What a docking controller decided at one sample.

    Parameters
    ----------
    inputs : dict vehicle -> (3,) applied input (N, N, N m).
    fallbacks : dict vehicle -> Fallback
    plans : dict vehicle -> (N+1, 6) predicted states.
    consensus : dict vehicle -> (N+1, 3) consensus sequence (the predicted dock poses for a centralised
        controller).
    solve_times : dict vehicle -> (L,) per-round local solve times, s (a centralised controller reports one
        solve under every vehicle's name).
    failed_solves : dict vehicle -> int
        Failed solves in this sample.
    bits_per_round : (L,) payload bits sent in each round (all senders).
    time_solve, time_exchange, time_update : float
        Wall time of the sample spent in local solves, message exchange and multiplier updates, s.
    multipliers : dict column -> value
        Summary of the multipliers after the sample (see :func:`multiplier_summary`).
    compute_times : dict vehicle -> float
        Wall time each vehicle spent computing in the sample (all rounds: local solves and multiplier
        updates; a centralised controller reports its one solve), s.
    compute_cpu_times : dict vehicle -> float
        The same in CPU time, s.
    rounds_run : int
        Negotiation rounds run (fewer than L when the real-time guard stopped the negotiation).
    failure_statuses : dict vehicle -> tuple of str
        The solver's return status of each failed solve in the sample (why the fallback was needed).
    rejected_messages : dict vehicle -> int
        Neighbour messages the vehicle refused as unusable in the sample (non-finite numbers, wrong shape).
    bits_by_sender : dict vehicle -> int
        Bits each vehicle broadcast in the sample (all rounds): what each of its directed links carried.
    """

    inputs: dict[str, np.ndarray]
    fallbacks: dict[str, Fallback]
    plans: dict[str, np.ndarray]
    consensus: dict[str, np.ndarray]
    solve_times: dict[str, np.ndarray]
    failed_solves: dict[str, int]
    bits_per_round: np.ndarray
    time_solve: float
    time_exchange: float
    time_update: float
    multipliers: dict[str, float]
    compute_times: dict[str, float] = field(default_factory=dict)
    compute_cpu_times: dict[str, float] = field(default_factory=dict)
    rounds_run: int = 1
    failure_statuses: dict[str, tuple[str, ...]] = field(default_factory=dict)
    rejected_messages: dict[str, int] = field(default_factory=dict)
    bits_by_sender: dict[str, int] = field(default_factory=dict)


@runtime_checkable
class CaptureListener(Protocol):
    """A controller that wants to know which pairs have been captured (a target's sequence)."""

    def captured(self, pairs: set[tuple[str, str]]) -> None:
        """The pairs ``(a, b)`` captured so far."""
        ...


class DockingController(Protocol):
    """A controller the docking run can drive."""

    label: str
    """Short name for reports (``"distributed"``, ``"centralised"``)."""

    def compute(self, sample: int, states: Mapping[str, np.ndarray]) -> ControlOutput:
        """Compute the inputs of one sample from the measured planar states (6,) of every vehicle."""
        ...

    def multiplier_columns(self) -> list[str]:
        """Names of the entries of :attr:`ControlOutput.multipliers`, in a fixed order."""
        ...


def multiplier_summary(agents: Mapping[str, DockingAgent]) -> dict[str, float]:
    """Per edge: µ at stage 0 (N, E, ψ), ‖µ‖; per coupled camera: max λ⁺, max λ⁻; per clearance: max λ.

    Each multiplier is read from one end of its link (both ends hold identical copies).
    """
    out: dict[str, float] = {}
    seen: set[str] = set()
    for agent in agents.values():
        for edge in agent.edges:
            if edge.key in seen:
                continue
            seen.add(edge.key)
            out[f"{edge.key}.mu_N"] = float(edge.mu[0, 0])
            out[f"{edge.key}.mu_E"] = float(edge.mu[0, 1])
            out[f"{edge.key}.mu_psi"] = float(edge.mu[0, 2])
            out[f"{edge.key}.mu_norm"] = float(np.linalg.norm(edge.mu))
        for cone in agent.cones:
            if cone.key in seen:
                continue
            seen.add(cone.key)
            out[f"{cone.key}.lambda_plus_max"] = float(np.max(cone.lam[:, 0]))
            out[f"{cone.key}.lambda_minus_max"] = float(np.max(cone.lam[:, 1]))
        for clr in agent.clearances:
            if clr.key in seen:
                continue
            seen.add(clr.key)
            out[f"{clr.key}.lambda_max"] = float(np.max(clr.lam))
    return out


class DistributedDockingController:
    """The distributed docking MPC of spec 05 with agents driven in one process.

    Parameters
    ----------
    scenario : DockingScenario
    transport : Transport, optional
        Message exchange (in-process broadcast by default).
    time_budget : float, optional
        Real-time guard, s per sample (default ``scenario.controller.time_budget``; None: off). Before each
        round after the first, the coordinator's own clock decides: a round whose successor would not fit
        (time used so far plus twice the slowest round so far beyond the budget) is announced to the agents
        as the final one (``solve_round(final=True)``) and the negotiation stops after it; the agents apply
        its plan. A solver's own time limit is checked only between its iterations and overruns (spec
        08), so the guard does not rely on one. The agents' multiplier copies stay identical because every
        agent runs the same rounds. The negotiation also ends after the round that follows an update in which
        every agent met the early-stop test (``controller.stop_gap``, decision 027).

    Attributes
    ----------
    truncated_samples : int
        Samples in which the guard stopped the negotiation early (not counting the early stop at convergence).
    """

    label = "distributed"

    def __init__(
        self,
        scenario: DockingScenario,
        transport: Transport | None = None,
        *,
        time_budget: float | None = None,
    ) -> None:
        self.scenario = scenario
        self.rounds = scenario.controller.rounds
        self.time_budget = scenario.controller.time_budget if time_budget is None else time_budget
        self.agents = {v.name: DockingAgent(scenario, v.name) for v in scenario.vehicles}
        self.transport: Transport = transport or InProcessTransport(scenario.graph)
        self._columns = list(multiplier_summary(self.agents))
        self.truncated_samples = 0
        policy = getattr(self.transport, "stale_policy", None)
        rebuild = bool(getattr(self.transport, "consensus_from_pose", False))
        for agent in self.agents.values():
            if policy is not None:
                agent.stale_gain = policy.gain
            agent.consensus_from_pose = rebuild

    def multiplier_columns(self) -> list[str]:
        """Names of the multiplier summary entries."""
        return list(self._columns)

    def captured(self, pairs: set[tuple[str, str]]) -> None:
        """Hear which pairs have been captured (one bit per pair): a target's sequence opens its next level."""
        sc = self.scenario
        if sc.sequence != "tree":
            return
        done = {i for i, pair in enumerate(sc.target) if pair.between in pairs}
        active = active_pairs(pair_levels(sc), done)
        for agent in self.agents.values():
            agent.set_active_edges(active)

    def compute(self, sample: int, states: Mapping[str, np.ndarray]) -> ControlOutput:
        """Run the L negotiation rounds of one sample and return the first inputs (spec 05, "Algorithm")."""
        t_start = time.perf_counter()
        t_solve = t_exchange = t_update = 0.0
        slowest = 0.0
        bits: list[int] = []
        by_sender = dict.fromkeys(self.agents, 0)
        for name, agent in self.agents.items():
            agent.begin_sample(states[name], sample)
        budget = self.time_budget
        converged = False
        for r in range(self.rounds):
            t0 = time.perf_counter()
            used = t0 - t_start
            if r > 0 and budget is not None and used + slowest > budget:
                break
            last = r == self.rounds - 1 or (r > 0 and budget is not None and used + 2.0 * slowest > budget)
            converged = r > 0 and all(agent.negotiation_converged for agent in self.agents.values())
            last = last or converged
            outgoing = {name: agent.solve_round(final=last) for name, agent in self.agents.items()}
            t1 = time.perf_counter()
            inbox = self.transport.exchange(outgoing)
            bits.append(self.transport.bits_last_round)
            for name, b in getattr(self.transport, "bits_by_sender_last_round", {}).items():
                by_sender[name] += b
            t2 = time.perf_counter()
            for name, agent in self.agents.items():
                agent.receive(inbox[name])
            t3 = time.perf_counter()
            t_solve += t1 - t0
            t_exchange += t2 - t1
            t_update += t3 - t2
            slowest = max(slowest, t3 - t0)
            if last:
                break
        if len(bits) < self.rounds and not converged:
            self.truncated_samples += 1
        steps: dict[str, AgentStep] = {name: agent.end_sample() for name, agent in self.agents.items()}
        return ControlOutput(
            inputs={n: s.u for n, s in steps.items()},
            fallbacks={n: s.fallback for n, s in steps.items()},
            plans={n: s.X for n, s in steps.items()},
            consensus={n: s.theta for n, s in steps.items()},
            solve_times={n: s.solve_times for n, s in steps.items()},
            failed_solves={n: int(np.sum(~s.successes)) for n, s in steps.items()},
            bits_per_round=np.asarray(bits, dtype=int),
            time_solve=t_solve,
            time_exchange=t_exchange,
            time_update=t_update,
            multipliers=multiplier_summary(self.agents),
            compute_times={n: s.compute_time for n, s in steps.items()},
            compute_cpu_times={n: s.compute_cpu_time for n, s in steps.items()},
            rounds_run=len(bits),
            failure_statuses={n: s.failure_statuses for n, s in steps.items()},
            rejected_messages={n: s.rejected_messages for n, s in steps.items()},
            bits_by_sender=by_sender,
        )
