"""Rigidly welded components integrated as one 6-DOF body each: the composite rigid body (issue 17.2, spec 02).

Welds remove every relative degree of freedom, so each connected component of the weld graph moves as one
rigid body. In its *root* module's frame (the lowest-index module of the component, as in
:func:`murkit.multibody.sparse.spanning_forest`), module i sits at the constant pose ``(t_i, q_i)`` (its origin
``t_i`` in the root frame, m; its attitude ``q_i = q_root* (x) q_module``), composed along the spanning tree
from the welds' ``r_A``, ``r_B``, ``q_rel``. Its body velocity follows from the component's by the constant
adjoint

    nu_i = Ad_i nu_c,   Ad_i = [[R_i^T, -R_i^T S(t_i)], [0, R_i^T]],   R_i = R(q_i)

(the body rows of :func:`murkit.multibody.welds.body_rows` composed along the tree). Gauss' principle with the
constraint ``nu_dot = A nu_dot_c`` (``A`` stacks the ``Ad_i``) gives the composite equations

    M_c nu_dot_c = sum_i Ad_i^T M_i nu_dot_u,i,   M_c = sum_i Ad_i^T M_i Ad_i,

the same accelerations as the Udwadia–Kalaba projection of the constant body rows (``P = A M_c^-1 A^T M``, the
M-orthogonal projection onto the allowed accelerations), with each module's forces (thrust, damping, restoring,
current, its own Coriolis terms, all in ``M_i nu_dot_u,i``) evaluated at its own state. The momentum-weighted
velocity ``nu_c = M_c^-1 sum_i Ad_i^T M_i nu_i`` of :func:`component_states` is the impulsive projection of
spec 02 ("Simulator loop", at a connect): it conserves ``sum_i Ad_i^T M_i nu_i`` and returns ``nu_root`` for
velocities that already satisfy the welds.

The functions take the backend ``ops`` first: with NumPy the states are (n, 13) / (n_c, 13) arrays (evaluated
for all modules at once), with CasADi lists of (13, 1) blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_mult, skew
from murkit.multibody.morphology import Connection
from murkit.multibody.sparse import SpanningForest


@dataclass(frozen=True, kw_only=True, slots=True)
class RigidComponents:
    """The rigid components of a morphology and the constant pose of each module in its component.

    Attributes
    ----------
    roots : tuple of int
        Root module (state row) of each component, in component order.
    component : (n,) int array
        Component index of each module.
    t : (n, 3) array
        Origin of each module in its root's frame, m (zero for a root).
    q : (n, 4) array
        Attitude of each module relative to its root, ``q_root* (x) q_module``, scalar first.
    Ad : (n, 6, 6) array
        Adjoints ``nu_i = Ad_i nu_c`` (dimensionless and m).
    G : (n, 6, 6) array
        ``M_c^-1 Ad_i^T M_i`` of each module's component: ``nu_dot_c = sum_i G_i nu_dot_u,i`` and
        ``nu_c = sum_i G_i nu_i``.
    M_c : (n_c, 6, 6) array
        Composite mass matrices ``sum_i Ad_i^T M_i Ad_i`` in the root frames, kg, kg m and kg m^2.
    """

    roots: tuple[int, ...]
    component: np.ndarray
    t: np.ndarray
    q: np.ndarray
    Ad: np.ndarray
    G: np.ndarray
    M_c: np.ndarray

    @property
    def n_components(self) -> int:
        """Number of rigid components (free modules count as one each)."""
        return len(self.roots)

    def members(self, c: int) -> tuple[int, ...]:
        """State rows of the modules of component ``c``.

        Parameters
        ----------
        c : int
            Component index.
        """
        return tuple(int(i) for i in np.flatnonzero(self.component == c))


def adjoint(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``Ad = [[R^T, -R^T S(t)], [0, R^T]]``: body velocity of a frame at pose ``(t, q)`` on a rigid body.

    Parameters
    ----------
    t : (3,) array
        Origin of the frame in the body frame, m.
    q : (4,) array
        Its attitude relative to the body, scalar first.

    Returns
    -------
    (6, 6) array
        Maps the body's ``[v, w]`` to the frame's ``[v, w]`` (each in its own axes).
    """
    Rt = np.asarray(R_from_quat(NUMPY, q)).T
    out = np.zeros((6, 6))
    out[:3, :3], out[3:, 3:] = Rt, Rt
    out[:3, 3:] = -Rt @ np.asarray(skew(NUMPY, t))
    return out


