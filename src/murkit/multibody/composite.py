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
for all modules at once), with CasADi flat module vectors and lists of (13, 1) component blocks (one matrix
product per component, so the graph does not grow with per-module scalar operations).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_left_matrix, quat_mult, skew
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


def _module_states_numpy(Z: np.ndarray, comps: RigidComponents) -> np.ndarray:
    """:func:`module_states` for NumPy: all modules at once, (n, 13)."""
    z = np.asarray(Z)[comps.component]
    R_c = R_from_quat(NUMPY, z[:, 3:7])
    p = z[:, 0:3] + _mv(NUMPY, R_c, comps.t)
    q_m = quat_mult(NUMPY, z[:, 3:7], comps.q)
    nu = _mv(NUMPY, comps.Ad, z[:, 7:13])
    return np.concatenate([p, q_m, nu], axis=-1)


def module_state_on(ops: Ops, z: Array, t: Array, q: Array, Ad: Array) -> Array:
    """The state (13,) of one module at the pose ``(t, q)`` with adjoint ``Ad`` on a rigid body of state ``z``.

    ``[p_c + R_c t, L(q_c) q, Ad nu_c]`` (``L(q_c) q = q_c (x) q``); the pose may be symbolic (a CasADi
    function mapped over the modules of a kind takes it as an input).

    Parameters
    ----------
    ops : backend
    z : (13,) component state ``[p_n (m), q (scalar first), nu_c (m/s, rad/s)]``
    t : (3,) module origin in the component frame, m
    q : (4,) module attitude relative to the component, scalar first
    Ad : (6, 6) adjoint, ``nu_i = Ad nu_c``

    Returns
    -------
    (13,) module state ``[p_n, q, v_b, w_b]``
    """
    q_c = z[3:7]
    p = z[0:3] + R_from_quat(ops, q_c) @ t
    return ops.vec([p, quat_left_matrix(ops, q_c) @ q, Ad @ z[7:13]])


def _members_matrix(
    comps: RigidComponents, c: int
) -> tuple[tuple[int, ...], np.ndarray, np.ndarray, np.ndarray]:
    """Members of component ``c`` and their stacked ``t`` (3, m), ``q`` (4, m) and ``Ad`` (6m, 6)."""
    idx = comps.members(c)
    return idx, comps.t[list(idx)].T, comps.q[list(idx)].T, comps.Ad[list(idx)].reshape(-1, 6)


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
    NumPy (n, 13) array, CasADi (13n, 1) vector
        Module states ``[p_n, q, v_b, w_b]`` in state order (CasADi: with matrix products per component,
        ``q_c (x) q_i = L(q_c) q_i``).
    """
    if ops is NUMPY:
        return _module_states_numpy(np.asarray(Z), comps)
    import casadi as ca

    cols: list[Any] = []
    order: list[int] = []
    for c, z in enumerate(Z):
        idx, T, Q, Ad = _members_matrix(comps, c)
        m = len(idx)
        P = ca.repmat(z[0:3], 1, m) + R_from_quat(ops, z[3:7]) @ _const(ops, T)
        Qm = quat_left_matrix(ops, z[3:7]) @ _const(ops, Q)
        V = ca.reshape(_const(ops, Ad) @ z[7:13], 6, m)
        cols.append(ca.vertcat(P, Qm, V))
        order.extend(idx)
    S = ca.horzcat(*cols)
    if order != list(range(len(order))):
        S = S[:, [order.index(i) for i in range(len(order))]]
    return ca.reshape(S, 13 * len(order), 1)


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
        NumPy: (n, 6) array; CasADi: the stacked (6n, 1) vector (each in its module's {b}).

    Returns
    -------
    NumPy (n_c, 6) array, CasADi list of n_c (6, 1) blocks
        In each component's root frame.
    """
    if ops is NUMPY:
        out = np.zeros((comps.n_components, 6))
        np.add.at(out, comps.component, np.einsum("nij,nj->ni", comps.G, nu))
        return out
    blocks = []
    for c in range(comps.n_components):
        idx = comps.members(c)
        G = np.hstack([comps.G[i] for i in idx])
        rows = [6 * i + k for i in idx for k in range(6)]
        part = (
            nu[6 * idx[0] : 6 * idx[-1] + 6] if rows == list(range(6 * idx[0], 6 * idx[-1] + 6)) else nu[rows]
        )
        blocks.append(_const(ops, G) @ part)
    return blocks


def component_states(ops: Ops, comps: RigidComponents, X: Array) -> Array:
    """Component states from module states: the root's pose and the momentum-consistent velocity.

    Parameters
    ----------
    ops : backend
    comps : RigidComponents
    X : module states
        NumPy: (n, 13) array; CasADi: the flat (13n, 1) state (``[p_n, q, v_b, w_b]`` of each module).

    Returns
    -------
    NumPy (n_c, 13) array, CasADi list of n_c (13, 1) blocks
        ``[p_n, q]`` of each root and ``nu_c`` (:func:`component_velocities`).
    """
    if ops is NUMPY:
        X = np.asarray(X)
        nu_c = component_velocities(ops, comps, X[:, 7:13])
        return np.concatenate([X[list(comps.roots), 0:7], nu_c], axis=-1)
    import casadi as ca

    n = len(comps.component)
    nu = ca.reshape(ca.reshape(X, 13, n)[7:13, :], 6 * n, 1)  # type: ignore[index]
    nu_c = component_velocities(ops, comps, nu)
    return [ops.vec([X[13 * r : 13 * r + 7], v]) for r, v in zip(comps.roots, nu_c, strict=True)]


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
