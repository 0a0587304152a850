"""The final round of the real-time configuration keeps the hard constraints (issue 17, item 4; spec 05).

Reference: the hard local constraints of v1 in Table P7, evaluated geometrically on each applied plan, not
through the solver's constraint functions: the distance to O_A at most d_max = 3 m and the bearing of O_A
from v1's front camera (heading + 0°) within the 25° half-angle, ``atan2`` of the relative position rotated
into the camera frame. The final round stops at the stationarity
:data:`murkit.docking.local_solvers.FINAL_TOL_DU`, its primal tolerance stays 1e-6.
"""

from __future__ import annotations

import math

import numpy as np

from murkit.docking.dmpc import DockingAgent
from murkit.docking.local_solvers import FINAL_TOL_DU
from murkit.scenario.docking import load_docking_scenario

P7 = "examples/docking-p7.yaml"

PRIMAL_TOL = 1e-6
"""m, rad: the SQP method's primal tolerance ``tol_pr``, the same on the final round as on every other."""


def _bearing(x: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Bearing of ``target`` (N, E) from the heading of each planar state row of ``x``, rad, in (-π, π]."""
    rel = target[None, :] - x[:, 0:2]
    ang = np.arctan2(rel[:, 1], rel[:, 0]) - x[:, 2]
    return np.angle(np.exp(1j * ang))


def test_final_round_plans_meet_d_max_and_the_object_cone() -> None:
    """v1 of P7 (R = 0.01) alone, 2.7 m from O_A, pulled away from it by a fixed consensus multiplier towards
    v2's side, 25 samples of the default configuration with one round per sample (so that round is the final,
    converged one and no earlier round has refined the plan), the plan's next state as the next measurement: every applied plan keeps |p_OA - p_k| ≤ d_max and the O_A bearing within
    25° at k = 1 … N, to the primal tolerance, and the limit binds (reached to 1 mm)."""
    assert FINAL_TOL_DU > 1e-3
    sc = load_docking_scenario(
        P7,
        [
            "controller.weights.R=[0.01, 0.01, 0.01]",
            "vehicles.v1.initial.position=[3.4, 3.0]",
            "controller.rounds=1",
        ],
    )
    agent = DockingAgent(sc, "v1")
    o_a = np.asarray(sc.objects["O_A"], dtype=float)
    x = np.array(agent.vehicle.x0, dtype=float)
    agent.edges[0].mu[:] = np.array([200.0, 60.0, 0.0])
    worst_distance, worst_bearing = -math.inf, -math.inf
    for sample in range(25):
        agent.begin_sample(x, sample)
        for _ in range(sc.controller.rounds):
            agent.solve_round()
        step = agent.end_sample()
        assert bool(np.all(step.successes))
        X = step.X[1:]
        worst_distance = max(worst_distance, float(np.max(np.linalg.norm(X[:, 0:2] - o_a, axis=1))))
        worst_bearing = max(worst_bearing, float(np.max(np.abs(_bearing(X, o_a)))))
        x = np.array(step.X[1])
    assert worst_distance <= 3.0 + PRIMAL_TOL
    assert worst_distance > 3.0 - 1e-3
    assert worst_bearing <= math.radians(25.0) + PRIMAL_TOL
