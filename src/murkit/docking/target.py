"""Target morphologies: which poses each consensus edge couples (issue 18, "Target morphologies"; spec 05).

The source's rendezvous gives every vehicle one consensus pose θ_i, the pose of its dock point, and one
equality ``θ_i = θ_j`` per link: every vehicle converges on one point. A target morphology names port pairs
``(a.p, b.q)`` instead; each pair is a consensus edge of its own, on the pose of its two ports:

``q_a = [p_a + R_z(ψ_a) r_p, ψ_a + φ_p]`` and ``q_b = [p_b + R_z(ψ_b) r_q, ψ_b + φ_q + π + 2πk]``

(``r`` a port's position in the body frame, ``φ`` its facing). ``q_a = q_b`` says the positions coincide and
the facings are opposite; the whole turn ``2πk`` is the one that puts the two facings of the initial poses
within ±π of opposite, so the heading error the consensus removes is the short way round. A vehicle holds
one consensus copy per pair it belongs to (its *slots*); the local problem's cost and the multiplier terms
are summed over the slots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from murkit.docking.setup import DockingScenario


@dataclass(frozen=True, kw_only=True, slots=True)
class ConsensusSlot:
    """A point of a vehicle whose pose a consensus edge couples.

    Parameters
    ----------
    point : (2,) position in the body frame, m.
    offset : float
        Added to the vehicle's heading to give the slot's consensus heading, rad.
    """

    point: np.ndarray
    offset: float


@dataclass(frozen=True, kw_only=True, slots=True)
class ConsensusLink:
    """A consensus edge ``θ_tail[tail_slot] = θ_head[head_slot]``.

    Parameters
    ----------
    index : int
        Edge number (link order without a target, pair order with one).
    tail, head : str
    tail_slot, head_slot : int
        Which of each end's slots the edge couples.
    """

    index: int
    tail: str
    head: str
    tail_slot: int
    head_slot: int

    def slot_of(self, vehicle: str) -> int:
        """The slot of ``vehicle`` (one of the two ends) this edge couples."""
        return self.tail_slot if vehicle == self.tail else self.head_slot


def _head_offset(scenario: DockingScenario, a: str, phi_a: float, b: str, phi_b: float) -> float:
    """``φ_b + π + 2πk`` with k putting the initial facings of the pair within ±π of opposite."""
    base = phi_b + math.pi
    psi_a = float(scenario.vehicle(a).x0[2])
    psi_b = float(scenario.vehicle(b).x0[2])
    k = round(((psi_a + phi_a) - (psi_b + base)) / (2.0 * math.pi))
    return base + 2.0 * math.pi * k


def consensus_slots(scenario: DockingScenario, name: str) -> tuple[ConsensusSlot, ...]:
    """The consensus slots of vehicle ``name``: its dock point without a target, its paired ports with one.

    Returns
    -------
    tuple of ConsensusSlot
        Without a target, one slot (the dock point, no offset); with a target, one per pair the vehicle
        belongs to, in pair order.
    """
    vehicle = scenario.vehicle(name)
    if not scenario.target:
        return (ConsensusSlot(point=vehicle.dock_point, offset=0.0),)
    out: list[ConsensusSlot] = []
    for pair in scenario.target:
        port_a = scenario.vehicle(pair.a).port(pair.a_port)
        port_b = scenario.vehicle(pair.b).port(pair.b_port)
        if name == pair.a:
            out.append(ConsensusSlot(point=port_a.position, offset=port_a.facing))
        elif name == pair.b:
            offset = _head_offset(scenario, pair.a, port_a.facing, pair.b, port_b.facing)
            out.append(ConsensusSlot(point=port_b.position, offset=offset))
    return tuple(out)


def consensus_links(scenario: DockingScenario) -> tuple[ConsensusLink, ...]:
    """The consensus edges: every link (slot 0 at both ends) without a target, every pair with one."""
    if not scenario.target:
        return tuple(
            ConsensusLink(index=e, tail=t, head=h, tail_slot=0, head_slot=0)
            for e, (t, h) in enumerate(scenario.graph.edges)
        )
    count: dict[str, int] = {}
    out: list[ConsensusLink] = []
    for e, pair in enumerate(scenario.target):
        ta, tb = count.get(pair.a, 0), count.get(pair.b, 0)
        count[pair.a], count[pair.b] = ta + 1, tb + 1
        out.append(ConsensusLink(index=e, tail=pair.a, head=pair.b, tail_slot=ta, head_slot=tb))
    return tuple(out)
