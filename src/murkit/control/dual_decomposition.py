"""Consensus by dual decomposition with sub-gradient multiplier updates (spec 05, "Dual decomposition").

The coupled problem ``min Σ_i J_i(y)`` over a shared variable ``y`` is made separable by a local copy ``y_i``
per vertex and one equality per oriented edge ``e = (tail, head)``: ``y_tail - y_head = 0``. Relaxing the
equalities with multipliers ``µ_e`` gives the local Lagrangians

``L_i(y_i) = J_i(y_i) + Σ_{e∈E_i} µ_eᵀ A_{i,e} y_i``, ``A_{i,e} = ±I`` by the edge's orientation,

which every vertex minimises on its own; the multipliers then take a sub-gradient step on the edge's residual,
``µ_e ← µ_e + γ_e (y*_tail - y*_head)``.

The sub-gradient method converges sub-linearly (linearly, at rate ``1 - γ m`` for strongly convex quadratics,
slow when the step must be small); spec 05 names accelerated updates as the remedy. ``method="nesterov"``
takes the same step from Nesterov's extrapolated point: the vertices minimise at ``ν_r``, then
``µ_{r+1} = ν_r + γ g(ν_r)`` and ``ν_{r+1} = µ_{r+1} + β_e (µ_{r+1} - µ_r)`` with ``β_e = s_e/(s_e+3)``, ``s_e``
the rounds since edge e's momentum last restarted; it restarts (``s_e = 0``) when the step opposes the
momentum, ``(µ_{r+1} - ν_r)ᵀ(µ_{r+1} - µ_r) < 0`` (the gradient restart of O'Donoghue & Candès, 2015, per
edge so that both ends of an edge decide alike). Accelerated gradient ascent on the concave dual: about
``sqrt(L/m)`` rather than ``L/m`` rounds per digit, without knowing the strong concavity m.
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


def nesterov_weights(
    step: np.ndarray, momentum: np.ndarray, since_restart: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Momentum weights of Nesterov's update with per-block gradient restart (module docstring).

    Parameters
    ----------
    step : (n_blocks, ...) the step just taken, ``µ_{r+1} - ν_r``.
    momentum : (n_blocks, ...) the change of the iterate, ``µ_{r+1} - µ_r``.
    since_restart : (n_blocks,) rounds since each block's momentum restarted.

    Returns
    -------
    beta : (n_blocks,) weights ``s/(s+3)`` after the restart test.
    since_restart : (n_blocks,) the updated counters (incremented; 0 where restarted, then 1).
    """
    n = since_restart.shape[0]
    dot = np.sum(np.reshape(step * momentum, (n, -1)), axis=1)
    s = np.where(dot < 0.0, 0.0, since_restart)
    return s / (s + 3.0), s + 1.0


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
    method: str = "subgradient",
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
    method : ``"subgradient"`` or ``"nesterov"``
        Plain sub-gradient steps, or the same steps from Nesterov's extrapolated point (module docstring).
        The residual reported and tested is the one at the point the vertices minimised at.

    Returns
    -------
    DualDecompositionResult
    """
    if gamma <= 0.0:
        raise ValueError("gamma must be positive")
    if method not in ("subgradient", "nesterov"):
        raise ValueError(f"unknown method {method!r}")
    mu = np.zeros((len(graph.edges), n_y)) if mu0 is None else np.array(mu0, dtype=float)
    point = mu.copy()  # where the vertices minimise (the extrapolated point for Nesterov)
    since_restart = np.zeros(len(graph.edges))
    history: list[float] = []
    y: dict[str, np.ndarray] = {}
    converged = False
    for _ in range(max_iterations):
        coeffs = consensus_coefficients(graph, point)
        y = {v: np.asarray(minimisers[v](coeffs[v]), dtype=float) for v in graph.vertices}
        residual = float(np.max(np.abs(edge_residuals(graph, y)))) if graph.edges else 0.0
        history.append(residual)
        if residual < tol:
            converged = True
            mu = point
            break
        new = subgradient_step(graph, point, y, gamma)
        if method == "nesterov":
            beta, since_restart = nesterov_weights(new - point, new - mu, since_restart)
            point = new + beta[:, None] * (new - mu)
        else:
            point = new
        mu = new
    return DualDecompositionResult(
        y=y, mu=mu, residual_history=np.asarray(history), iterations=len(history), converged=converged
    )
