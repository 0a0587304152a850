"""Block-sparse Udwadia–Kalaba solve: spanning-forest elimination of ``K = Phi M^-1 Phi^T`` (spec 02).

Spec 02, "Why Udwadia–Kalaba": with full-row-rank rows the constrained accelerations follow from one solve
with ``K = Phi M^-1 Phi^T``,

    nu_dot_c = nu_dot_u + M^-1 Phi^T lambda,   K lambda = b - Phi nu_dot_u,   f_c = Phi^T lambda,

and for a chain or tree of modules ``K`` is block-sparse: block ``(k, l)`` (one block row per connection) is
non-zero only when connections ``k`` and ``l`` share a module. This module factorises ``K`` as ``L D L^T`` in
blocks, in O(number of connections) for chains and bounded-degree trees, and solves with it.

*Ordering.* Each connected component gets a spanning tree rooted at its lowest-index module; the tree
connection of a module joins it to its parent. Eliminating tree connections deepest child first is a perfect
elimination ordering of the line graph (the later neighbours of a connection all meet at its parent module and
are already coupled), so the factorisation creates no fill-in: chains give block-tridiagonal factors.

*Loops.* A connection that closes a loop (a ring) adds rows that, for a consistent weld geometry, are linear
combinations of the tree rows: ``K`` is then singular and the dense path needs a pseudo-inverse. Here the loop
connections are left out of the factorisation (the tree rows already define the same constraint manifold) and
checked afterwards: :func:`loops_consistent` checks the constant body-form rows once per morphology (the
null space of the tree rows must satisfy the loop rows), :func:`constrained_sparse` checks the loop rows of the
result at every solve. When a check fails, or a pivot block is not positive definite (the rank-deficient
4-row quaternion form), :class:`SparseFallback` is raised and the caller uses the dense pseudo-inverse.

The solve is written with matrix-vector products by constant blocks only, so the same code evaluates
numerically (NumPy vectors) and builds CasADi graphs (``mat=casadi.DM``), as the compiled simulator does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from murkit.errors import SolverError
from murkit.multibody.udwadia_kalaba import ConstrainedAcceleration

#: Relative tolerance of the loop-consistency checks: the loop rows applied to the tree's constrained motion
#: must vanish to this fraction of their scale (round-off of rotation products is ~1e-15; weld geometry from a
#: scenario file may be inconsistent by up to its pose tolerance, 1e-6, which is then handled densely).
LOOP_RTOL = 1e-9

Rows = tuple[np.ndarray, np.ndarray]
"""Constraint rows of one connection: the blocks ``(Phi_a, Phi_b)`` acting on ``nu_dot_a`` and ``nu_dot_b``."""


class SparseFallback(SolverError):
    """The block-sparse path does not apply (inconsistent loop, singular pivot): use the dense solve."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SpanningForest:
    """Spanning forest of a connection graph and the elimination order of its connections.

    Attributes
    ----------
    n_modules : int
    pairs : tuple of (int, int)
        Module indices ``(a, b)`` of every connection, in connection order.
    order : tuple of int
        Tree connections in elimination order (deepest child first).
    loops : tuple of int
        Connections that close loops (not in the forest).
    parent : tuple of int
        Parent module of each module in its tree, ``-1`` for a root.
    parent_connection : tuple of int
        Connection joining each module to its parent, ``-1`` for a root.
    roots : tuple of int
        Root module of each module's component.
    later : tuple of tuple of int
        For each position in ``order``, the later positions whose connections share a module with it.
    """

    n_modules: int
    pairs: tuple[tuple[int, int], ...]
    order: tuple[int, ...]
    loops: tuple[int, ...]
    parent: tuple[int, ...]
    parent_connection: tuple[int, ...]
    roots: tuple[int, ...]
    later: tuple[tuple[int, ...], ...]

    @property
    def is_forest(self) -> bool:
        """Whether the graph has no loops."""
        return not self.loops


