"""All the welds of a morphology: their module indices, stacked geometry and the pose projection's solvers.

The per-connection formulas are those of :mod:`murkit.multibody.welds`; this module gathers them over the
connections of a morphology (NumPy over all welds at once, CasADi per weld) and solves the projection step
(spec 02, "Drift") by the spanning-tree elimination or the dense pseudo-inverse.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.multibody.sparse import SparseFallback, TreeElimination, eliminate, tree_elimination
from murkit.multibody.welds import (
    StackedWelds,
    apply_pose_step,
    projection_residual,
    projection_rows,
    residuals,
)

if TYPE_CHECKING:
    from murkit.multibody.morphology import Connection, Morphology


@dataclass(frozen=True, kw_only=True, slots=True)
class Welds:
    """The connections of a morphology with their module indices (state rows), for evaluation over all welds.

    Attributes
    ----------
    connections : tuple of Connection
    ia, ib : tuple of int
        State rows of modules A and B of each connection.
    stacked : StackedWelds
        The geometry of all connections on a leading axis (for :meth:`ends`).
    """

    connections: tuple[Connection, ...]
    ia: tuple[int, ...]
    ib: tuple[int, ...]
    stacked: StackedWelds

    @classmethod
    def of(cls, morphology: Morphology) -> Welds:
        """The welds of a morphology.

        Parameters
        ----------
        morphology : Morphology
        """
        conns = morphology.connections
        stacked = StackedWelds(
            r_a=np.array([c.r_a for c in conns], dtype=float).reshape(-1, 3),
            r_b=np.array([c.r_b for c in conns], dtype=float).reshape(-1, 3),
            q_rel=np.array([c.q_rel for c in conns], dtype=float).reshape(-1, 4),
            C_ab=np.array([c.C_ab for c in conns], dtype=float).reshape(-1, 3, 3),
        )
        return cls(
            connections=conns,
            ia=tuple(morphology.index(c.a) for c in conns),
            ib=tuple(morphology.index(c.b) for c in conns),
            stacked=stacked,
        )

    def ends(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States of modules A and B of every connection: (..., m, 13) each, from NumPy states (..., n, 13).

        Parameters
        ----------
        X : (..., n, 13) array
        """
        return X[..., list(self.ia), :], X[..., list(self.ib), :]

    def pairs(self, ops: Ops, X: Array) -> list[tuple[Connection, Array, Array]]:
        """``(connection, x_a, x_b)`` per weld from a state: NumPy (..., n, 13), CasADi a flat (13n,) vector.

        Parameters
        ----------
        ops : backend
        X : morphology state (NumPy: (n, 13) or (..., n, 13); CasADi: (13n, 1))
        """
        if ops is NUMPY:
            return [
                (c, X[..., a, :], X[..., b, :])
                for c, a, b in zip(self.connections, self.ia, self.ib, strict=True)
            ]
        return [
            (c, X[13 * a : 13 * a + 13], X[13 * b : 13 * b + 13])
            for c, a, b in zip(self.connections, self.ia, self.ib, strict=True)
        ]

    def residuals(self, X: np.ndarray) -> np.ndarray:
        """:func:`residuals` of every weld at NumPy states ``X`` (..., n, 13): (..., m, 4).

        Parameters
        ----------
        X : (..., n, 13) array
        """
        xa, xb = self.ends(X)
        return np.stack(residuals(NUMPY, self.stacked, xa, xb), axis=-1)

    def projection_tree(self, forest: Any, M: Sequence[np.ndarray]) -> TreeElimination | None:
        """The spanning-tree elimination of the :func:`projection_rows` (None where the dense solve applies).

        Parameters
        ----------
        forest : SpanningForest
            Spanning forest of the connection graph.
        M : sequence of (6, 6) arrays
            Mass matrices of the modules (the projection is mass-weighted).
        """
        try:
            return tree_elimination(forest, M, [projection_rows(c) for c in self.connections])
        except SparseFallback:
            return None


def project_poses(
    ops: Ops,
    welds: Welds,
    x_blocks: Sequence[Array],
    solve: Callable[[list[Array]], list[Array]],
) -> list[tuple[Array, Array]]:
    """One Newton step of the mass-weighted minimal pose correction onto the welds (spec 02, "Drift").

    ``delta = -M^-1 J^T (J M^-1 J^T)^+ r`` with the constant :func:`projection_rows` ``J`` and the residuals
    ``r`` of :func:`projection_residual`; ``solve`` maps the per-connection right-hand sides ``-r`` to the
    per-module steps ``delta`` (the spanning-tree elimination, or a dense solve).

    Parameters
    ----------
    ops : backend
    welds : Welds
    x_blocks : sequence of (13,) module states, in state order
    solve : callable
        ``solve(b) -> delta``: a list of (6,) right-hand sides per connection to a list of (6,) steps per module.

    Returns
    -------
    list of ``(p, q)`` per module after the step
    """
    b = [
        -projection_residual(ops, c, x_blocks[a], x_blocks[bb])
        for c, a, bb in zip(welds.connections, welds.ia, welds.ib, strict=True)
    ]
    delta = solve(b)
    return [apply_pose_step(ops, x, d) for x, d in zip(x_blocks, delta, strict=True)]


def tree_solver(tree: TreeElimination, n: int, mat: Any = None) -> Callable[[list[Array]], list[Array]]:
    """``solve`` of :func:`project_poses` by the spanning-tree elimination (``x = 0``, ``b = -r``).

    Parameters
    ----------
    tree : TreeElimination
        Of the :func:`projection_rows` (:meth:`Welds.projection_tree`).
    n : int
        Number of modules.
    mat : callable or None
        Constant-block constructor for CasADi graphs (``None``: NumPy).
    """
    if mat is None:
        zeros: list[Any] = [np.zeros(6)] * n
        return lambda b: eliminate(tree, zeros, b)
    import casadi as ca

    zs = [ca.SX.zeros(6)] * n
    return lambda b: eliminate(tree, zs, b, mat=mat)


def dense_solver(welds: Welds, M_inv: np.ndarray) -> Callable[[list[Array]], list[Array]]:
    """``solve`` of :func:`project_poses` by the dense pseudo-inverse (loops the tree cannot take; NumPy).

    Parameters
    ----------
    welds : Welds
    M_inv : (6n, 6n) array
        Inverse mass matrix of the morphology.
    """
    n = M_inv.shape[0] // 6
    J = np.zeros((6 * len(welds.connections), 6 * n))
    for k, (c, a, b) in enumerate(zip(welds.connections, welds.ia, welds.ib, strict=True)):
        rows_a, rows_b = projection_rows(c)
        J[6 * k : 6 * k + 6, 6 * a : 6 * a + 6] = rows_a
        J[6 * k : 6 * k + 6, 6 * b : 6 * b + 6] = rows_b
    MinvJt = M_inv @ J.T
    gain = MinvJt @ np.linalg.pinv(J @ MinvJt, rcond=1e-10, hermitian=True)

    def solve(b: list[Array]) -> list[Array]:
        delta = gain @ np.concatenate(b)
        return [delta[6 * i : 6 * i + 6] for i in range(n)]

    return solve
