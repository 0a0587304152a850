"""N vehicles assemble a target morphology (issue 18, "Tests that must exist").

Closed-loop runs of the example scenarios, shortened for the test budget by the fast configuration stated in
FAST (sample time 0.1 s and horizon 15: the same 1.5 s of prediction as the examples' 0.05 s x 30; 3
negotiation rounds instead of 5). What is checked is geometry and the constraints, not the code's numbers:

* every pair's ports meet within the capture tolerances (positions, facings opposite) and every pair is
  welded (the plant moves all four as one rigid group);
* the morphology's shape: the distances between vehicle origins in the formed part are those of the target
  drawn on paper (a chain of 0.46 m vehicles: 0.46 m apart per step; the 2x2 block of 0.4 m squares: 0.4 m
  sides and 0.566 m diagonals), within what the capture tolerances allow;
* no hull overlap at any sample: vehicles that are not a pair keep their gap >= 0 (the clearance is the
  margin); a pair's hulls, whose ports sit on them, overlap at most by what ports within the capture
  tolerances allow: centres ``c = p_port - r f`` give ``|c_a - c_b| >= (r_a + r_b) cos(ε/2) - |p_a - p_b|``
  for facings ε from opposite, so the overlap is at most ``(r_a + r_b)(1 - cos(tol/2)) + position_tol``;
* the cones held within their margin: no bearing beyond the camera's true half-angle;
* docked within 90 s of simulated time (issue 18, "Done when").
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from murkit.docking.clearance import hull_gaps
from murkit.docking.plant import PlanarPlant
from murkit.docking.run import DockingResult, DockingRun
from murkit.docking.setup import DockingScenario
from murkit.scenario.docking import load_docking_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FAST = ("controller.dt=0.1", "controller.horizon=15", "controller.rounds=3", "simulation.samples=900")
"""The fast configuration (module docstring); 900 samples of 0.1 s = the 90 s of the issue's bound."""
DONE_WITHIN_S = 90.0


def _run(name: str, *extra: str) -> tuple[DockingScenario, DockingResult, PlanarPlant]:
    sc = load_docking_scenario(EXAMPLES / name, (*FAST, *extra))
    run = DockingRun(sc)
    while not run.done:
        run.step()
    assert isinstance(run.plant, PlanarPlant)
    return sc, run.result(), run.plant


def _port_pose(sc: DockingScenario, name: str, port: str, x: np.ndarray) -> tuple[np.ndarray, float]:
    p = sc.vehicle(name).port(port)
    c, s = math.cos(x[2]), math.sin(x[2])
    return x[0:2] + np.array(
        [c * p.position[0] - s * p.position[1], s * p.position[0] + c * p.position[1]]
    ), (x[2] + p.facing)


def _check_assembly(sc: DockingScenario, res: DockingResult, plant: PlanarPlant) -> None:
    assert res.docked and res.docking_time is not None and res.docking_time <= DONE_WITHIN_S
    assert set(res.docked_at) == {pair.between for pair in sc.target}
    # every pair welded: one rigid group holding every vehicle
    assert set(plant.group_of(sc.vehicles[0].name)) == set(sc.vehicle_names())
    tol = sc.capture[0]
    final = {v: res.states[v][-1] for v in sc.vehicle_names()}
    for pair in sc.target:
        pa, fa = _port_pose(sc, pair.a, pair.a_port, final[pair.a])
        pb, fb = _port_pose(sc, pair.b, pair.b_port, final[pair.b])
        assert np.hypot(*(pa - pb)) <= tol.position_tol
        opposite = (fa - fb - math.pi + math.pi) % (2 * math.pi) - math.pi
        assert abs(opposite) <= tol.heading_tol
    gaps = hull_gaps(sc, res.states)
    for key, gap in gaps.items():
        a, b = key.split("~")
        if sc.pair_of(a, b) is None:
            assert np.min(gap) >= 0.0, key
        else:
            radii = (sc.vehicle(a).hull_radius or 0.0) + (sc.vehicle(b).hull_radius or 0.0)
            touching = radii * (1 - math.cos(tol.heading_tol / 2)) + tol.position_tol
            assert np.min(gap) >= -touching, key
    assert max(res.cone_violation().values(), default=0.0) == 0.0


def _distance(res: DockingResult, a: str, b: str) -> float:
    return float(np.hypot(*(res.states[a][-1, 0:2] - res.states[b][-1, 0:2])))


def test_three_vehicles_assemble_a_chain_with_distinct_ports() -> None:
    """v1.back-v2.front and v2.back-v3.front: the chain is 2 x 0.46 m long end to end, not one point (the
    single rendezvous point of the source would bring all three origins together)."""
    sc, res, plant = _run("docking-chain3.yaml")
    _check_assembly(sc, res, plant)
    tol = sc.capture[0].position_tol
    assert _distance(res, "v1", "v2") == pytest.approx(0.46, abs=tol)
    assert _distance(res, "v2", "v3") == pytest.approx(0.46, abs=tol)
    assert _distance(res, "v1", "v3") == pytest.approx(0.92, abs=2 * tol)


def test_four_vehicles_assemble_a_line_from_scattered_starts() -> None:
    """The four-line example: a straight line of four 0.46 m vehicles, 1.38 m from first to last origin."""
    sc, res, plant = _run("docking-four-line.yaml")
    _check_assembly(sc, res, plant)
    tol = sc.capture[0].position_tol
    assert _distance(res, "v1", "v4") == pytest.approx(3 * 0.46, abs=3 * tol)


def test_four_vehicles_assemble_a_2x2_block_from_scattered_starts() -> None:
    """The 2x2 example: sides of 0.4 m, diagonals of 0.4 √2 m between vehicles that are not pairs."""
    sc, res, plant = _run("docking-2x2.yaml")
    _check_assembly(sc, res, plant)
    tol = sc.capture[0].position_tol
    for a, b in (("v1", "v2"), ("v3", "v4"), ("v1", "v3"), ("v2", "v4")):
        assert _distance(res, a, b) == pytest.approx(0.4, abs=tol)
    for a, b in (("v1", "v4"), ("v2", "v3")):
        assert _distance(res, a, b) == pytest.approx(0.4 * math.sqrt(2), abs=2 * tol)


def test_tree_sequence_captures_the_chain_pair_by_pair() -> None:
    """``target.sequence: tree`` on the chain, rooted at v1: v2-v3 is negotiated only once v1-v2 is captured
    (until then v3 has no pull and its port stays where it is), so the captures come in that order, a sample
    or more apart, and the chain is still assembled."""
    sc, res, plant = _run("docking-chain3.yaml", "target.sequence=tree")
    _check_assembly(sc, res, plant)
    assert res.docked_at[("v1", "v2")] < res.docked_at[("v2", "v3")]
    k = int(np.argmin(np.abs(res.t - res.docked_at[("v1", "v2")])))
    np.testing.assert_allclose(res.states["v3"][k, 0:3], sc.vehicle("v3").x0[0:3], atol=1e-12)
