"""One vehicle's docking agent as its own OS process, talking over Zenoh (issue 8, items 1-3).

Started by :class:`murkit.docking.agents.coordinator.ProcessDockingController` as
``python -m murkit.docking.agents.agent_process`` with a pickled :class:`AgentConfig` on its standard input (which
carries the run's secret: every message is sealed and opened with it, :mod:`murkit.docking.agents.auth`).
It builds its :class:`~murkit.docking.dmpc.DockingAgent`, joins the Zenoh network, waits until its
publishers reach their subscribers (neighbours and coordinator), announces itself, then serves samples:

for every measured state ``(k, x)`` from the coordinator: ``begin_sample``; for r = 0 … L-1: solve, send the
message to every neighbour, wait (wall clock, at most ``round_timeout_s``) for the neighbours' messages of
round (k, r), pass what arrived through the link emulators (:mod:`murkit.docking.agents.link_faults`), take the
messages delivered by the round's simulated deadline and update the multipliers; then ``end_sample`` and
report the input to the coordinator.

Defined behaviour under faults (issue 8): a neighbour whose message of the round is missing is represented by
its latest delivered message, shifted by the samples since it was sent ("use the neighbour's last
trajectory, shifted"); a neighbour that has delivered nothing for ``link_timeout_s`` of simulated time is
*lost*: it no longer enters the multiplier updates and the vehicle holds the pose it had at that moment
(:mod:`murkit.docking.agents.hold`) until the neighbour is heard again; the loss is reported. A neighbour that
misses a round's wall-clock timeout is not waited for again until it sends something, so a dead neighbour
costs one timeout, not one per round.
"""

from __future__ import annotations

import heapq
import math
import os
import pickle
import queue
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import numpy as np

from murkit.docking.agents import wire
from murkit.docking.agents.auth import REASON_BOUNDS, REASON_SCHEMA, MessageAuth, Refused
from murkit.docking.agents.hold import hold_input
from murkit.docking.agents.link_faults import LinkEmulator, RoundClock, corrupt_payload
from murkit.docking.agents.network import NetworkSpec
from murkit.docking.agents.processes import set_parent_death_signal
from murkit.docking.agents.zenoh_transport import ZenohNode, ZenohSettings
from murkit.docking.dmpc import AgentMessage, DockingAgent
from murkit.docking.setup import DockingScenario
from murkit.docking.transport import multiplier_summary


@dataclass(frozen=True, kw_only=True, slots=True)
class AgentConfig:
    """Everything an agent process needs (pickled onto its standard input).

    Parameters
    ----------
    name : str
        The vehicle this agent controls.
    scenario : DockingScenario
    network : NetworkSpec
    zenoh : ZenohSettings
        How this process joins the Zenoh network.
    prefix : str
        Key prefix of the run.
    parent_pid : int
        The coordinator's pid (the agent exits when its parent changes).
    idle_timeout_s : float
        Wall-clock time without any message from the coordinator after which the agent gives up, s.
    secret : bytes
        The run's secret (HMAC key of every message); it reaches the process only through this pipe.
    """

    name: str
    scenario: DockingScenario
    network: NetworkSpec
    zenoh: ZenohSettings
    prefix: str
    parent_pid: int
    idle_timeout_s: float
    secret: bytes = field(repr=False)


class Shutdown(Exception):
    """Raised in the agent's main thread to stop it (signal, stop message, lost parent)."""


def shift_message(msg: AgentMessage, n: int) -> AgentMessage:
    """The message's trajectories shifted ``n`` stages forward, the last stage repeated (``n >= 0``)."""
    if n <= 0:
        return msg
    X, theta = np.asarray(msg.X), np.asarray(msg.theta)
    m = min(n, X.shape[0] - 1)
    Xs = np.concatenate([X[m:], np.repeat(X[-1:], m, axis=0)], axis=0)
    Ts = np.concatenate([theta[m:], np.repeat(theta[-1:], m, axis=0)], axis=0)
    return AgentMessage(
        sender=msg.sender, sample=msg.sample, round=msg.round, X=Xs, theta=Ts, success=msg.success
    )