def _local_pose(conn: Connection, parent_is_a: bool) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the child of a weld in its parent's frame when the weld holds (``R_B = R_A C_AB``).

    From ``p_A + R_A r_A = p_B + R_B r_B`` and ``q_B = q_A (x) q_rel``.
    """
    C = np.asarray(conn.C_ab, dtype=float)
    r_a, r_b = np.asarray(conn.r_a, dtype=float), np.asarray(conn.r_b, dtype=float)
    q_rel = np.asarray(conn.q_rel, dtype=float)
    if parent_is_a:
        return r_a - C @ r_b, q_rel
    return r_b - C.T @ r_a, np.asarray(quat_conj(NUMPY, q_rel))


def rigid_components(
    forest: SpanningForest, connections: Sequence[Connection], masses: Sequence[np.ndarray]
) -> RigidComponents:
    """The rigid components of a connection graph, posed along its spanning forest.

    Loop connections are not used: the caller checks that they agree with the tree
    (:func:`murkit.multibody.sparse.loops_consistent`, via :attr:`MorphologySystem.tree
    <murkit.sim.system.MorphologySystem.tree>`).

    Parameters
    ----------
    forest : SpanningForest
        Spanning forest of the connections (its pairs in connection order).
    connections : sequence of Connection
        The welds, in the order of ``forest.pairs``.
    masses : sequence of (6, 6) arrays
        Mass matrix ``M_RB + M_A`` of each module in state order, kg, kg m and kg m^2.

    Returns
    -------
    RigidComponents
    """
    n = forest.n_modules
    roots = tuple(sorted(set(forest.roots)))
    component = np.array([roots.index(r) for r in forest.roots], dtype=int)
    t, q = np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    done = [forest.parent[i] < 0 for i in range(n)]
    pending = [i for i in range(n) if not done[i]]
    while pending:  # parents before children
        for i in [i for i in pending if done[forest.parent[i]]]:
            j, k = forest.parent[i], forest.parent_connection[i]
            t_ji, q_ji = _local_pose(connections[k], forest.pairs[k][0] == j)
            t[i] = t[j] + np.asarray(R_from_quat(NUMPY, q[j])) @ t_ji
            q[i] = np.asarray(quat_mult(NUMPY, q[j], q_ji))
            done[i] = True
        pending = [i for i in pending if not done[i]]
    Ad = np.array([adjoint(t[i], q[i]) for i in range(n)])
    M = np.asarray(masses, dtype=float)
    AtM = np.swapaxes(Ad, 1, 2) @ M
    M_c = np.zeros((len(roots), 6, 6))
    np.add.at(M_c, component, AtM @ Ad)
    M_c = 0.5 * (M_c + np.swapaxes(M_c, 1, 2))
    G = np.linalg.solve(M_c[component], AtM)
    return RigidComponents(roots=roots, component=component, t=t, q=q, Ad=Ad, G=G, M_c=M_c)


def _mv(ops: Ops, A: Array, v: Array) -> Array:
    """``A v`` for (..., r, c) matrices and (..., c) vectors (NumPy) or a CasADi product."""
    if ops is NUMPY:
        return np.einsum("...ij,...j->...i", A, v)
    return A @ v


def _const(ops: Ops, a: np.ndarray) -> Array:
    """A constant of the backend (CasADi: sparse, so structural zeros cost nothing)."""
    if ops is NUMPY:
        return a
    import casadi as ca

    return ca.sparsify(ca.DM(np.asarray(a, dtype=float)))


def _module_state(ops: Ops, z: Array, t: np.ndarray, q: np.ndarray, Ad: np.ndarray) -> Array:
    """The state of a module at the constant pose ``(t, q)`` on a rigid body of state ``z`` (13,)."""
    q_c = z[..., 3:7] if ops is NUMPY else z[3:7]
    R_c = R_from_quat(ops, q_c)
    p = (z[..., 0:3] if ops is NUMPY else z[0:3]) + _mv(ops, R_c, _const(ops, t))
    q_m = quat_mult(ops, q_c, _const(ops, q))
    nu = _mv(ops, _const(ops, Ad), z[..., 7:13] if ops is NUMPY else z[7:13])
    if ops is NUMPY:
        return np.concatenate([p, q_m, nu], axis=-1)
    return ops.vec([p, q_m, nu])


def module_states(ops: Ops, comps: RigidComponents, Z: Array) -> Array:
    """Module states from component states: ``p_i = p_c + R_c t_i``, ``q_i = q_c (x) q_i``, ``nu_i = Ad_i nu_c``.

    Parameters
    ----------
    ops : backend
    comps : RigidComponents
    Z : component states
        NumPy: (n_c, 13) array; CasADi: a sequence of (13, 1) blocks. Each is the root module's pose
        ``[p_n (m), q (scalar first, body->NED)]`` and the component's velocity ``nu_c`` in the root frame
        (m/s, rad/s).

    Returns
    -------
    NumPy (n, 13) array, CasADi list of n (13, 1) blocks
        Module states ``[p_n, q, v_b, w_b]`` in state order.
    """
    if ops is NUMPY:
        return _module_state(ops, np.asarray(Z)[comps.component], comps.t, comps.q, comps.Ad)
    return [
        _module_state(ops, Z[int(c)], comps.t[i], comps.q[i], comps.Ad[i])
        for i, c in enumerate(comps.component)
    ]


def component_velocities(ops: Ops, comps: RigidComponents, nu: Array) -> Array:
    """``sum_i G_i nu_i`` per component: the momentum-consistent velocity, or the acceleration from ``nu_dot_u``.

    Applied to module velocities it gives the velocity that conserves ``sum_i Ad_i^T M_i nu_i``; applied to the
    unconstrained accelerations ``nu_dot_u,i`` it gives ``nu_dot_c`` of ``M_c nu_dot_c = sum Ad_i^T M_i
    nu_dot_u,i`` (module docstring).

    Parameters
    ----------
    ops : backend
    comps : RigidComponents
    nu : module 6-vectors
        NumPy: (n, 6) array; CasADi: a sequence of n (6, 1) blocks (in each module's {b}).

    Returns
    -------
    NumPy (n_c, 6) array, CasADi list of n_c (6, 1) blocks
        In each component's root frame.
    """
    if ops is NUMPY:
        out = np.zeros((comps.n_components, 6))
        np.add.at(out, comps.component, np.einsum("nij,nj->ni", comps.G, nu))
        return out
    parts: list[list[Array]] = [[] for _ in comps.roots]
    for i, c in enumerate(comps.component):
        parts[int(c)].append(_const(ops, comps.G[i]) @ nu[i])
    return [sum(p[1:], p[0]) for p in parts]


def component_states(ops: Ops, comps: RigidComponents, X: Array) -> Array:
    """Component states from module states: the root's pose and the momentum-consistent velocity.

    Parameters
    ----------
    ops : backend
    comps : RigidComponents
    X : module states
        NumPy: (n, 13) array; CasADi: a sequence of n (13, 1) blocks (``[p_n, q, v_b, w_b]``).

    Returns
    -------
    NumPy (n_c, 13) array, CasADi list of n_c (13, 1) blocks
        ``[p_n, q]`` of each root and ``nu_c`` (:func:`component_velocities`).
    """
    if ops is NUMPY:
        X = np.asarray(X)
        nu_c = component_velocities(ops, comps, X[:, 7:13])
        return np.concatenate([X[list(comps.roots), 0:7], nu_c], axis=-1)
    nu_c = component_velocities(ops, comps, [x[7:13] for x in X])
    return [ops.vec([X[r][0:7], v]) for r, v in zip(comps.roots, nu_c, strict=True)]


def module_accelerations(comps: RigidComponents, nu_dot_u: np.ndarray) -> np.ndarray:
    """The composite solve in module coordinates, ``nu_dot_i = Ad_i nu_dot_c`` (NumPy).

    Parameters
    ----------
    comps : RigidComponents
    nu_dot_u : (n, 6) array
        Unconstrained accelerations of the modules, each in its {b}, m/s^2 and rad/s^2.

    Returns
    -------
    (n, 6) array
        Constrained accelerations of the modules, m/s^2 and rad/s^2.
    """
    a_c = component_velocities(NUMPY, comps, nu_dot_u)
    return np.asarray(np.einsum("nij,nj->ni", comps.Ad, a_c[comps.component]))
