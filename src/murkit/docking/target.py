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
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from murkit.docking.setup import DockingScenario, PortPair, PortSpec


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


SEQUENCES = ("simultaneous", "tree")
"""How the pairs of a target are negotiated: all at once, or level by level along a spanning tree."""


def pair_levels(scenario: DockingScenario) -> tuple[int, ...]:
    """Spanning-tree level of every pair of the target, in pair order (``target.sequence: tree``).

    Breadth-first from the tail vehicle of the first pair: a vehicle's depth is its distance in pairs from
    that root, a pair's level the larger depth of its two vehicles (1 for the pairs at the root; a pair that
    closes a cycle takes the level of its deeper end). Pairs of level ℓ are negotiated once every pair of a
    lower level is captured, so a formed part grows outwards from the root one ring at a time.
    """
    if not scenario.target:
        return ()
    root = scenario.target[0].a
    depth = {root: 0}
    frontier = [root]
    while frontier:
        nxt = []
        for v in frontier:
            for pair in scenario.target:
                if v in pair.between:
                    other = pair.b if v == pair.a else pair.a
                    if other not in depth:
                        depth[other] = depth[v] + 1
                        nxt.append(other)
        frontier = nxt
    return tuple(max(depth.get(p.a, 0), depth.get(p.b, 0)) for p in scenario.target)


def active_pairs(levels: tuple[int, ...], captured: set[int]) -> set[int]:
    """Pairs negotiated now: every pair of the lowest level not yet fully captured, and every lower one.

    Parameters
    ----------
    levels : tuple of int
        :func:`pair_levels`.
    captured : set of int
        Indices of the pairs captured so far.
    """
    open_levels = [lv for i, lv in enumerate(levels) if i not in captured]
    if not open_levels:
        return set(range(len(levels)))
    current = min(open_levels)
    return {i for i, lv in enumerate(levels) if lv <= current}


def _mate(
    x_fixed: np.ndarray, port_fixed: PortSpec, x_moving: np.ndarray, port_moving: PortSpec
) -> np.ndarray:
    """Pose ``[N, E, ψ]`` of the moving vehicle with its port on the fixed one's (facings opposite)."""
    psi = float(x_fixed[2]) + port_fixed.facing + math.pi - port_moving.facing
    psi += 2.0 * math.pi * round((float(x_moving[2]) - psi) / (2.0 * math.pi))

    def rot(angle: float, r: np.ndarray) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        return np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]])

    p = x_fixed[0:2] + rot(float(x_fixed[2]), port_fixed.position) - rot(psi, port_moving.position)
    return np.array([p[0], p[1], psi])


def mated_poses(
    scenario: DockingScenario, pair: PortPair, states: Mapping[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """Where each vehicle of a pair would be with the other held and the two ports mated.

    The pose ``[N, E, ψ]`` (m, rad) of ``pair.a`` against ``pair.b`` held, and of ``pair.b`` against ``pair.a``:
    port positions equal, facings opposite, the heading the whole turn nearest the vehicle's present one.
    A latch that closes moves one side onto it (:meth:`murkit.docking.plant.PlanarPlant.weld`).

    Parameters
    ----------
    states : mapping vehicle -> (6,) planar states.
    """
    pa = scenario.vehicle(pair.a).port(pair.a_port)
    pb = scenario.vehicle(pair.b).port(pair.b_port)
    xa, xb = np.asarray(states[pair.a], dtype=float), np.asarray(states[pair.b], dtype=float)
    return {pair.a: _mate(xb, pb, xa, pa), pair.b: _mate(xa, pa, xb, pb)}
