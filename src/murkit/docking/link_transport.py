"""In-process docking over modelled links: faults, encodings, event triggers and stale data (issue 18, item 2).

:class:`LinkTransport` is a :class:`~murkit.docking.transport.Transport` for
:class:`~murkit.docking.transport.DistributedDockingController` that puts every broadcast through the network
file's link model on the simulated round clock of :mod:`murkit.docking.agents.link_faults` (latency, jitter,
loss, reordering, bandwidth with its queue, corruption), in one process and reproducibly from the seed, so a
docking run over an acoustic-class link costs what the same run over a perfect link costs.

Each round (k, r): every sender's message is encoded (``message.encoding``) unless the event trigger holds it
back (:mod:`murkit.docking.message_policy`); what is sent is admitted to the emulator of each directed link to
a neighbour; a recipient gets, per neighbour, the newest message delivered before the round's deadline
(a fresh one of (k, r) when the link delivered it in time), shifted forward to sample k
(:func:`~murkit.docking.message_policy.predict_forward`); a neighbour never heard from is absent, and the
recipient leaves the multipliers of its constraints unchanged. With ``message.update_on: new_data`` a
neighbour's message is handed over only in the round it was delivered (the multipliers take one step per piece
of news instead of integrating the same old gap every round, which over a 1 s link winds them up). With
``message.neighbour_consensus: rebuilt`` the receivers step the consensus multipliers on a neighbour's θ
rebuilt from its shifted pose and their own multipliers (:mod:`murkit.docking.neighbour_consensus`), which
is what keeps the step stable every round over a 1 s link (decision 018, amendment). With a perfect link,
the raw float64 encoding and no trigger, every message arrives in the round that sent it: the algorithm of
spec 05 exactly, as :class:`~murkit.docking.transport.InProcessTransport`.
"""

from __future__ import annotations

import heapq
from collections.abc import Mapping
from dataclasses import dataclass, field

from murkit.docking.agents.link_faults import LinkEmulator, RoundClock, corrupt_payload
from murkit.docking.agents.network import NetworkSpec
from murkit.docking.agents.wire import LinkCodec
from murkit.docking.compact import CompactCodec, CompactFormat
from murkit.docking.dmpc import AgentMessage
from murkit.docking.message_policy import MessageOptions, StalePolicy, predict_forward, prediction_change
from murkit.docking.setup import DockingScenario


@dataclass(kw_only=True, slots=True)
class _Sender:
    """What the event trigger remembers of one sender."""

    last: AgentMessage | None = None
    last_time: float = float("-inf")


@dataclass(kw_only=True, slots=True)
class _Direction:
    """One directed link: its emulator, messages in flight and the newest delivered one."""

    emulator: LinkEmulator
    pending: list[tuple[float, int, int, float, bytes]] = field(default_factory=list)
    latest: AgentMessage | None = None
    bits: int = 0
    delivered: int = 0


class LinkTransport:
    """Broadcast over the communication graph through the network file's link model (module docstring).

    Parameters
    ----------
    scenario : DockingScenario
    network : NetworkSpec
        Links, seed, round timing and the ``message`` options.

    Attributes
    ----------
    stale_policy : StalePolicy or None
        The receivers' multiplier steps against the data's age (the controller hands it to its agents).
    repeat_stale : bool
        Hand a neighbour's newest message over in every round (``update_on: every_round``) or only in the
        round it arrived (``new_data``).
    consensus_from_pose : bool
        The receivers rebuild a neighbour's consensus sequence from its pose and their own multipliers
        (``neighbour_consensus: rebuilt``; the controller tells its agents).
    """

    def __init__(self, scenario: DockingScenario, network: NetworkSpec) -> None:
        self.graph = scenario.graph
        self.options: MessageOptions = network.message
        self.stale_policy: StalePolicy | None = self.options.stale
        names = scenario.vehicle_names()
        self.clock = RoundClock(dt=scenario.controller.dt, round_period=network.timing.round_period_s)
        self.codec: LinkCodec | CompactCodec
        if self.options.encoding == "compact":
            fmt = CompactFormat(
                stride=self.options.stride,
                quantum_m=self.options.quantum_m,
                quantum_rad=self.options.quantum_rad,
                dt=scenario.controller.dt,
            )
            self.codec = CompactCodec(names, fmt)
        else:
            self.codec = LinkCodec(names, network.precision, network.fields)
        self.directions = {
            (a, b): _Direction(emulator=LinkEmulator(faults, self.clock, network.seed, a, b))
            for (a, b), faults in network.links.items()
        }
        self.repeat_stale = self.options.update_on == "every_round"
        self.consensus_from_pose = self.options.neighbour_consensus == "rebuilt"
        self._senders = {v: _Sender() for v in names}
        self._bits = 0
        self._bits_by_sender: dict[str, int] = dict.fromkeys(names, 0)

    @property
    def bits_last_round(self) -> int:
        """Bits sent in the last exchange (headers included; one broadcast per sender that transmitted)."""
        return self._bits

    @property
    def bits_by_sender_last_round(self) -> dict[str, int]:
        """Bits each vehicle sent in the last exchange (what each of its directed links carried)."""
        return dict(self._bits_by_sender)

    def _should_send(self, msg: AgentMessage) -> bool:
        """The event trigger (:mod:`murkit.docking.message_policy`)."""
        opt = self.options
        if not opt.triggered:
            return True
        state = self._senders[msg.sender]
        if state.last is None:
            return True
        since = self.clock.send_time(msg.sample, msg.round) - state.last_time
        if since < opt.min_interval_s - 1e-12:
            return False
        if opt.max_interval_s is not None and since >= opt.max_interval_s - 1e-12:
            return True
        return prediction_change(msg, state.last) > opt.send_threshold_m

    def exchange(self, outgoing: Mapping[str, AgentMessage]) -> dict[str, dict[str, AgentMessage]]:
        """Send what the trigger lets through and return, per recipient, the neighbours' newest news."""
        self._bits = 0
        self._bits_by_sender = dict.fromkeys(self._bits_by_sender, 0)
        k = r = 0
        for sender, msg in outgoing.items():
            k, r = msg.sample, msg.round
            if not self._should_send(msg):
                continue
            data = self.codec.encode(msg)
            bits = 8 * len(data)
            self._bits += bits
            self._bits_by_sender[sender] = bits
            self._senders[sender] = _Sender(last=msg, last_time=self.clock.send_time(k, r))
            for recipient in self.graph.neighbours(sender):
                link = self.directions[(sender, recipient)]
                link.bits += bits
                d = link.emulator.admit(k, r, bits)
                if d.lost:
                    continue
                corrupt = d.corrupt_at if d.corrupted else -1.0
                heapq.heappush(link.pending, (d.arrival, k, r, corrupt, data))
        inbox: dict[str, dict[str, AgentMessage]] = {v: {} for v in self.graph.vertices}
        for (sender, recipient), link in self.directions.items():
            before = link.latest
            while link.pending and self.clock.in_time(link.pending[0][0], k, r):
                _, ks, rs, corrupt, data = heapq.heappop(link.pending)
                link.delivered += 1
                if link.latest is None or (ks, rs) > (link.latest.sample, link.latest.round):
                    msg = self.codec.decode(data)
                    link.latest = corrupt_payload(msg, corrupt) if corrupt >= 0.0 else msg
            if link.latest is not None and (self.repeat_stale or link.latest is not before):
                inbox[recipient][sender] = predict_forward(link.latest, k - link.latest.sample)
        return inbox