@dataclass(kw_only=True, slots=True)
class _Neighbour:
    """What an agent knows about one neighbour."""

    name: str
    emulator: LinkEmulator
    raw: list[bytes] = field(default_factory=list)
    raw_upto: tuple[int, int] = (-1, -1)
    pending: list[tuple[float, int, int, int, AgentMessage]] = field(default_factory=list)
    latest: AgentMessage | None = None
    last_heard: float = 0.0
    lost: bool = False
    unresponsive: bool = False
    counts: dict[str, int] = field(
        default_factory=lambda: {
            "received": 0,
            "received_bits": 0,
            "delivered": 0,
            "delivered_bits": 0,
            "lost_in_link": 0,
            "dropped_in_link": 0,
            "used_fresh": 0,
            "used_stale": 0,
            "absent": 0,
            "superseded": 0,
            "round_timeouts": 0,
            "rejected": 0,
        }
    )


class AgentRuntime:
    """The agent's loop (module docstring). ``node`` is opened by :meth:`run`.

    Parameters
    ----------
    cfg : AgentConfig
    """

    def __init__(self, cfg: AgentConfig) -> None:
        self.cfg = cfg
        self.name = cfg.name
        sc = cfg.scenario
        self.vehicle = sc.vehicle(cfg.name)
        self.agent = DockingAgent(sc, cfg.name)
        self.rounds = sc.controller.rounds
        net = cfg.network
        self.timing = net.timing
        self.codec = wire.LinkCodec(sc.vehicle_names(), net.precision, net.fields)
        self.clock = RoundClock(dt=sc.controller.dt, round_period=net.timing.round_period_s)
        self.neighbours: dict[str, _Neighbour] = {
            j: _Neighbour(
                name=j, emulator=LinkEmulator(net.links[(j, cfg.name)], self.clock, net.seed, j, cfg.name)
            )
            for j in self.agent.neighbours
        }
        self.faults = net.agents.get(cfg.name)
        self.node: ZenohNode | None = None
        self._cond = threading.Condition()
        self._inbox: queue.Queue[tuple[str, int, np.ndarray | None]] = queue.Queue()
        self._stop = threading.Event()
        self._last_contact = time.monotonic()
        self._hold_pose: np.ndarray | None = None
        self._events: list[dict[str, Any]] = []
        self._last_state = -1

    # -- Zenoh callbacks (Zenoh threads) ----------------------------------------------------------------------
    def _on_link(self, key: str, data: bytes) -> None:
        sender = key.split("/")[-2]
        nb = self.neighbours.get(sender)
        if nb is None:
            return
        with self._cond:
            nb.raw.append(data)
            self._cond.notify_all()

    def _refuse(self, relative_key: str, err: Refused) -> None:
        if self.node is not None:
            self.node.refusals.add(relative_key, err)

    def _on_state(self, key: str, data: bytes) -> None:
        try:
            sample, x = wire.decode_state(data)
        except wire.WireError as err:
            self._refuse(f"state/{self.name}", Refused(REASON_SCHEMA, str(err)))
            return
        if not np.all(np.isfinite(x)) or sample <= self._last_state:
            why = (
                f"sample {sample} after {self._last_state}" if np.all(np.isfinite(x)) else "non-finite state"
            )
            self._refuse(f"state/{self.name}", Refused(REASON_BOUNDS, why))
            return
        self._last_state = sample
        self._last_contact = time.monotonic()
        self._inbox.put(("state", sample, x))

    def _on_control(self, key: str, data: bytes) -> None:
        try:
            kind, seq, payload = wire.decode_control(data)
        except wire.WireError as err:
            self._refuse("control", Refused(REASON_SCHEMA, str(err)))
            return
        if kind not in (wire.CONTROL_START, wire.CONTROL_PING, wire.CONTROL_STOP):
            self._refuse("control", Refused(REASON_SCHEMA, f"unknown control kind {kind}"))
            return
        self._last_contact = time.monotonic()
        if kind == wire.CONTROL_PING and self.node is not None:
            self.node.put(wire.encode_control(wire.CONTROL_PING, seq, payload), "pong", self.name)
        elif kind == wire.CONTROL_STOP:
            self._stop.set()
            self._inbox.put(("stop", -1, None))
            with self._cond:
                self._cond.notify_all()

    # -- lifecycle ---------------------------------------------------------------------------------------------
    def _check_alive(self) -> None:
        if self._stop.is_set():
            raise Shutdown("stop requested")
        if os.getppid() != self.cfg.parent_pid:
            raise Shutdown("the coordinator is gone")
        if time.monotonic() - self._last_contact > self.cfg.idle_timeout_s:
            raise Shutdown("no message from the coordinator within the idle timeout")

    def run(self) -> None:
        """Join the network, announce readiness, serve samples until stopped."""
        me = self.name
        auth = MessageAuth(self.cfg.secret, self.cfg.scenario.vehicle_names(), me)
        self.node = node = ZenohNode(self.cfg.zenoh, self.cfg.prefix, auth, who=f"agent {me}")
        node.subscribe(self._on_control, "control")
        node.subscribe(self._on_state, "state", me)
        node.subscribe(self._on_link, "link", "*", me)
        keys = [("link", me, j) for j in self.neighbours] + [("report", me), ("status", me), ("pong", me)]
        deadline = time.monotonic() + self.timing.startup_timeout_s
        while True:
            unmatched = node.wait_matched(keys, timeout=0.2)
            self._check_alive()
            if not unmatched:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"agent {me}: no subscriber for {', '.join(unmatched)} in time")
        columns = list(multiplier_summary({me: self.agent}))
        node.put(
            wire.encode_json("ready", {"name": me, "pid": os.getpid(), "multiplier_columns": columns}),
            "status",
            me,
        )
        self._last_contact = time.monotonic()
        while True:
            try:
                kind, sample, x = self._inbox.get(timeout=0.2)
            except queue.Empty:
                self._check_alive()
                continue
            if kind == "stop":
                raise Shutdown("stop requested")
            assert x is not None
            self._inject_faults(sample)
            report = self.run_sample(sample, x)
            node.put(wire.encode_json("report", report), "report", me)

    def _inject_faults(self, sample: int) -> None:
        f = self.faults
        if f is None:
            return
        if f.crash_at_sample is not None and sample >= f.crash_at_sample:
            raise RuntimeError(f"injected crash of agent {self.name} at sample {sample} (network file)")
        if f.stuck_at_sample is not None and sample >= f.stuck_at_sample:
            # a hung agent: ignores the stop message and SIGTERM; only SIGKILL (or its parent's death) ends it
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            set_parent_death_signal(signal.SIGKILL)
            sys.stderr.write(f"agent {self.name}: injected hang at sample {sample}\n")
            sys.stderr.flush()
            while os.getppid() == self.cfg.parent_pid:
                time.sleep(0.1)
            os._exit(3)

    def close(self) -> None:
        """Close the Zenoh session."""
        if self.node is not None:
            self.node.close()

    # -- one sample --------------------------------------------------------------------------------------------
    def _drain(self, nb: _Neighbour) -> None:
        """Pass the raw messages received from ``nb`` through its link emulator (lock held)."""
        for data in nb.raw:
            try:
                msg = self.codec.decode(data)
            except wire.WireError as err:
                sys.stderr.write(f"agent {self.name}: dropped a bad message from {nb.name}: {err}\n")
                continue
            bits = 8 * len(data)
            nb.counts["received"] += 1
            nb.counts["received_bits"] += bits
            nb.raw_upto = max(nb.raw_upto, (msg.sample, msg.round))
            nb.unresponsive = False
            d = nb.emulator.admit(msg.sample, msg.round, bits)
            if d.lost:
                nb.counts["dropped_in_link" if d.reason == "queue" else "lost_in_link"] += 1
                continue
            if d.corrupted:
                msg = corrupt_payload(msg, d.corrupt_at)
            problem = self.agent.message_problem(nb.name, msg)
            if problem is not None:  # as if lost: the neighbour's last good message (shifted) stands for it
                nb.counts["rejected"] += 1
                sys.stderr.write(
                    f"agent {self.name}: ignored the message from {nb.name} (sample {msg.sample}, round "
                    f"{msg.round}): {problem}\n"
                )
                continue
            heapq.heappush(nb.pending, (d.arrival, msg.sample, msg.round, bits, msg))
        nb.raw.clear()

    def _wait_round(self, sample: int, rnd: int) -> float:
        """Wait for the neighbours' raw messages of round (k, r); returns the time waited, s.

        Every message that can arrive (in simulated time) by the round's deadline was sent in a round up to
        (k, r), so once these are in, the deliveries of the round do not depend on wall-clock timing: a run
        is reproducible from its seed unless a wall-clock timeout fires.
        """
        t0 = time.perf_counter()
        deadline = time.monotonic() + self.timing.round_timeout_s
        with self._cond:
            while True:
                for nb in self.neighbours.values():
                    self._drain(nb)
                # lost neighbours too: whether their messages restore the link must not depend on wall time
                waiting = [
                    nb
                    for nb in self.neighbours.values()
                    if not nb.unresponsive and nb.raw_upto < (sample, rnd)
                ]
                if not waiting:
                    break
                if self._stop.is_set():
                    raise Shutdown("stop requested")
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    for nb in waiting:
                        nb.unresponsive = True
                        nb.counts["round_timeouts"] += 1
                        sys.stderr.write(
                            f"agent {self.name}: no message from {nb.name} for round {rnd} of sample {sample} "
                            f"within {self.timing.round_timeout_s} s; not waiting for it until it speaks\n"
                        )
                    break
                self._cond.wait(min(remaining, 0.1))
        return time.perf_counter() - t0

    def _deliver(self, sample: int, rnd: int, x: np.ndarray) -> dict[str, AgentMessage]:
        """Messages delivered by the round's simulated deadline; loss detection; the round's inbox."""
        D = self.clock.deadline(sample, rnd)
        inbox: dict[str, AgentMessage] = {}
        for nb in self.neighbours.values():
            fresh_arrival = None
            while nb.pending and self.clock.in_time(nb.pending[0][0], sample, rnd):
                arrival, k, r, bits, msg = heapq.heappop(nb.pending)
                nb.counts["delivered"] += 1
                nb.counts["delivered_bits"] += bits
                if nb.latest is None or (k, r) > (nb.latest.sample, nb.latest.round):
                    nb.latest = msg
                    nb.last_heard = max(nb.last_heard, arrival)
                    fresh_arrival = arrival
                else:
                    nb.counts["superseded"] += 1
            if nb.lost and fresh_arrival is not None:
                nb.lost = False
                self._events.append(
                    {"type": "link_restored", "agent": self.name, "neighbour": nb.name, "sample": sample,
                     "round": rnd, "t": D}
                )  # fmt: skip
            if not nb.lost and D - nb.last_heard > self.timing.link_timeout_s:
                nb.lost = True
                self._events.append(
                    {"type": "link_lost", "agent": self.name, "neighbour": nb.name, "sample": sample,
                     "round": rnd, "t": D, "silent_for": D - nb.last_heard}
                )  # fmt: skip
                sys.stderr.write(
                    f"agent {self.name}: link to {nb.name} lost at sample {sample} (nothing delivered for "
                    f"{D - nb.last_heard:.3f} s > {self.timing.link_timeout_s} s); holding position\n"
                )
            if nb.lost:
                nb.counts["absent"] += 1
                continue
            latest = nb.latest
            if latest is not None and (latest.sample, latest.round) == (sample, rnd):
                inbox[nb.name] = latest
                nb.counts["used_fresh"] += 1
            elif latest is not None:
                inbox[nb.name] = shift_message(latest, sample - latest.sample)
                nb.counts["used_stale"] += 1
            else:
                nb.counts["absent"] += 1
        if any(nb.lost for nb in self.neighbours.values()):
            if self._hold_pose is None:
                self._hold_pose = np.asarray(x[0:3], dtype=float).copy()
        else:
            self._hold_pose = None
        return inbox

    def run_sample(self, sample: int, x: np.ndarray) -> dict[str, Any]:
        """Negotiate sample ``k`` from the measured state ``x`` (6,); returns the report for the coordinator."""
        node = self.node
        assert node is not None
        t_start = time.perf_counter()
        agent = self.agent
        agent.begin_sample(x, sample)
        t_solve = t_wait = t_update = 0.0
        bits_per_round: list[int] = []
        bits_sent = dict.fromkeys(self.neighbours, 0)
        complete = 0
        before = {j: dict(nb.counts) for j, nb in self.neighbours.items()}
        self._events = []
        for rnd in range(self.rounds):
            t0 = time.perf_counter()
            msg = agent.solve_round()
            t1 = time.perf_counter()
            data = self.codec.encode(msg)
            for j in self.neighbours:
                node.put(data, "link", self.name, j)
                bits_sent[j] += 8 * len(data)
            bits_per_round.append(8 * len(data) * len(self.neighbours))
            t_wait += time.perf_counter() - t1 + self._wait_round(sample, rnd)
            inbox = self._deliver(sample, rnd, x)
            if len(inbox) == len(self.neighbours) and all(
                (m.sample, m.round) == (sample, rnd) for m in inbox.values()
            ):
                complete += 1
            t2 = time.perf_counter()
            agent.receive(inbox)
            t_update += time.perf_counter() - t2
            t_solve += t1 - t0
            if agent.sample_finished:  # the cap or the early stop (both ends decide on the same plans)
                break
        step = agent.end_sample()
        u = step.u
        holding = self._hold_pose is not None
        if holding:
            assert self._hold_pose is not None
            u = hold_input(x, self._hold_pose, self.vehicle, self.cfg.network.hold_natural_frequency)
        counts = {j: {c: nb.counts[c] - before[j][c] for c in nb.counts} for j, nb in self.neighbours.items()}
        return {
            "name": self.name,
            "sample": sample,
            "u": [float(v) for v in u],
            "dmpc_u": [float(v) for v in step.u],
            "fallback": step.fallback.value,
            "X": np.asarray(step.X, dtype=float).tolist(),
            "theta": np.asarray(step.theta, dtype=float).tolist(),
            # per round, padded to L after an early stop: not run is NaN time, no failure, 0 iterations
            "solve_times": _padded([float(v) for v in step.solve_times], self.rounds, math.nan),
            "successes": _padded([bool(v) for v in step.successes], self.rounds, True),
            "iterations": _padded([int(v) for v in step.iterations], self.rounds, 0),
            "multipliers": multiplier_summary({self.name: agent}),
            "rounds_complete": complete,
            "holding": holding,
            "lost": sorted(j for j, nb in self.neighbours.items() if nb.lost),
            "events": self._events,
            "bits_sent": bits_sent,
            "bits_per_round": bits_per_round,
            "received": counts,
            "failure_statuses": list(step.failure_statuses),
            "rejected": step.rejected_messages + sum(c["rejected"] for c in counts.values()),
            "refused": node.refusals.counts(),
            "t_solve": t_solve,
            "t_wait": t_wait,
            "t_update": t_update,
            "t_sample": time.perf_counter() - t_start,
        }


