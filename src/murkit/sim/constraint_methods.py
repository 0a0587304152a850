"""How connections are imposed, as strategy objects chosen once per system (spec 02, "Why Udwadia–Kalaba").

A :class:`~murkit.sim.system.MorphologySystem` holds one *constraint form* (the rows ``Phi nu_dot = b`` of its
welds) and one *Udwadia–Kalaba solver* (how the constrained accelerations are computed from them), picked from
its :class:`~murkit.sim.system.ConstraintOptions` when the system is built (the solver on first use, since the
dense matrices some solvers need cost O(n^3)); the step itself compares no option strings.

Forms: :class:`BodyForm` (the constant body-frame rows, the fast path) and :class:`NedForm` (the source's
state-dependent NED rows, the reference; optionally stabilised by :class:`Baumgarte`). Solvers:
:class:`ConstantProjection` (the constant projection ``P`` of the body form), :class:`CholeskySolve`,
:class:`PinvSolve`, :class:`TreeSolve` (spanning-tree elimination of the body rows, O(n)) and
:class:`SparseNedSolve` (tree elimination of the NED rows, with a dense fallback where a loop needs it) and
:class:`CompositeSolve` (each welded component as one rigid body, :mod:`murkit.multibody.composite`).

The default method, ``"auto"``, integrates each rigidly welded component as one composite rigid body wherever
that applies (:func:`composite_applies`) and leaves the rest to the Udwadia–Kalaba reference
(``"udwadia-kalaba"``), which stays reachable by name (decision 013).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from murkit.backend import NUMPY
from murkit.multibody.composite import RigidComponents, module_accelerations
from murkit.multibody.morphology import Connection
from murkit.multibody.sparse import (
    SpanningForest,
    SparseFallback,
    TreeElimination,
    constrained_sparse,
    eliminate,
)
from murkit.multibody.udwadia_kalaba import ConstrainedAcceleration, solve_cholesky, solve_pinv
from murkit.multibody.welds import ned_rows, orientation_residual, position_error, quaternion_residual

if TYPE_CHECKING:
    from murkit.sim.system import ConstraintOptions, MorphologySystem

#: The Udwadia–Kalaba reference: the constant body-form projection, else the dense solve of the form's rows.
REFERENCE = "udwadia-kalaba"
#: The methods that integrate each rigidly welded component as one composite rigid body where it applies:
#: ``"auto"`` (the default; the reference where it does not apply) and ``"composite"`` (asked for by name:
#: the NED form and Baumgarte are refused with it).
COMPOSITE_METHODS = ("auto", "composite")
#: Every ``ConstraintOptions.method``, the default first.
UK_METHOD_NAMES = ("auto", REFERENCE, "cholesky", "pinv", "sparse", "composite")

AngleError = Callable[[Connection, np.ndarray, np.ndarray], np.ndarray]
"""``error(connection, x_a, x_b)``: the orientation part of a weld's position-level error."""


class ConstraintForm(Protocol):
    """The rows ``Phi (m, 6n) nu_dot = b (m,)`` of all welds at a state (spec 02)."""

    may_be_full_rank: bool
    """False where the rows are redundant by construction (7 quaternion rows per 6-DOF weld)."""

    def rows(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, b)`` at the (n, 13) state ``X``.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``.

        Returns
        -------
        Phi : (m, 6n) array
            The stacked weld rows acting on the stacked accelerations ``nu_dot`` (module after module, each in
            its {b}).
        b : (m,) array
            Right-hand side of ``Phi nu_dot = b``, in the units of ``Phi nu_dot``.
        """


class UkSolver(Protocol):
    """An Udwadia–Kalaba solve: constrained accelerations and constraint wrenches (spec 02)."""

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """``nu_dot`` (6n,) and ``f_c`` (6n,) at the (n, 13) state ``X`` from the unconstrained ``nu_dot_u``.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """


@dataclass(frozen=True, slots=True)
class BodyForm:
    """The constant body-frame rows of spec 02, "The same weld in body-frame velocities" (``b = 0``).

    Parameters
    ----------
    Phi : (6m, 6n) array
        The stacked rows of the m welds.
    may_be_full_rank : bool
        True: the six minimal rows per weld are linearly independent unless the welds close a loop (which
        :attr:`MorphologySystem.full_rank <murkit.sim.system.MorphologySystem.full_rank>` decides), so where
        ``"auto"`` picks a dense solve of these rows it may pick Cholesky over the pseudo-inverse.
    """

    Phi: np.ndarray
    may_be_full_rank: bool = True

    def rows(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, 0)``; the rows do not depend on the state.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state (unused).
        """
        return self.Phi, np.zeros(self.Phi.shape[0])


