"""A neighbour's consensus pose rebuilt from its predicted pose and the receiver's multipliers (issue 18, item 2).

In the local problem of spec 05 a consensus pose θ_k enters only through ``(q_k - θ_k)ᵀP(q_k - θ_k) + c_kᵀθ_k``
(``q_k`` the pose of the slot's point, ``c_k`` the slot's multiplier term), so the neighbour's θ is a function
of its pose and of the multipliers it priced it with (:mod:`murkit.docking.local_solvers`, closed form):

``θ_k = q_k - P⁻¹ c_k / 2``, with ``c = +µ`` at the tail of the edge and ``c = -µ`` at its head.

Over a slow link a neighbour's message is about a second old. Its predicted pose, shifted to the present, is
good to centimetres (the plan is a prediction of the vehicle's motion), but the ``P⁻¹ c / 2`` part carries the
multiplier the neighbour held a second ago. The edge's sub-gradient ``θ_tail - θ_head`` then mixes the
receiver's present multiplier (in its own θ) with an old one (in the neighbour's): the integrator that
should unwind as the vehicles close in sees half of its own damping term a second late, overshoots, and
the two ends' copies of µ, each fed a different mix, settle apart (docs/decisions/018-acoustic-links.md).
:class:`NeighbourConsensus` rebuilds the neighbour's θ from its shifted pose and the receiver's own copy
of µ instead, so the gap on both ends is ``q_tail - q_head - (P_tail⁻¹ + P_head⁻¹) µ / 2`` with each end's
own µ: the damping term is never late, and the difference of the two copies obeys
``ḋ = -γ' (P_tail⁻¹ + P_head⁻¹) d / 2`` at equal pose predictions, i.e. decays instead of persisting.

Exact only where the receiver knows every multiplier on the neighbour's slot, i.e. the edge between them is
the only consensus edge on that slot (the two-vehicle rendezvous, every pair of a target morphology); elsewhere
the message's θ is used as it is.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from murkit.docking.local_solvers import closed_form_applies, closed_form_theta
from murkit.docking.setup import DockingScenario
from murkit.docking.target import ConsensusSlot, consensus_links, consensus_slots


@dataclass(frozen=True, kw_only=True, slots=True)
class NeighbourConsensus:
    """How to rebuild the consensus pose of one end of an edge from its planar states (module docstring).

    Parameters
    ----------
    slot : ConsensusSlot
        The end's slot (its point in the end's body frame, m, and heading offset, rad).
    half_inv_p : (3,) ``1 / (2 P)`` of the end's pose weights.
    sign : float
        ``+1`` when the end is the edge's tail (its term is ``+µ``), ``-1`` at the head.
    """

    slot: ConsensusSlot
    half_inv_p: np.ndarray
    sign: float

    def theta(self, X: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """The end's consensus poses ``q_k - sign P⁻¹ µ_k / 2`` (N+1, 3) from its states X (N+1, 6) and µ (N+1, 3).

        Units: N, E in m, heading in rad (``µ`` in the units of the cost per m or rad).
        """
        return closed_form_theta(X, self.slot, self.sign * np.asarray(mu), self.half_inv_p)


def neighbour_consensus(scenario: DockingScenario, receiver: str) -> dict[int, NeighbourConsensus]:
    """Per consensus edge of ``receiver``: how to rebuild the other end's θ, where that is exact.

    Parameters
    ----------
    scenario : DockingScenario
    receiver : str
        The vehicle whose agent rebuilds its neighbours' consensus poses.

    Returns
    -------
    dict edge index -> NeighbourConsensus
        Only edges whose other end's slot carries no other consensus edge and whose other end has every
        pose weight P positive (the closed form needs P > 0).
    """
    links = consensus_links(scenario)
    per_slot = Counter(
        (end, slot) for lk in links for end, slot in ((lk.tail, lk.tail_slot), (lk.head, lk.head_slot))
    )
    out: dict[int, NeighbourConsensus] = {}
    for lk in links:
        if receiver not in (lk.tail, lk.head):
            continue
        other, slot, sign = (
            (lk.head, lk.head_slot, -1.0) if receiver == lk.tail else (lk.tail, lk.tail_slot, 1.0)
        )
        vehicle = scenario.vehicle(other)
        if per_slot[(other, slot)] != 1 or not closed_form_applies(vehicle):
            continue
        out[lk.index] = NeighbourConsensus(
            slot=consensus_slots(scenario, other)[slot],
            half_inv_p=0.5 / np.asarray(vehicle.P, dtype=float),
            sign=sign,
        )
    return out
