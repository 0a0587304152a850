"""The block-sparse Udwadia–Kalaba solves (murkit.multibody.sparse) against the dense reference of spec 02.

Independent implementation: the dense pseudo-inverse formula ``nu_dot_u + M^-1/2 (Phi M^-1/2)^+ (b - Phi nu_dot_u)``
(udwadia_kalaba.solve_pinv) on the stacked rows, for chains, a tree, a ring (loop: redundant rows) and a forest.
"""

import numpy as np
import pytest
import scipy.linalg

from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import quat_from_euler
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.multibody.sparse import (
    SparseFallback,
    constrained_sparse,
    eliminate,
    loops_consistent,
    spanning_forest,
    tree_elimination,
)
from murkit.multibody.udwadia_kalaba import inverse_sqrt_spd, solve_pinv
from murkit.multibody.welds import body_rows, ned_rows
from murkit.params import ModuleParams
from murkit.params.vehicle import Environment
from murkit.sim.system import ConstraintOptions, MorphologySystem

#: Tree elimination vs the dense pseudo-inverse: both round-off level on well-conditioned 6x6 pivots (the dense
#: path's own error is ~1e-13 relative here).
TREE_ATOL = 1e-11
#: The LDL^T of Phi M^-1 Phi^T inherits that matrix's condition (~1e4 for these chains): ~1e-11 relative.
LDL_RTOL = 1e-9

GRAPHS = {
    "chain": (6, [(i, i + 1) for i in range(5)]),
    "reversed chain": (5, [(1, 0), (2, 1), (4, 3), (3, 2)]),
    "tree": (7, [(0, 1), (0, 2), (0, 3), (1, 4), (4, 5), (2, 6)]),
    "ring": (4, [(0, 1), (1, 2), (2, 3), (3, 0)]),
    "forest with a free module": (6, [(0, 1), (2, 3), (3, 4)]),
}


def params(i: int) -> ModuleParams:
    """Distinct modules (diagonal mass matrices of different sizes)."""
    return ModuleParams(
        mass=5.0 + i, inertia=[0.2 + 0.01 * i, 0.3, 0.4], added_mass=[1, 2, 3, 0.05, 0.06, 0.07]
    )


def welded(n, edges, seed=0):
    """Random poses and a weld per edge at the midpoint; velocities projected onto the welds."""
    rng = np.random.default_rng(seed)
    X = np.array([state_vector(rng.normal(0, 1, 3), quat_from_euler(*rng.uniform(-1, 1, 3)), rng.normal(0, 0.3, 6))
                  for _ in range(n)])  # fmt: skip
    mods = tuple(Module(name=f"m{i}", params=params(i)) for i in range(n))
    conns = tuple(
        connection_from_poses(
            f"m{a}", f"m{b}", X[a, :3], X[a, 3:7], X[b, :3], X[b, 3:7], (X[a, :3] + X[b, :3]) / 2
        )
        for a, b in edges
    )
    system = MorphologySystem(morphology=Morphology(modules=mods, connections=conns), env=Environment())
    X = system.project_velocities(X)
    return system, X, rng


def dense(system, rows, edges, a_u, b):
    n = system.n
    Phi = np.zeros((6 * len(edges), 6 * n))
    for k, (a, bb) in enumerate(edges):
        Phi[6 * k : 6 * k + 6, 6 * a : 6 * a + 6] = rows[k][0]
        Phi[6 * k : 6 * k + 6, 6 * bb : 6 * bb + 6] = rows[k][1]
    M_inv_sqrt = scipy.linalg.block_diag(*[inverse_sqrt_spd(t.M) for t in system.terms])
    return solve_pinv(a_u, system.M, M_inv_sqrt, Phi, b)


@pytest.mark.parametrize("graph", GRAPHS)
@pytest.mark.parametrize("form", ["body", "ned"])
def test_sparse_solve_equals_dense_udwadia_kalaba(graph, form):
    """Constrained accelerations and constraint wrenches of the tree elimination (and of the block LDL^T where
    the rows are independent) equal the dense pseudo-inverse formula, body-form rows (b = 0) and the state-
    dependent NED rows (b != 0), for chains, a tree, a ring and a forest."""
    n, edges = GRAPHS[graph]
    system, X, rng = welded(n, edges)
    conns = system.morphology.connections
    if form == "body":
        rows = [(body_rows(c)[:, :6], body_rows(c)[:, 6:]) for c in conns]
        b = np.zeros(6 * len(conns))
    else:
        pairs = [ned_rows(c, X[a], X[bb]) for c, (a, bb) in zip(conns, edges, strict=True)]
        rows = [(r[:, :6], r[:, 6:]) for r, _ in pairs]
        b = np.concatenate([rhs for _, rhs in pairs])
    a_u = rng.normal(0, 1, 6 * n)
    ref = dense(system, rows, edges, a_u, b)
    forest = spanning_forest(n, edges)
    M = [t.M for t in system.terms]
    tree = constrained_sparse(forest, M, rows, a_u, b if form == "ned" else None)
    assert np.allclose(tree.nu_dot, ref.nu_dot, atol=TREE_ATOL)
    assert np.allclose(tree.f_c, ref.f_c, atol=TREE_ATOL * 100)  # forces ~ M a: two orders larger
    if forest.loops:
        assert graph == "ring" and len(forest.loops) == 1
        return
    ldl = constrained_sparse(forest, M, rows, a_u, b if form == "ned" else None, method="ldl")
    scale = np.abs(ref.nu_dot).max()
    assert np.allclose(ldl.nu_dot, ref.nu_dot, atol=LDL_RTOL * scale)