@dataclass(frozen=True, slots=True)
class Baumgarte:
    """Baumgarte stabilisation ``b <- b - 2 alpha c_dot - beta^2 c`` (spec 02, "Drift").

    Parameters
    ----------
    alpha, beta : float
        Gains, 1/s.
    angle_error : callable
        The orientation error ``c_ang`` of the rows being stabilised (minimal or quaternion form).
    """

    alpha: float
    beta: float
    angle_error: AngleError

    def correction(self, c: Connection, xa: np.ndarray, xb: np.ndarray, c_dot: np.ndarray) -> np.ndarray:
        """``2 alpha c_dot + beta^2 c`` of one weld, subtracted from its right-hand side.

        Parameters
        ----------
        c : Connection
        xa, xb : (13,) arrays
            States of the weld's two modules.
        c_dot : (6,) or (7,) array
            The rows times the stacked velocities (the velocity-level error).
        """
        c_pos = position_error(NUMPY, c, xa, xb)
        c_ang = self.angle_error(c, xa, xb)
        correction: np.ndarray = 2.0 * self.alpha * c_dot + self.beta**2 * np.concatenate([c_pos, c_ang])
        return correction


@dataclass(frozen=True, slots=True)
class NedForm:
    """The state-dependent NED rows of the source (:func:`murkit.multibody.welds.ned_rows`), the reference.

    Parameters
    ----------
    connections : tuple of Connection
    pairs : tuple of (int, int)
        The module indices (a, b) of each connection.
    n : int
        Number of modules.
    orientation : ``"minimal"`` (6 rows per weld) or ``"quaternion"`` (7 rows)
    baumgarte : Baumgarte or None
        Stabilisation subtracted from each weld's right-hand side, or None for the plain rows.
    per : int
        Rows per weld: 6 for ``"minimal"``, 7 for ``"quaternion"``.
    may_be_full_rank : bool
        True for the minimal rows (independent unless the welds close a loop); False for the quaternion rows,
        7 rows for the 6 DOF of a weld, redundant by construction (the ``"auto"`` dense solve then uses the
        pseudo-inverse).
    """

    connections: tuple[Connection, ...]
    pairs: tuple[tuple[int, int], ...]
    n: int
    orientation: str
    baumgarte: Baumgarte | None
    per: int
    may_be_full_rank: bool

    @classmethod
    def of(
        cls,
        connections: tuple[Connection, ...],
        pairs: Sequence[tuple[int, int]],
        n: int,
        orientation: str,
        gains: tuple[float, float] | None,
    ) -> NedForm:
        """The NED form of a connection set with the orientation rows and Baumgarte gains of the options.

        Parameters
        ----------
        connections, pairs, n, orientation : see the class
        gains : (alpha, beta) in 1/s, or None
        """
        minimal = orientation == "minimal"
        error: AngleError = orientation_residual if minimal else quaternion_residual
        stab = None if gains is None else Baumgarte(gains[0], gains[1], error)
        per = 6 if minimal else 7
        return cls(tuple(connections), tuple(pairs), n, orientation, stab, per, minimal)

    def rows(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stacked rows ``Phi (m, 6n)`` and ``b (m,)`` at the (n, 13) state ``X`` (Baumgarte applied).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n, q, v_b, w_b]``.
        """
        per, conns = self.per, self.connections
        Phi = np.zeros((per * len(conns), 6 * self.n))
        b = np.zeros(per * len(conns))
        nu = X[:, 7:13].reshape(-1)
        for k, (c, (ia, ib)) in enumerate(zip(conns, self.pairs, strict=True)):
            rows, rhs = ned_rows(c, X[ia], X[ib], self.orientation)
            sl = slice(per * k, per * k + per)
            Phi[sl, 6 * ia : 6 * ia + 6] = rows[:, :6]
            Phi[sl, 6 * ib : 6 * ib + 6] = rows[:, 6:]
            b[sl] = rhs
            if self.baumgarte is not None:
                b[sl] -= self.baumgarte.correction(c, X[ia], X[ib], Phi[sl] @ nu)
        return Phi, b


@dataclass(frozen=True, slots=True)
class ConstantProjection:
    """``nu_dot = P nu_dot_u`` with the constant body-form projection ``P`` (the reference solve of the body form).

    Parameters
    ----------
    P : (6n, 6n) array
        The M-orthogonal projection ``I - M^-1 Phi^T (Phi M^-1 Phi^T)^+ Phi`` onto the accelerations the
        body-form welds allow (:attr:`MorphologySystem.P_body <murkit.sim.system.MorphologySystem.P_body>`),
        dimensionless (acts on the stacked ``[v_dot, w_dot]`` of each module in its {b}).
    M : (6n, 6n) array
        Block-diagonal mass matrix of the modules, ``M_RB + M_A`` of each, kg and kg m^2; gives
        ``f_c = M (nu_dot - nu_dot_u)``.
    """

    P: np.ndarray
    M: np.ndarray

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The projected accelerations and their constraint wrenches (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. Unused: the body rows are constant.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        nu_dot = self.P @ nu_dot_u
        return ConstrainedAcceleration(nu_dot=nu_dot, f_c=self.M @ (nu_dot - nu_dot_u))


@dataclass(frozen=True, slots=True)
class CholeskySolve:
    """:func:`~murkit.multibody.udwadia_kalaba.solve_cholesky` of a form's rows (independent rows).

    Parameters
    ----------
    form : ConstraintForm
        The weld rows solved at each state; they must be linearly independent (``Phi M^-1 Phi^T`` positive
        definite).
    M_inv : (6n, 6n) array
        Block-diagonal inverse of the modules' mass matrices ``M_RB + M_A``, 1/kg and 1/(kg m^2).
    """

    form: ConstraintForm
    M_inv: np.ndarray

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The Cholesky solve of the form's rows at ``X`` (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. The form's rows are taken there.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        Phi, b = self.form.rows(X)
        return solve_cholesky(nu_dot_u, self.M_inv, Phi, b)


@dataclass(frozen=True, slots=True)
class PinvSolve:
    """:func:`~murkit.multibody.udwadia_kalaba.solve_pinv` of a form's rows (redundant rows allowed).

    Parameters
    ----------
    form : ConstraintForm
        The weld rows solved at each state (redundant or dependent rows allowed: loops, quaternion rows).
    M : (6n, 6n) array
        Block-diagonal mass matrix of the modules, ``M_RB + M_A`` of each, kg and kg m^2.
    M_inv_sqrt : (6n, 6n) array
        Block-diagonal inverse symmetric square root ``M_i^-1/2`` of each module's mass matrix, 1/sqrt(kg)
        and 1/(sqrt(kg) m).
    """

    form: ConstraintForm
    M: np.ndarray
    M_inv_sqrt: np.ndarray

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The pseudo-inverse solve of the form's rows at ``X`` (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. The form's rows are taken there.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        Phi, b = self.form.rows(X)
        return solve_pinv(nu_dot_u, self.M, self.M_inv_sqrt, Phi, b)


@dataclass(frozen=True, slots=True)
class TreeSolve:
    """Spanning-tree elimination of the constant body rows (:func:`murkit.multibody.sparse.eliminate`).

    Parameters
    ----------
    tree : TreeElimination
        The elimination of the body-form rows with the modules' mass matrices
        (:attr:`MorphologySystem.tree <murkit.sim.system.MorphologySystem.tree>`; it exists only where every
        loop is consistent with the spanning tree).
    M : (6n, 6n) array
        Block-diagonal mass matrix of the modules, ``M_RB + M_A`` of each, kg and kg m^2; gives
        ``f_c = M (nu_dot - nu_dot_u)``.
    n : int
        Number of modules (``nu_dot_u`` is split into n blocks of 6).
    """

    tree: TreeElimination
    M: np.ndarray
    n: int

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The eliminated accelerations and their constraint wrenches (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. Unused: the body rows are constant.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        a_u = [nu_dot_u[6 * i : 6 * i + 6] for i in range(self.n)]
        nu_dot = np.concatenate(eliminate(self.tree, a_u))
        return ConstrainedAcceleration(nu_dot=nu_dot, f_c=self.M @ (nu_dot - nu_dot_u))


@dataclass(frozen=True, slots=True)
class SparseNedSolve:
    """Tree elimination of the minimal NED rows (:func:`murkit.multibody.sparse.constrained_sparse`).

    Where a loop is inconsistent with the tree at a state (:class:`~murkit.multibody.sparse.SparseFallback`),
    ``fallback`` solves instead.

    Parameters
    ----------
    form : NedForm
        The NED rows, minimal orientation (6 rows per weld: the elimination needs square 6 x 6 blocks).
    forest : SpanningForest
        Spanning forest of the connection graph, its pairs in the order of ``form.pairs``.
    masses : tuple of (6, 6) arrays
        Mass matrix ``M_RB + M_A`` of each module in state order, kg and kg m^2.
    fallback : UkSolver
        The dense solve (of the same rows) used at the states where the tree elimination does not apply.
    """

    form: NedForm
    forest: SpanningForest
    masses: tuple[np.ndarray, ...]
    fallback: UkSolver

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The tree-eliminated solve of the NED rows at ``X``, else ``fallback`` (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. The NED rows depend on it.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        Phi, b = self.form.rows(X)
        rows = [
            (Phi[6 * k : 6 * k + 6, 6 * ia : 6 * ia + 6], Phi[6 * k : 6 * k + 6, 6 * ib : 6 * ib + 6])
            for k, (ia, ib) in enumerate(self.form.pairs)
        ]
        try:
            return constrained_sparse(self.forest, list(self.masses), rows, nu_dot_u, b)
        except SparseFallback:
            return self.fallback.solve(X, nu_dot_u)


@dataclass(frozen=True, slots=True)
class CompositeSolve:
    """Each welded component as one rigid body: ``nu_dot_i = Ad_i M_c^-1 sum_j Ad_j^T M_j nu_dot_u,j``.

    The composite rigid body of :mod:`murkit.multibody.composite`; the same accelerations as the constant
    projection of the body rows (Gauss' principle restricted to the welds' rigid motions). The engines
    integrate the components' states themselves (:attr:`MorphologySystem.components
    <murkit.sim.system.MorphologySystem.components>`); this solve gives the module accelerations and the
    constraint wrenches at a module state (outputs, linearisation).

    Parameters
    ----------
    components : RigidComponents
    M : (6n, 6n) array
        Block-diagonal mass matrix of the modules, ``M_RB + M_A`` of each, kg and kg m^2; gives
        ``f_c = M (nu_dot - nu_dot_u)``.
    """

    components: RigidComponents
    M: np.ndarray

    def solve(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """The composite accelerations and their constraint wrenches (:class:`UkSolver`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
            w_b (rad/s)]``. Unused: the adjoints are constant.
        nu_dot_u : (6n,) array
            Unconstrained accelerations ``M_i^-1 (tau_i - C_i nu_i - D_i nu_i - g_i)``, module after module
            ``[v_dot, w_dot]`` in each module's {b}, m/s^2 and rad/s^2.

        Returns
        -------
        ConstrainedAcceleration
            Constrained accelerations ``nu_dot`` (6n,), m/s^2 and rad/s^2, and constraint wrenches
            ``f_c = M (nu_dot - nu_dot_u)`` (6n,), N and N m, both in each module's {b}.
        """
        nu_dot = module_accelerations(self.components, nu_dot_u.reshape(-1, 6)).reshape(-1)
        return ConstrainedAcceleration(nu_dot=nu_dot, f_c=self.M @ (nu_dot - nu_dot_u))


def dense_solver(system: MorphologySystem, method: str) -> UkSolver:
    """The dense solve of ``method`` (``"udwadia-kalaba"``, ``"cholesky"`` or ``"pinv"``) for a system's form.

    ``"udwadia-kalaba"`` (the reference) is the constant projection for the body form without Baumgarte, else
    Cholesky when the rows are linearly independent and the pseudo-inverse when they are not.

    Parameters
    ----------
    system : MorphologySystem
    method : str
    """
    form = system.constraint_form
    reference = method == REFERENCE
    if isinstance(form, BodyForm) and system.options.baumgarte is None and reference:
        return ConstantProjection(system.P_body, system.M)
    if method == "cholesky" or (reference and form.may_be_full_rank and system.full_rank):
        return CholeskySolve(form, system.M_inv)
    return PinvSolve(form, system.M, system.M_inv_sqrt)


def composite_applies(options: ConstraintOptions) -> bool:
    """Whether the options integrate rigidly welded components as composite rigid bodies (decision 013).

    ``"auto"`` (the default) and ``"composite"`` do, in the body form without Baumgarte gains; the NED rows and
    Baumgarte's stabilisation act on weld residuals a composite body never has, so there the Udwadia–Kalaba
    reference serves the welds. (A loop inconsistent with the spanning tree is decided by the system:
    :attr:`MorphologySystem.components <murkit.sim.system.MorphologySystem.components>`.)

    Parameters
    ----------
    options : ConstraintOptions
    """
    return options.method in COMPOSITE_METHODS and options.form == "body" and options.baumgarte is None


def method_name(system: MorphologySystem) -> str:
    """Which constraint method integrates a system's welds (``summary.json``'s ``constraint_method``).

    Parameters
    ----------
    system : MorphologySystem

    Returns
    -------
    str
        ``"none"`` without connections, ``"composite"`` where the welded components are integrated as rigid
        bodies, else ``"udwadia-kalaba"`` (the projection of the module accelerations onto the welds, with
        the drift projection of the poses).
    """
    if not system.morphology.connections:
        return "none"
    return "composite" if system.components is not None else REFERENCE


def choose_solver(system: MorphologySystem) -> UkSolver:
    """The Udwadia–Kalaba solver of a system's :class:`~murkit.sim.system.ConstraintOptions` (chosen once).

    ``"auto"`` and ``"composite"`` use the composite rigid bodies where they apply (:func:`composite_applies`,
    every loop consistent with the spanning tree), else the ``"udwadia-kalaba"`` dense solve (the reference);
    ``"sparse"`` uses the spanning-tree elimination where it applies (body form with a consistent tree,
    minimal NED rows) and the reference dense solve elsewhere.

    Parameters
    ----------
    system : MorphologySystem
    """
    method = system.options.method
    if method in COMPOSITE_METHODS:
        comps = system.components
        return dense_solver(system, REFERENCE) if comps is None else CompositeSolve(comps, system.M)
    if method != "sparse":
        return dense_solver(system, method)
    form = system.constraint_form
    if isinstance(form, BodyForm) and system.tree is not None:
        return TreeSolve(system.tree, system.M, system.n)
    if isinstance(form, NedForm) and form.orientation == "minimal":  # the elimination needs 6 rows per weld
        masses = tuple(t.M for t in system.terms)
        return SparseNedSolve(form, system.forest, masses, dense_solver(system, REFERENCE))
    return dense_solver(system, REFERENCE)