def _padded(values: list[Any], n: int, fill: Any) -> list[Any]:
    """``values`` followed by ``fill`` up to ``n`` entries (a report's per-round lists after an early stop)."""
    return values + [fill] * (n - len(values))


def _raise_shutdown(signum: int, frame: FrameType | None) -> None:
    raise Shutdown(f"signal {signal.Signals(signum).name}")


def main() -> int:
    """Entry point of an agent process: read the config from stdin, run, exit 0 when stopped, 1 on error."""
    cfg: AgentConfig = pickle.load(sys.stdin.buffer)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, _raise_shutdown)
    set_parent_death_signal(signal.SIGTERM)
    if os.getppid() != cfg.parent_pid:  # the coordinator died before the death signal was armed
        return 0
    runtime: AgentRuntime | None = None
    try:
        runtime = AgentRuntime(cfg)
        runtime.run()
    except Shutdown as why:
        sys.stderr.write(f"agent {cfg.name}: stopping ({why})\n")
        return 0
    except Exception as err:
        traceback.print_exc()
        if runtime is not None and runtime.node is not None:
            runtime.node.put(
                wire.encode_json("error", {"name": cfg.name, "error": f"{type(err).__name__}: {err}"}),
                "status",
                cfg.name,
            )
            time.sleep(0.1)  # let the message leave before the session closes
        return 1
    finally:
        if runtime is not None:
            runtime.close()
        sys.stderr.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
