"""Hull clearance negotiated like the cones (issue 18; murkit.docking.clearance).

Two vehicles under the source's rendezvous (no target: one consensus point) would bring their origins
together; with circular hulls and a clearance the constraint must stop them at ``r_a + r_b + clearance``.
The hulls must never overlap, and the constraint must be what stops them (the final distance is at the
constraint's bound, not far above it).
"""

from __future__ import annotations

import numpy as np
from clearance_pair import R_HULL, clearance_pair

from murkit.docking.clearance import CoupledClearance, hull_gaps
from murkit.docking.run import run_docking
from murkit.docking.setup import DockingScenario

CLEARANCE = 0.2
"""m; the least centre distance is 2 x 0.3 + 0.2 = 0.8 m."""
AT_BOUND = 0.05
"""m: the multipliers hold the distance near the bound only after a finite number of rounds (as the cones'
bearings, spec 05), so the final distance is within this of 0.8 m (without clearance it ends near 0)."""


def _scenario(clearance: float) -> DockingScenario:
    return clearance_pair(clearance, "clearance")


def test_rendezvous_stops_at_the_clearance_and_hulls_never_overlap() -> None:
    sc = _scenario(CLEARANCE)
    res = run_docking(sc)
    gap = hull_gaps(sc, res.states)["a~b"]
    assert np.min(gap) >= 0.0
    final = float(np.hypot(*(res.states["a"][-1, 0:2] - res.states["b"][-1, 0:2])))
    assert abs(final - (2 * R_HULL + CLEARANCE)) <= AT_BOUND


def test_with_zero_clearance_the_rendezvous_stops_with_the_hulls_touching() -> None:
    """Clearance 0: the hulls may touch, the distance ends at 2 r = 0.6 m (the constraint is what stops the
    rendezvous, which alone would end with both origins on the consensus point)."""
    sc = _scenario(0.0)
    res = run_docking(sc)
    final = float(np.hypot(*(res.states["a"][-1, 0:2] - res.states["b"][-1, 0:2])))
    assert abs(final - 2 * R_HULL) <= AT_BOUND


def test_linearised_clearance_implies_the_true_one() -> None:
    """``n̄ᵀ e ≥ d_min`` implies ``|e| ≥ d_min`` for a unit n̄ (Cauchy–Schwarz): for random plans and
    directions, a non-positive residual never comes with a distance below d_min."""
    rng = np.random.default_rng(3)
    N = 40
    for _ in range(50):
        normal = rng.normal(size=(N, 2))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        clr = CoupledClearance(a="a", b="b", d_min=0.8, lam=np.zeros(N), normal=normal)
        Xa, Xb = rng.normal(size=(N + 1, 6)), rng.normal(size=(N + 1, 6))
        ok = clr.residual(Xa, Xb) <= 0.0
        dist = np.hypot(*(Xb[1:, 0:2] - Xa[1:, 0:2]).T)
        assert np.all(dist[ok] >= 0.8 - 1e-12)
