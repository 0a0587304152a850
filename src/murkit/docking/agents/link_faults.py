"""Per-link fault injection in simulated time: latency, jitter, loss, reordering, bandwidth (issue 8, item 2).

Time model. The plant is stepped by the coordinator, so simulated time does not run while the agents
negotiate; the faults are therefore applied on a *simulated* clock in which every sample k starts at
``k δt`` and its L rounds follow each other at the round period ``T_r`` (δt / L by default: the rounds of a
real-time controller share the sample time). Round r of sample k sends its message at
``s(k, r) = k δt + r T_r`` and closes at the deadline ``D(k, r) = s(k, r) + T_r``: a message is used in the
first round whose deadline it arrives strictly before (one arriving at a deadline itself, e.g. after a latency
of a whole number of rounds, is used in the next round; :data:`TIME_EPS` absorbs the rounding of the clock). With no fault a message arrives at ``s`` and is used in the round
that sent it, which is the in-process algorithm of spec 05 exactly.

Link model (one :class:`LinkEmulator` per directed link, at the receiving end, like an ingress ``netem``):
a message of ``b`` bits waits for the link when a bandwidth cap ``B`` is set (transmission starts at
``max(s, end of the previous transmission)`` and takes ``b / B``; when ``queue_limit`` messages are already
in transmission or waiting it is dropped), then travels ``max(0, latency + jitter · U(-1, 1))`` (plus ``reorder_delay`` with probability
``reorder``, so later messages overtake it), and is lost with probability ``loss``; one that is not lost arrives
corrupted with probability ``corrupt`` (the receiver finds a NaN in it and must treat it as lost). Each message's random
draws come from its own seed ``(seed, link, k, r)``, so a realisation does not depend on the order or
timing in which messages reach the emulator: a faulty run is reproducible from its seed.
"""

from __future__ import annotations

import collections
import zlib
from dataclasses import dataclass

import numpy as np

from murkit.docking.agents.network import LinkFaults
from murkit.docking.dmpc import AgentMessage