def test_elimination_order_has_no_fill_in_and_chains_are_block_tridiagonal():
    """Spanning forest of a chain: every connection has at most one later neighbour in elimination order (block
    tridiagonal factor), a star's connections are one clique; roots are the lowest module index."""
    chain = spanning_forest(8, [(i, i + 1) for i in range(7)])
    assert all(len(later) <= 1 for later in chain.later)
    assert set(chain.roots) == {0} and not chain.loops
    star = spanning_forest(5, [(0, 1), (0, 2), (0, 3), (0, 4)])
    assert [len(later) for later in star.later] == [3, 2, 1, 0]


def test_projection_of_the_system_equals_the_dense_projection_matrix():
    """MorphologySystem's tree elimination of the constant body rows is the dense projection P_body (spec 02,
    fast path), also for the ring, and its velocity projection is the dense momentum-conserving one."""
    from murkit.multibody.udwadia_kalaba import velocity_projection

    for graph in ("tree", "ring"):
        n, edges = GRAPHS[graph]
        system, X, rng = welded(n, edges, seed=3)
        assert system.tree is not None
        a_u = rng.normal(0, 1, (n, 6))
        sparse = np.concatenate(eliminate(system.tree, list(a_u)))
        assert np.allclose(sparse, system.P_body @ a_u.reshape(-1), atol=TREE_ATOL)
        nu = rng.normal(0, 1, 6 * n)
        ref = velocity_projection(nu, system.M_inv, system.Phi_body)
        X[:, 7:13] = nu.reshape(n, 6)
        assert np.allclose(system.project_velocities(X)[:, 7:13].reshape(-1), ref, atol=TREE_ATOL)


def test_inconsistent_loop_falls_back_to_the_dense_path():
    """A ring whose last weld disagrees with the others (1e-4 rad) is not eliminated on its tree: the system
    keeps the dense pseudo-inverse (tree = None), and constrained_sparse refuses it with SparseFallback."""
    n, edges = GRAPHS["ring"]
    system, _, rng = welded(n, edges)
    conns = list(system.morphology.connections)
    c = conns[-1]
    q = c.q_rel + np.array([0.0, 1e-4, 0.0, 0.0])
    conns[-1] = type(c)(a=c.a, b=c.b, r_a=c.r_a, r_b=c.r_b, q_rel=q / np.linalg.norm(q))
    bad = system.with_connections(tuple(conns))
    assert bad.tree is None
    rows = [(body_rows(c)[:, :6], body_rows(c)[:, 6:]) for c in conns]
    assert not loops_consistent(bad.forest, rows)
    with pytest.raises(SparseFallback):
        constrained_sparse(bad.forest, [t.M for t in bad.terms], rows, rng.normal(0, 1, 6 * n))
    with pytest.raises(SparseFallback):
        tree_elimination(bad.forest, [t.M for t in bad.terms], rows)


def test_sparse_method_of_the_system_matches_auto_in_both_forms():
    """ConstraintOptions(method="sparse") gives the same accelerations as the dense default in the body and the
    NED form (minimal rows), and falls back to the pseudo-inverse for the rank-deficient quaternion form."""
    n, edges = GRAPHS["tree"]
    system, X, rng = welded(n, edges, seed=5)
    a_u = rng.normal(0, 1, 6 * n)
    for form, orientation in (("body", "minimal"), ("ned", "minimal"), ("ned", "quaternion")):
        ref = MorphologySystem(morphology=system.morphology, env=system.env,
                               options=ConstraintOptions(form=form, orientation=orientation, method="udwadia-kalaba"))  # fmt: skip
        sp = MorphologySystem(morphology=system.morphology, env=system.env,
                              options=ConstraintOptions(form=form, orientation=orientation, method="sparse"))  # fmt: skip
        assert np.allclose(sp.constrained(X, a_u).nu_dot, ref.constrained(X, a_u).nu_dot, atol=1e-9), form
