"""Consensus by dual decomposition with sub-gradient multiplier updates (spec 05, "Dual decomposition").

The coupled problem ``min Σ_i J_i(y)`` over a shared variable ``y`` is made separable by a local copy ``y_i``
per vertex and one equality per oriented edge ``e = (tail, head)``: ``y_tail - y_head = 0``. Relaxing the
equalities with multipliers ``µ_e`` gives the local Lagrangians

``L_i(y_i) = J_i(y_i) + Σ_{e∈E_i} µ_eᵀ A_{i,e} y_i``, ``A_{i,e} = ±I`` by the edge's orientation,

which every vertex minimises on its own; the multipliers then take a sub-gradient step on the edge's residual,
``µ_e ← µ_e + γ_e (y*_tail - y*_head)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from murkit.control.graph import Graph

LocalMinimiser = Callable[[np.ndarray], np.ndarray]
"""``argmin_{y_i} J_i(y_i) + cᵀ y_i`` for a linear coefficient ``c`` (shape ``(n_y,)``), returning ``y_i``."""


def consensus_coefficients(graph: Graph, mu: np.ndarray) -> dict[str, np.ndarray]:
    """Linear cost coefficient ``c_i = Σ_{e∈E_i} A_{i,e}ᵀ µ_e`` of every vertex's local copy.

    Parameters
    ----------
    graph : Graph
    mu : (n_edges, n_y) multipliers, one row per oriented edge.

    Returns
    -------
    dict vertex -> (n_y,) coefficient.
    """
    mu = np.atleast_2d(np.asarray(mu, dtype=float))
    return {
        v: sum((graph.sign(v, e) * mu[e] for e in graph.edges_of(v)), np.zeros(mu.shape[1]))
        for v in graph.vertices
    }


def edge_residuals(graph: Graph, y: Mapping[str, np.ndarray]) -> np.ndarray:
    """Residual ``g_e = y_tail - y_head`` of every edge constraint, (n_edges, n_y)."""
    return np.array([np.asarray(y[tail]) - np.asarray(y[head]) for tail, head in graph.edges])


def subgradient_step(graph: Graph, mu: np.ndarray, y: Mapping[str, np.ndarray], gamma: float) -> np.ndarray:
    """One sub-gradient step ``µ_e ← µ_e + γ (y_tail - y_head)`` on every edge (spec 05).

    Parameters
    ----------
    graph : Graph
    mu : (n_edges, n_y) current multipliers.
    y : dict vertex -> (n_y,) local minimisers.
    gamma : float
        Step size (> 0).

    Returns
    -------
    (n_edges, n_y) updated multipliers (a new array).
    """
    return np.asarray(mu, dtype=float) + gamma * edge_residuals(graph, y)


@dataclass(frozen=True, kw_only=True, slots=True)
class DualDecompositionResult:
    """Outcome of :func:`solve_consensus_dual`.

    Parameters
    ----------
    y : dict vertex -> (n_y,) final local copies.
    mu : (n_edges, n_y) final multipliers.
    residual_history : (iterations,) largest absolute edge residual after each iteration.
    iterations : int
        Iterations performed.
    converged : bool
        Whether the largest residual fell below the tolerance.
    """

    y: dict[str, np.ndarray]
    mu: np.ndarray
    residual_history: np.ndarray
    iterations: int
    converged: bool


def solve_consensus_dual(
    graph: Graph,
    minimisers: Mapping[str, LocalMinimiser],
    n_y: int,
    *,
    gamma: float,
    max_iterations: int,
    tol: float,
    mu0: np.ndarray | None = None,
) -> DualDecompositionResult:
    """Solve ``min Σ_i J_i(y)`` by dual decomposition with a constant sub-gradient step (spec 05).

    Parameters
    ----------
    graph : Graph
        Connected graph over the vertices in ``minimisers``.
    minimisers : dict vertex -> LocalMinimiser
        Each vertex's ``argmin J_i(y_i) + cᵀ y_i``.
    n_y : int
        Size of the shared variable.
    gamma : float
        Sub-gradient step size (> 0).
    max_iterations : int
        Iteration cap.
    tol : float
        Stop when every edge residual is below this (same unit as ``y``).
    mu0 : (n_edges, n_y), optional
        Starting multipliers (zero by default).

    Returns
    -------
    DualDecompositionResult
    """
    if gamma <= 0.0:
        raise ValueError("gamma must be positive")
    mu = np.zeros((len(graph.edges), n_y)) if mu0 is None else np.array(mu0, dtype=float)
    history: list[float] = []
    y: dict[str, np.ndarray] = {}
    converged = False
    for _ in range(max_iterations):
        coeffs = consensus_coefficients(graph, mu)
        y = {v: np.asarray(minimisers[v](coeffs[v]), dtype=float) for v in graph.vertices}
        residual = float(np.max(np.abs(edge_residuals(graph, y)))) if graph.edges else 0.0
        history.append(residual)
        if residual < tol:
            converged = True
            break
        mu = subgradient_step(graph, mu, y, gamma)
    return DualDecompositionResult(
        y=y, mu=mu, residual_history=np.asarray(history), iterations=len(history), converged=converged
    )
