"""The centralised baseline keeps the hull clearance as the distributed controller does (issue 18).

The source's rendezvous (no target: one consensus point for both vehicles) would bring the two origins
together. With circular hulls and a clearance, the centralised problem holds the true constraint
``|p_b - p_a| ≥ r_a + r_b + clearance`` hard on every predicted stage; its prediction model is the plant's
(the same planar model and RK4 step), so the measured distance must never fall below the bound by more than
the solver's tolerance, and the rendezvous must end at the bound (the constraint is what stops it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from clearance_pair import R_HULL, clearance_pair

from murkit.docking.centralised import CentralisedDockingController
from murkit.docking.clearance import hull_gaps
from murkit.docking.results import docking_summary, write_docking_results
from murkit.docking.run import run_docking
from murkit.docking.setup import DockingScenario
from murkit.results import read_csv
from murkit.scenario.docking import load_docking_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

SOLVER_TOL = 1e-6
"""m: IPOPT's constraint tolerance (1e-8 on the squared distance) with margin; the plant is the model."""
AT_BOUND = 0.02
"""m: the cost pulls the origins together, so a converged rendezvous rests on the bound (without the
clearance it would end with both origins on one point, 0.8 m closer)."""


def _scenario(clearance: float) -> DockingScenario:
    return clearance_pair(clearance, "clearance-centralised")


@pytest.mark.parametrize("clearance", [0.2, 0.0])
def test_centralised_rendezvous_stops_at_the_clearance(clearance: float) -> None:
    """Hard clearance: the gap between the hulls never goes below ``clearance`` (up to the solver's
    tolerance) and the final centre distance is ``2 r + clearance``: 0.8 m, or 0.6 m (touching) for 0."""
    sc = _scenario(clearance)
    res = run_docking(sc, controller=CentralisedDockingController(sc))
    gap = hull_gaps(sc, res.states)["a~b"]
    assert np.min(gap) >= clearance - SOLVER_TOL
    final = float(np.hypot(*(res.states["a"][-1, 0:2] - res.states["b"][-1, 0:2])))
    assert abs(final - (2 * R_HULL + clearance)) <= AT_BOUND
    summary = docking_summary(res)
    assert summary["min_clearance"] == pytest.approx(float(np.min(gap)))
    assert summary["fallbacks"] == 0


def test_centralised_baseline_assembles_the_2x2_block_keeping_the_clearance(tmp_path: Path) -> None:
    """examples/docking-2x2.yaml at a 0.1 s sample and a 15-stage horizon (the same 1.5 s of prediction):
    the centralised problem sums the same per-pair port costs (one consensus pose per slot) and holds the
    clearance of the diagonal vehicles hard. Every pair is captured; the diagonals, which are not pairs, never
    come closer than the 0.05 m clearance (less the solver's tolerance: the welded plant is not the model
    after a capture, but the block's diagonal gap is then fixed at 0.166 m); the multipliers file's consensus
    gap of every pair, the difference of the two ports' poses, ends within the capture tolerances."""
    sc = load_docking_scenario(EXAMPLES / "docking-2x2.yaml", ("controller.dt=0.1", "controller.horizon=15"))
    res = run_docking(sc, controller=CentralisedDockingController(sc))
    assert res.docked and set(res.docked_at) == {p.between for p in sc.target}
    gaps = hull_gaps(sc, res.states)
    for a, b in (("v1", "v4"), ("v2", "v3")):
        assert np.min(gaps[f"{a}~{b}"]) >= sc.clearance - SOLVER_TOL
    write_docking_results(res, tmp_path, figures=False)
    table = read_csv(tmp_path / "multipliers.csv")
    tol = sc.capture[0]
    for pair in sc.target:
        gap = table[f"{pair.a}-{pair.b}.consensus_gap"]
        assert gap[-1] <= max(tol.position_tol, tol.heading_tol)
        assert gap[0] > 1.0  # the scattered starts: metres apart
