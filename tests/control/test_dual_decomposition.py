"""Dual decomposition: a three-vehicle toy problem solved centrally and distributed must agree (spec 05)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from murkit.control.dual_decomposition import consensus_coefficients, solve_consensus_dual
from murkit.control.graph import Graph

STATE_TOL = 1e-6
"""Agreement of the distributed and central optima, m: the sub-gradient iteration runs until every edge
residual is below 1e-9, far inside this."""

CONSTRAINED_TOL = 1e-4
"""Same with a local inequality: each IPOPT solve is accurate to about 1e-8 and the iteration stops at

1e-7.
"""

GRAPH = Graph(vertices=("v1", "v2", "v3"), edges=(("v1", "v2"), ("v2", "v3")))
TARGETS = {"v1": np.array([0.0, 0.0]), "v2": np.array([4.0, 1.0]), "v3": np.array([1.0, 5.0])}
WEIGHTS = {
    "v1": np.array([[2.0, 0.3], [0.3, 1.0]]),
    "v2": np.array([[1.0, 0.0], [0.0, 3.0]]),
    "v3": np.array([[1.5, -0.2], [-0.2, 0.8]]),
}


def _central_quadratic() -> np.ndarray:
    """min Σ ½ (y - a_i)ᵀ Q_i (y - a_i): y* = (Σ Q_i)⁻¹ Σ Q_i a_i, in closed form."""
    S = sum(WEIGHTS.values())
    return np.linalg.solve(S, sum(WEIGHTS[v] @ TARGETS[v] for v in GRAPH.vertices))


def test_three_vehicle_rendezvous_central_equals_distributed() -> None:
    """Each vehicle minimises ½(y_i - a_i)ᵀQ_i(y_i - a_i) + cᵀy_i (closed form a_i - Q_i⁻¹c); the consensus
    reached by the sub-gradient updates equals the central closed-form optimum."""
    minimisers = {v: (lambda c, v=v: TARGETS[v] - np.linalg.solve(WEIGHTS[v], c)) for v in GRAPH.vertices}
    res = solve_consensus_dual(GRAPH, minimisers, 2, gamma=0.4, max_iterations=5000, tol=1e-9)
    y_star = _central_quadratic()
    assert res.converged
    for v in GRAPH.vertices:
        np.testing.assert_allclose(res.y[v], y_star, atol=STATE_TOL)
    # KKT: at the optimum the multipliers balance the local gradients, Q_i (y* - a_i) + c_i = 0
    coeffs = consensus_coefficients(GRAPH, res.mu)
    for v in GRAPH.vertices:
        np.testing.assert_allclose(WEIGHTS[v] @ (y_star - TARGETS[v]) + coeffs[v], 0.0, atol=1e-6)


def _ipopt_minimiser(v: str, lower_n: float | None):
    y, c = ca.SX.sym("y", 2), ca.SX.sym("c", 2)
    e = y - ca.DM(TARGETS[v])
    f = 0.5 * ca.bilin(ca.DM(WEIGHTS[v]), e, e) + ca.dot(c, y)
    solver = ca.nlpsol(
        f"dd_{v}",
        "ipopt",
        {"x": y, "p": c, "f": f},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}},
    )
    lbx = [-np.inf if lower_n is None else lower_n, -np.inf]

    def minimise(coeff: np.ndarray) -> np.ndarray:
        return np.asarray(solver(x0=TARGETS[v], p=coeff, lbx=lbx)["x"]).ravel()

    return minimise


def test_with_a_local_constraint_matches_a_central_nlp() -> None:
    """Vehicle v3 may not go below North = 2.5 (a purely local constraint). The distributed result equals one
    IPOPT solve of the joint problem with the constraint on the shared variable."""
    limit = 2.5
    minimisers = {v: _ipopt_minimiser(v, limit if v == "v3" else None) for v in GRAPH.vertices}
    res = solve_consensus_dual(GRAPH, minimisers, 2, gamma=0.4, max_iterations=3000, tol=1e-7)
    y = ca.SX.sym("y", 2)
    f = sum(
        0.5 * ca.bilin(ca.DM(WEIGHTS[v]), y - ca.DM(TARGETS[v]), y - ca.DM(TARGETS[v]))
        for v in GRAPH.vertices
    )
    central = ca.nlpsol(
        "central",
        "ipopt",
        {"x": y, "f": f},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}},
    )
    y_c = np.asarray(central(x0=[0, 0], lbx=[limit, -np.inf])["x"]).ravel()
    assert (
        abs(y_c[0] - limit) < 1e-6 and abs(_central_quadratic()[0] - limit) > 0.1
    )  # the constraint is active
    assert res.converged
    for v in GRAPH.vertices:
        np.testing.assert_allclose(res.y[v], y_c, atol=CONSTRAINED_TOL)


def test_nesterov_updates_reach_the_same_optimum_in_fewer_rounds() -> None:
    """Accelerated multiplier updates (spec 05 names them as the remedy for the sub-linear sub-gradient method):
    the same step γ taken from Nesterov's extrapolated point converges to the same central closed-form optimum,
    in at most half the rounds the plain sub-gradient needs for the same tolerance on this toy problem (its
    dual is a strongly concave quadratic, where the accelerated rate is about 1 - sqrt(γ m) against 1 - γ m)."""
    minimisers = {v: (lambda c, v=v: TARGETS[v] - np.linalg.solve(WEIGHTS[v], c)) for v in GRAPH.vertices}
    plain = solve_consensus_dual(GRAPH, minimisers, 2, gamma=0.1, max_iterations=5000, tol=1e-9)
    fast = solve_consensus_dual(
        GRAPH, minimisers, 2, gamma=0.1, max_iterations=5000, tol=1e-9, method="nesterov"
    )
    y_star = _central_quadratic()
    assert plain.converged and fast.converged
    for v in GRAPH.vertices:
        np.testing.assert_allclose(fast.y[v], y_star, atol=STATE_TOL)
    assert fast.iterations <= plain.iterations // 2, (fast.iterations, plain.iterations)