def spanning_forest(n_modules: int, pairs: Sequence[tuple[int, int]]) -> SpanningForest:
    """Breadth-first spanning forest (roots: lowest module index of each component) and elimination order.

    Parameters
    ----------
    n_modules : int
    pairs : sequence of (int, int)
        Module indices joined by each connection.
    """
    adjacency: list[list[tuple[int, int]]] = [[] for _ in range(n_modules)]
    for k, (a, b) in enumerate(pairs):
        adjacency[a].append((b, k))
        adjacency[b].append((a, k))
    parent = [-1] * n_modules
    parent_conn = [-1] * n_modules
    depth = [-1] * n_modules
    roots = [-1] * n_modules
    tree: set[int] = set()
    for r in range(n_modules):
        if depth[r] >= 0:
            continue
        depth[r] = 0
        roots[r] = r
        queue = [r]
        while queue:
            nxt = []
            for i in queue:
                for j, k in adjacency[i]:
                    if depth[j] < 0:
                        depth[j] = depth[i] + 1
                        parent[j], parent_conn[j], roots[j] = i, k, r
                        tree.add(k)
                        nxt.append(j)
            queue = nxt
    children = sorted((m for m in range(n_modules) if parent[m] >= 0), key=lambda m: (-depth[m], m))
    order = tuple(parent_conn[m] for m in children)
    pos = {k: p for p, k in enumerate(order)}
    later = []
    for p, k in enumerate(order):
        near = {q for m in pairs[k] for _, c in adjacency[m] if c in pos and (q := pos[c]) > p}
        later.append(tuple(sorted(near)))
    return SpanningForest(
        n_modules=n_modules,
        pairs=tuple((int(a), int(b)) for a, b in pairs),
        order=order,
        loops=tuple(k for k in range(len(pairs)) if k not in tree),
        parent=tuple(parent),
        parent_connection=tuple(parent_conn),
        roots=tuple(roots),
        later=tuple(later),
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class BlockLDL:
    """``K = L D L^T`` in blocks over the tree connections of a :class:`SpanningForest`.

    Attributes
    ----------
    forest : SpanningForest
    L : dict
        ``L[(j, k)]`` (``j > k`` positions in ``forest.order``): the block of the unit lower factor.
    D_inv : tuple of arrays
        Inverse pivot blocks ``D_k^-1``, one per position.
    """

    forest: SpanningForest
    L: dict[tuple[int, int], np.ndarray]
    D_inv: tuple[np.ndarray, ...]


def _coupling(
    forest: SpanningForest, M_inv: Sequence[np.ndarray], rows: Sequence[Rows], k: int, l: int
) -> np.ndarray:
    """Block ``K_kl = sum over shared modules i of Phi_k,i M_i^-1 Phi_l,i^T``."""
    out = np.zeros((rows[k][0].shape[0], rows[l][0].shape[0]))
    for side_k, i in enumerate(forest.pairs[k]):
        for side_l, j in enumerate(forest.pairs[l]):
            if i == j:
                out += rows[k][side_k] @ M_inv[i] @ rows[l][side_l].T
    return out


def factor(forest: SpanningForest, M_inv: Sequence[np.ndarray], rows: Sequence[Rows]) -> BlockLDL:
    """Block ``L D L^T`` factorisation of ``K = Phi M^-1 Phi^T`` over the tree connections (no fill-in).

    Parameters
    ----------
    forest : SpanningForest
    M_inv : sequence of (6, 6) arrays
        Inverse mass matrix of each module.
    rows : sequence of (Phi_a, Phi_b)
        Constraint rows of every connection (``m_k x 6`` each); loop connections are not used.

    Raises
    ------
    SparseFallback
        If a pivot block is not positive definite (rank-deficient rows).
    """
    order = forest.order
    A: dict[tuple[int, int], np.ndarray] = {}
    for p, k in enumerate(order):
        A[p, p] = _coupling(forest, M_inv, rows, k, k)
        for q in forest.later[p]:
            A[q, p] = _coupling(forest, M_inv, rows, order[q], k)
    L: dict[tuple[int, int], np.ndarray] = {}
    D_inv = []
    for p in range(len(order)):
        D = A[p, p]
        try:
            cho = scipy.linalg.cho_factor(D, lower=True, check_finite=False)
        except np.linalg.LinAlgError as err:
            raise SparseFallback("a pivot block of Phi M^-1 Phi^T is not positive definite") from err
        Di = scipy.linalg.cho_solve(cho, np.eye(D.shape[0]), check_finite=False)
        Di = 0.5 * (Di + Di.T)
        if not np.all(np.isfinite(Di)) or np.linalg.cond(D) > 1e12:
            raise SparseFallback("a pivot block of Phi M^-1 Phi^T is singular")
        D_inv.append(Di)
        later = forest.later[p]
        for q in later:
            L[q, p] = A[q, p] @ Di
        for q in later:
            for s in later:
                if s <= q:
                    A[q, s] = A[q, s] - L[q, p] @ D @ L[s, p].T
    return BlockLDL(forest=forest, L=L, D_inv=tuple(D_inv))


def _identity(a: np.ndarray) -> Any:
    return a


def ldl_solve(ldl: BlockLDL, r: Sequence[Any], mat: Callable[[np.ndarray], Any] = _identity) -> list[Any]:
    """Solve ``K x = r`` with the block factors (``r`` and ``x``: one block vector per position of ``order``).

    Parameters
    ----------
    ldl : BlockLDL
    r : sequence of vectors
        Right-hand side blocks, NumPy (m_k,) or CasADi (m_k, 1).
    mat : callable
        Converts a constant NumPy block before it multiplies a vector (``casadi.DM`` for symbolic vectors).
    """
    later = ldl.forest.later
    y = list(r)
    for p in range(len(y)):
        for q in later[p]:
            y[q] = y[q] - mat(ldl.L[q, p]) @ y[p]
    x = [mat(ldl.D_inv[p]) @ y[p] for p in range(len(y))]
    for p in reversed(range(len(x))):
        for q in later[p]:
            x[p] = x[p] - mat(ldl.L[q, p].T) @ x[q]
    return x


def correction(
    ldl: BlockLDL,
    M_inv: Sequence[np.ndarray],
    rows: Sequence[Rows],
    nu_dot_u: Sequence[Any],
    b: Sequence[Any] | None = None,
    mat: Callable[[np.ndarray], Any] = _identity,
) -> tuple[list[Any], list[Any]]:
    """Constrained accelerations and constraint wrenches per module through the block-sparse solve.

    ``lambda = K^-1 (b - Phi nu_dot_u)`` over the tree connections; ``f_c,i = sum_k Phi_k,i^T lambda_k``;
    ``nu_dot_c,i = nu_dot_u,i + M_i^-1 f_c,i`` (spec 02, Cholesky form).

    Parameters
    ----------
    ldl : BlockLDL
    M_inv : sequence of (6, 6) arrays
    rows : sequence of (Phi_a, Phi_b), every connection
    nu_dot_u : sequence of (6,) vectors
        Unconstrained accelerations of each module (NumPy or CasADi).
    b : sequence of vectors or None
        Right-hand side of every connection (None: ``b = 0``, the body form).
    mat : callable
        Constant-block conversion (see :func:`ldl_solve`).

    Returns
    -------
    nu_dot_c, f_c : lists of per-module vectors
        Modules without connections keep ``nu_dot_u`` and get a zero wrench.
    """
    forest = ldl.forest
    r = []
    for k in forest.order:
        a, bb = forest.pairs[k]
        rk = -(mat(rows[k][0]) @ nu_dot_u[a] + mat(rows[k][1]) @ nu_dot_u[bb])
        if b is not None:
            rk = rk + b[k]
        r.append(rk)
    lam = ldl_solve(ldl, r, mat)
    forces: list[Any] = [None] * forest.n_modules
    for p, k in enumerate(forest.order):
        for side, i in enumerate(forest.pairs[k]):
            f = mat(rows[k][side].T) @ lam[p]
            forces[i] = f if forces[i] is None else forces[i] + f
    acc = list(nu_dot_u)
    out_f = []
    for i in range(forest.n_modules):
        fi = forces[i]
        if fi is None:
            out_f.append(0.0 * nu_dot_u[i])
            continue
        acc[i] = nu_dot_u[i] + mat(M_inv[i]) @ fi
        out_f.append(fi)
    return acc, out_f


def _child_parent(forest: SpanningForest, k: int) -> tuple[int, int, int, int]:
    """Child and parent module of tree connection ``k`` and the sides (0 = a, 1 = b) they occupy."""
    a, b = forest.pairs[k]
    if forest.parent_connection[a] == k:
        return a, b, 0, 1
    return b, a, 1, 0


def null_space_transforms(forest: SpanningForest, rows: Sequence[Rows]) -> list[np.ndarray]:
    """Per module ``T_i`` (6 x 6) with ``nu_i = T_i nu_root`` on the null space of the tree rows.

    For a tree connection with parent ``p`` and child ``c``, ``Phi_p nu_p + Phi_c nu_c = 0`` gives
    ``T_c = -Phi_c^-1 Phi_p T_p`` (square, invertible 6 x 6 blocks: the minimal rows of a weld).

    Parameters
    ----------
    forest : SpanningForest
        Spanning forest of the connection graph (:func:`spanning_forest`); ``nu_root`` is the velocity of the
        root of each module's component.
    rows : sequence of (Phi_a, Phi_b)
        Constraint rows of every connection, in connection order: (6, 6) blocks acting on the velocities
        ``[v, w]`` (in {b}) of the connection's modules a and b; the child's block of each tree connection
        must be invertible. Loop connections are not used.

    Returns
    -------
    list of (6, 6) arrays
        ``T_i`` for every module, in module order (the identity for a root).
    """
    T: list[np.ndarray] = [np.eye(6) for _ in range(forest.n_modules)]
    for k in reversed(forest.order):  # parents before children
        c, p, sc, sp = _child_parent(forest, k)
        T[c] = -np.linalg.solve(rows[k][sc], rows[k][sp] @ T[p])
    return T


def loops_consistent(forest: SpanningForest, rows: Sequence[Rows], rtol: float = LOOP_RTOL) -> bool:
    """Whether every loop connection's rows vanish on the motions the tree rows allow.

    ``Phi_l,a T_a + Phi_l,b T_b = 0`` to ``rtol`` for each loop connection ``l`` (see
    :func:`null_space_transforms`). True for a forest.

    Parameters
    ----------
    forest : SpanningForest
        Spanning forest of the connection graph; its ``loops`` are the connections checked.
    rows : sequence of (Phi_a, Phi_b)
        Constraint rows of every connection, in connection order ((6, 6) blocks on the velocities of modules a
        and b; the child's block of each tree connection must be invertible).
    rtol : float
        Relative tolerance: the largest entry of ``Phi_l,a T_a + Phi_l,b T_b`` must not exceed ``rtol`` times
        the sum of the largest entries of its two terms (default :data:`LOOP_RTOL`).

    Returns
    -------
    bool
    """
    if not forest.loops:
        return True
    T = null_space_transforms(forest, rows)
    for k in forest.loops:
        a, b = forest.pairs[k]
        ta, tb = rows[k][0] @ T[a], rows[k][1] @ T[b]
        if np.abs(ta + tb).max() > rtol * (np.abs(ta).max() + np.abs(tb).max()):
            return False
    return True


@dataclass(frozen=True, kw_only=True, slots=True)
class TreeElimination:
    """Spanning-tree elimination of minimal weld rows (square, invertible 6 x 6 blocks per module).

    The tree rows are eliminated exactly: on the constraint manifold ``nu_i = T_i nu_root + g_i``, so the
    Gauss/Udwadia–Kalaba problem ``min (y - x)^T M (y - x)`` subject to ``Phi y = b`` (spec 02) reduces to one
    6 x 6 solve per connected component with ``H = sum_i T_i^T M_i T_i`` (the component's composite mass
    matrix seen from its root). It is the same M-orthogonal projection as the dense
    ``I - M^-1 Phi^T (Phi M^-1 Phi^T)^+ Phi`` (the projector onto a subspace is unique) at O(n) cost, and
    better conditioned than ``Phi M^-1 Phi^T`` (whose condition grows with the chain length).

    Attributes
    ----------
    forest : SpanningForest
    rows : tuple of (Phi_a, Phi_b)
    T : tuple of (6, 6) arrays
        Null-space transforms (:func:`null_space_transforms`).
    B : tuple of (6, 6) arrays
        ``T_i^T M_i``.
    H_inv : dict of root -> (6, 6) array
        Inverse composite mass matrix of each component.
    M : tuple of (6, 6) arrays
    child_solve : dict of connection -> (6, 6) array
        ``Phi_child^-1`` of each tree connection (particular solutions for ``b != 0``).
    singleton : tuple of bool
        Modules without connections (left unchanged by :func:`eliminate`).
    """

    forest: SpanningForest
    rows: tuple[Rows, ...]
    T: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    H_inv: dict[int, np.ndarray]
    M: tuple[np.ndarray, ...]
    child_solve: dict[int, np.ndarray]
    singleton: tuple[bool, ...]


def tree_elimination(
    forest: SpanningForest, M: Sequence[np.ndarray], rows: Sequence[Rows], *, check_loops: bool = True
) -> TreeElimination:
    """Prepare the spanning-tree elimination of a morphology's rows.

    Parameters
    ----------
    forest : SpanningForest
    M : sequence of (6, 6) arrays
        Mass matrix of each module (rigid body plus added mass).
    rows : sequence of (Phi_a, Phi_b)
        Minimal rows (6 x 6 blocks) of every connection.
    check_loops : bool
        Raise :class:`SparseFallback` when a loop connection is inconsistent with the tree
        (:func:`loops_consistent`); constant rows are checked once here.

    Raises
    ------
    SparseFallback
        Non-square blocks (e.g. the 4-row quaternion form), a singular child block or an inconsistent loop.
    """
    if any(r[0].shape != (6, 6) or r[1].shape != (6, 6) for r in rows):
        raise SparseFallback("tree elimination needs 6 minimal rows per connection")
    child_solve = {}
    for k in forest.order:
        _, _, sc, _ = _child_parent(forest, k)
        blk = rows[k][sc]
        if np.linalg.cond(blk) > 1e12:
            raise SparseFallback("a connection's rows are singular in a module's velocities")
        child_solve[k] = np.linalg.inv(blk)
    T = null_space_transforms(forest, rows)
    if check_loops and not loops_consistent(forest, rows):
        raise SparseFallback("a loop of connections is inconsistent with the spanning tree")
    B = tuple(T[i].T @ M[i] for i in range(forest.n_modules))
    H: dict[int, np.ndarray] = {}
    for i in range(forest.n_modules):
        r = forest.roots[i]
        H[r] = H.get(r, np.zeros((6, 6))) + B[i] @ T[i]
    return TreeElimination(
        forest=forest,
        rows=tuple(rows),
        T=tuple(T),
        B=B,
        H_inv={r: np.linalg.inv(h) for r, h in H.items()},
        M=tuple(np.asarray(m) for m in M),
        child_solve=child_solve,
        singleton=tuple(forest.roots.count(forest.roots[i]) == 1 for i in range(forest.n_modules)),
    )


def eliminate(
    te: TreeElimination,
    x: Sequence[Any],
    b: Sequence[Any] | None = None,
    mat: Callable[[np.ndarray], Any] = _identity,
) -> list[Any]:
    """The closest point ``y`` (M-norm) to ``x`` with ``Phi y = b`` on the tree rows, per module.

    With ``x = nu_dot_u`` this is the Udwadia–Kalaba constrained acceleration (spec 02); with ``x = nu`` and
    ``b = 0`` the impulsive velocity projection; with ``x = 0`` and ``b = -c`` the minimal-norm Newton step
    of a position projection. ``y_i = T_i alpha_r + g_i`` with the particular solution ``g`` (``g_root = 0``,
    ``g_c = Phi_c^-1 (b_k - Phi_p g_p)``) and ``alpha_r = H_r^-1 sum_i T_i^T M_i (x_i - g_i)``.

    Parameters
    ----------
    te : TreeElimination
    x : sequence of (6,) vectors, one per module (NumPy or CasADi)
    b : sequence of (6,) vectors, one per connection (connection order), or None for ``b = 0``
    mat : callable
        Constant-block conversion (``casadi.DM`` for symbolic vectors).

    Returns
    -------
    list of (6,) vectors, one per module
    """
    forest = te.forest
    n = forest.n_modules
    g: list[Any] = [None] * n
    if b is not None:
        for k in reversed(forest.order):
            c, p, _, sp = _child_parent(forest, k)
            rhs = b[k] if g[p] is None else b[k] - mat(te.rows[k][sp]) @ g[p]
            g[c] = mat(te.child_solve[k]) @ rhs
    F: dict[int, Any] = {}
    for i in range(n):
        r = forest.roots[i]
        if te.singleton[i]:
            continue
        xi = x[i] if g[i] is None else x[i] - g[i]
        term = mat(te.B[i]) @ xi
        F[r] = term if r not in F else F[r] + term
    alpha = {r: mat(te.H_inv[r]) @ F[r] for r in F}
    out = []
    for i in range(n):
        if te.singleton[i]:
            out.append(x[i])
            continue
        yi = mat(te.T[i]) @ alpha[forest.roots[i]]
        out.append(yi if g[i] is None else yi + g[i])
    return out


def constrained_sparse(
    forest: SpanningForest,
    M: Sequence[np.ndarray],
    rows: Sequence[Rows],
    nu_dot_u: np.ndarray,
    b: np.ndarray | None = None,
    *,
    method: str = "tree",
) -> ConstrainedAcceleration:
    """Udwadia–Kalaba accelerations of a morphology by a sparse solve (NumPy, any connection graph).

    Parameters
    ----------
    forest : SpanningForest
    M : sequence of (6, 6) arrays
        Mass matrix of each module.
    rows : sequence of (Phi_a, Phi_b), every connection (``m x 6`` blocks, the same ``m`` for all)
    nu_dot_u : (6n,) stacked unconstrained accelerations
    b : (m * connections,) stacked right-hand sides (connection order), or None for ``b = 0``
    method : ``"tree"`` (:func:`eliminate`, minimal 6-row welds) or ``"ldl"`` (:func:`factor` of
        ``Phi M^-1 Phi^T``, any full-rank rows)

    Returns
    -------
    ConstrainedAcceleration
        ``nu_dot`` (6n,) and ``f_c = M (nu_dot - nu_dot_u)`` (6n,).

    Raises
    ------
    SparseFallback
        When the loop rows are not satisfied by the tree solution or the rows are rank-deficient; the dense
        pseudo-inverse applies then.
    """
    n = forest.n_modules
    m = rows[0][0].shape[0] if rows else 6
    a_u = [nu_dot_u[6 * i : 6 * i + 6] for i in range(n)]
    b_list = None if b is None else [b[m * k : m * k + m] for k in range(len(rows))]
    if method == "tree":
        acc = eliminate(tree_elimination(forest, M, rows, check_loops=False), a_u, b_list)
    elif method == "ldl":
        M_inv = [np.linalg.inv(Mi) for Mi in M]
        acc, _ = correction(factor(forest, M_inv, rows), M_inv, rows, a_u, b_list)
    else:
        raise ValueError("method must be 'tree' or 'ldl'")
    for k in forest.loops:
        ia, ib = forest.pairs[k]
        pa, pb = rows[k][0] @ acc[ia], rows[k][1] @ acc[ib]
        rhs = np.zeros(m) if b_list is None else b_list[k]
        scale = np.abs(pa).max() + np.abs(pb).max() + np.abs(rhs).max()
        if np.abs(pa + pb - rhs).max() > LOOP_RTOL * scale:
            raise SparseFallback("loop rows are not satisfied by the tree solution (inconsistent loop)")
    nu_dot = np.concatenate(acc)
    f_c = np.concatenate([M[i] @ (acc[i] - a_u[i]) for i in range(n)])
    return ConstrainedAcceleration(nu_dot=nu_dot, f_c=f_c)