TIME_EPS = 1e-9
"""s: a message must arrive this much before a deadline to count (far below any physical delay; it keeps a
latency of a whole number of rounds from landing on either side of a deadline by floating-point rounding)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class RoundClock:
    """The simulated clock of the negotiation rounds (module docstring).

    Parameters
    ----------
    dt : float
        Sample time δt, s.
    round_period : float
        Simulated duration of one round T_r, s.
    """

    dt: float
    round_period: float

    def send_time(self, sample: int, rnd: int) -> float:
        """``s(k, r) = k δt + r T_r``, s."""
        return sample * self.dt + rnd * self.round_period

    def deadline(self, sample: int, rnd: int) -> float:
        """``D(k, r) = k δt + (r + 1) T_r``, s."""
        return sample * self.dt + (rnd + 1) * self.round_period

    def in_time(self, arrival: float, sample: int, rnd: int) -> bool:
        """Whether a message arriving at ``arrival`` (s) is used in round (k, r): ``arrival < D(k, r) - ε``."""
        return arrival < self.deadline(sample, rnd) - TIME_EPS


@dataclass(frozen=True, kw_only=True, slots=True)
class Delivery:
    """What the link does with one message.

    Parameters
    ----------
    sample, round : int
    sent : float
        Simulated send time s(k, r), s.
    arrival : float
        Simulated arrival time, s (meaningless when lost).
    lost : bool
    reason : str
        ``""``, ``"loss"`` (random loss) or ``"queue"`` (dropped by a full queue).
    bits : int
    corrupted : bool
        The message arrives with a corrupted payload (see :func:`corrupt_payload`).
    corrupt_at : float
        Where in the payload the corruption lands, as a fraction in [0, 1) of its length.
    """

    sample: int
    round: int
    sent: float
    arrival: float
    lost: bool
    reason: str
    bits: int
    corrupted: bool = False
    corrupt_at: float = 0.0


def link_id(sender: str, recipient: str) -> int:
    """A stable 32-bit number of a directed link (seeds its fault stream)."""
    return zlib.crc32(f"{sender}->{recipient}".encode())


class LinkEmulator:
    """The faults of one directed link (module docstring).

    Parameters
    ----------
    faults : LinkFaults
    clock : RoundClock
    seed : int
        Seed of the run.
    sender, recipient : str
        The link's ends (they select its random stream).
    """

    def __init__(self, faults: LinkFaults, clock: RoundClock, seed: int, sender: str, recipient: str) -> None:
        self.faults = faults
        self.clock = clock
        self._seed = int(seed)
        self._link = link_id(sender, recipient)
        self._free = -np.inf
        self._queue: collections.deque[float] = collections.deque()
        self.counts = {"messages": 0, "lost": 0, "dropped": 0, "bits": 0, "corrupted": 0}

    def _draws(self, sample: int, rnd: int) -> np.ndarray:
        """Four U(0, 1) numbers of message (k, r): loss, jitter, reorder, corruption."""
        seq = np.random.SeedSequence([self._seed, self._link, int(sample), int(rnd)])
        return np.random.default_rng(seq).random(4)

    def admit(self, sample: int, rnd: int, bits: int) -> Delivery:
        """Put message (k, r) of ``bits`` bits on the link; call in sending order (it queues behind earlier ones).

        Parameters
        ----------
        sample, rnd : int
            Sample and round that sent the message.
        bits : int
            Size on the wire, bit.

        Returns
        -------
        Delivery
        """
        f = self.faults
        s = self.clock.send_time(sample, rnd)
        u = self._draws(sample, rnd)
        self.counts["messages"] += 1
        self.counts["bits"] += int(bits)
        tx_end = s
        if f.bandwidth_bps is not None:
            while self._queue and self._queue[0] <= s:
                self._queue.popleft()
            if f.queue_limit is not None and len(self._queue) >= f.queue_limit:
                self.counts["dropped"] += 1
                return Delivery(
                    sample=sample, round=rnd, sent=s, arrival=np.inf, lost=True, reason="queue", bits=bits
                )
            start = max(s, self._free)
            self._free = start + bits / f.bandwidth_bps
            self._queue.append(self._free)
            tx_end = self._free
        delay = max(0.0, f.latency_s + f.jitter_s * (2.0 * u[1] - 1.0))
        if u[2] < f.reorder:
            delay += f.reorder_delay_s
        lost = bool(u[0] < f.loss)
        if lost:
            self.counts["lost"] += 1
        corrupted = not lost and bool(u[3] < f.corrupt)
        if corrupted:
            self.counts["corrupted"] += 1
        return Delivery(
            sample=sample,
            round=rnd,
            sent=s,
            arrival=tx_end + delay,
            lost=lost,
            reason="loss" if lost else "",
            bits=bits,
            corrupted=corrupted,
            corrupt_at=float(u[3] / f.corrupt) if corrupted else 0.0,
        )


def corrupt_payload(msg: AgentMessage, at: float) -> AgentMessage:
    """The message with one number of its payload (X then theta, row-major) replaced by NaN.

    Parameters
    ----------
    msg : AgentMessage
    at : float
        Position of the corrupted number as a fraction in [0, 1) of the payload length.

    Returns
    -------
    AgentMessage
        A copy; ``msg`` is not changed.
    """
    X, theta = np.array(msg.X, dtype=float), np.array(msg.theta, dtype=float)
    i = min(int(at * (X.size + theta.size)), X.size + theta.size - 1)
    if i < X.size:
        X.reshape(-1)[i] = np.nan
    else:
        theta.reshape(-1)[i - X.size] = np.nan
    return AgentMessage(
        sender=msg.sender, sample=msg.sample, round=msg.round, X=X, theta=theta, success=msg.success
    )
