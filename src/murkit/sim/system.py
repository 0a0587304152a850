"""The constrained equations of motion of a morphology: stacked states, forces, Udwadia–Kalaba (spec 02).

State of a morphology of n modules: an (n, 13) array, row i = ``[p, q, v, w]`` of module i (see
:mod:`murkit.dynamics.fossen`). :class:`MorphologySystem` is immutable; making or breaking a connection returns
a new system (its constant matrices are rebuilt then, and only then).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from murkit.backend import NUMPY
from murkit.dynamics.fossen import HydroTerms, nu_dot_unconstrained, pose_rate, terms_from_params
from murkit.kinematics.rotations import R_from_quat
from murkit.multibody.composite import RigidComponents, rigid_components
from murkit.multibody.morphology import Connection, Morphology
from murkit.multibody.sparse import (
    SpanningForest,
    SparseFallback,
    TreeElimination,
    eliminate,
    spanning_forest,
    tree_elimination,
)
from murkit.multibody.udwadia_kalaba import (
    ConstrainedAcceleration,
    inverse_sqrt_spd,
    is_full_row_rank,
    projection_matrix,
    velocity_projection,
)
from murkit.multibody.weld_set import Welds, dense_solver, project_poses, tree_solver
from murkit.multibody.welds import PROJECTION_CONVERGED, body_rows, projection_residual
from murkit.multibody.welds import quick_residual as weld_quick_residual
from murkit.params.vehicle import Environment
from murkit.sim.constraint_methods import (
    UK_METHOD_NAMES,
    BodyForm,
    ConstraintForm,
    NedForm,
    UkSolver,
    choose_solver,
    composite_applies,
)

CONSTRAINT_FORMS = ("body", "ned")

WrenchFn = Callable[[float, np.ndarray], np.ndarray]
"""Maps ``(t, X)`` to the applied body wrenches, an (n, 6) array."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ConstraintOptions:
    """How connections are imposed.

    Attributes
    ----------
    form : ``"body"`` (constant rows, the fast path) or ``"ned"`` (the source's rows, the reference)
    orientation : ``"minimal"`` or ``"quaternion"`` rows (NED form only)
    method : ``"auto"`` (the default: each rigidly welded component integrated as one rigid body,
        :mod:`murkit.multibody.composite`, in the body form without Baumgarte where every loop is consistent
        with the spanning tree; elsewhere ``"udwadia-kalaba"``), ``"udwadia-kalaba"`` (the reference: the
        constant body-form projection ``P``; with the NED form Cholesky when full row rank, else
        pseudo-inverse), ``"cholesky"``, ``"pinv"``, ``"sparse"`` (spanning-tree elimination of
        :mod:`murkit.multibody.sparse`, O(n); dense pseudo-inverse where it does not apply) or ``"composite"``
        (as ``"auto"``, asked for by name: the NED form and Baumgarte gains are refused with it; the
        reference where a loop is inconsistent with the spanning tree)
    baumgarte : (alpha, beta) gains in 1/s for ``b <- b - 2 alpha c_dot - beta^2 c`` (NED form), or None
    """

    form: str = "body"
    orientation: str = "minimal"
    method: str = "auto"
    baumgarte: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.form not in CONSTRAINT_FORMS:
            raise ValueError(f"form must be one of {CONSTRAINT_FORMS}")
        if self.method not in UK_METHOD_NAMES:
            raise ValueError(f"method must be one of {UK_METHOD_NAMES}")
        if self.method == "composite" and (self.form != "body" or self.baumgarte is not None):
            raise ValueError("method 'composite' needs form 'body' without Baumgarte gains (rigid welds)")


@dataclass(frozen=True, kw_only=True)
class MorphologySystem:
    """Equations of motion of a morphology in an environment.

    Attributes
    ----------
    morphology : Morphology
    env : Environment
    options : ConstraintOptions
    gamma : float
        Quaternion unit-norm correction gain, 1/s (0 = off; renormalisation is done by the simulator).
    forest : SpanningForest
        Spanning forest of the connection graph (built once per connection set).
    tree : TreeElimination or None
        The spanning-tree elimination of the constant body-form rows (O(n) projections), or None when a loop is
        inconsistent with the tree (the dense pseudo-inverse applies then).

    The dense matrices ``P_body`` (constant body-form projection) and ``full_rank`` are computed on first use
    (they cost O(n^3) for large morphologies; the compiled path and the sparse method do not need them).
    """

    morphology: Morphology
    env: Environment
    options: ConstraintOptions = field(default_factory=ConstraintOptions)
    gamma: float = 0.0
    terms: tuple[HydroTerms, ...] = field(init=False)
    M: np.ndarray = field(init=False)
    M_inv: np.ndarray = field(init=False)
    M_inv_sqrt: np.ndarray = field(init=False)
    Phi_body: np.ndarray = field(init=False)
    forest: SpanningForest = field(init=False)
    tree: TreeElimination | None = field(init=False)
    welds: Welds = field(init=False)
    ned_form: NedForm = field(init=False)
    constraint_form: ConstraintForm = field(init=False)

    def __post_init__(self) -> None:
        terms = tuple(terms_from_params(m.params, self.env, m.size) for m in self.morphology.modules)
        object.__setattr__(self, "terms", terms)
        object.__setattr__(self, "M", scipy.linalg.block_diag(*[t.M for t in terms]))
        object.__setattr__(self, "M_inv", scipy.linalg.block_diag(*[t.M_inv for t in terms]))
        object.__setattr__(
            self, "M_inv_sqrt", scipy.linalg.block_diag(*[inverse_sqrt_spd(t.M) for t in terms])
        )
        Phi = self._stack_body_rows()
        object.__setattr__(self, "Phi_body", Phi)
        pairs = [self._pair(c) for c in self.morphology.connections]
        forest = spanning_forest(self.n, pairs)
        object.__setattr__(self, "forest", forest)
        rows = [(body_rows(c)[:, :6], body_rows(c)[:, 6:]) for c in self.morphology.connections]
        try:
            tree: TreeElimination | None = tree_elimination(forest, [t.M for t in terms], rows)
        except SparseFallback:
            tree = None
        object.__setattr__(self, "tree", tree)
        object.__setattr__(self, "welds", Welds.of(self.morphology))
        o = self.options
        conns = self.morphology.connections
        ned = NedForm.of(conns, pairs, self.n, o.orientation, o.baumgarte)
        object.__setattr__(self, "ned_form", ned)
        object.__setattr__(self, "constraint_form", BodyForm(Phi) if o.form == "body" else ned)

    @cached_property
    def full_rank(self) -> bool:
        """Whether the body-form rows are linearly independent (False for loops)."""
        return is_full_row_rank(self.Phi_body)

    @cached_property
    def uk_solver(self) -> UkSolver:
        """The Udwadia–Kalaba solve of :attr:`options` (:func:`murkit.sim.constraint_methods.choose_solver`).

        Chosen once, on first use (it may need the O(n^3) :attr:`P_body` or :attr:`full_rank`).
        """
        return choose_solver(self)

    @cached_property
    def components(self) -> RigidComponents | None:
        """The rigid components integrated as one body each (``method`` ``"auto"`` or ``"composite"``), else None.

        None where the options rule it out (:func:`~murkit.sim.constraint_methods.composite_applies`) and where
        a loop is inconsistent with the spanning tree (:attr:`tree` is None): the Udwadia–Kalaba reference
        solves those welds. With ``"auto"`` None without connections too: nothing is welded, the free modules
        are integrated as they are (``"composite"`` asked for by name makes each its own component).
        """
        if not composite_applies(self.options) or self.tree is None:
            return None
        if self.options.method == "auto" and not self.morphology.connections:
            return None
        return rigid_components(self.forest, self.morphology.connections, [t.M for t in self.terms])

    @cached_property
    def P_body(self) -> np.ndarray:
        """Dense constant projection ``I - M^-1 Phi^T (Phi M^-1 Phi^T)^+ Phi`` of the body form (6n x 6n)."""
        Phi = self.Phi_body
        return projection_matrix(self.M_inv, Phi) if Phi.shape[0] else np.eye(self.M.shape[0])

    @cached_property
    def projection_tree(self) -> TreeElimination | None:
        """Spanning-tree elimination of the pose-projection rows (:func:`murkit.multibody.welds.projection_rows`).

        None without connections or where a loop needs the dense pseudo-inverse.
        """
        if self.tree is None or not self.morphology.connections:
            return None
        return self.welds.projection_tree(self.forest, [t.M for t in self.terms])

    @property
    def n(self) -> int:
        """Number of modules."""
        return len(self.morphology.modules)

    def with_connections(self, connections: tuple[Connection, ...]) -> MorphologySystem:
        """A new system with another connection set (constant matrices rebuilt).

        Parameters
        ----------
        connections : tuple of Connection
            The new connection set (validated by :meth:`Morphology.with_connections`); modules, environment,
            options and ``gamma`` are kept.
        """
        return MorphologySystem(
            morphology=self.morphology.with_connections(connections),
            env=self.env,
            options=self.options,
            gamma=self.gamma,
        )

    def _pair(self, conn: Connection) -> tuple[int, int]:
        return self.morphology.index(conn.a), self.morphology.index(conn.b)

    def _stack_body_rows(self) -> np.ndarray:
        conns = self.morphology.connections
        Phi = np.zeros((6 * len(conns), 6 * self.n))
        for k, c in enumerate(conns):
            ia, ib = self._pair(c)
            rows = body_rows(c)
            Phi[6 * k : 6 * k + 6, 6 * ia : 6 * ia + 6] = rows[:, :6]
            Phi[6 * k : 6 * k + 6, 6 * ib : 6 * ib + 6] = rows[:, 6:]
        return Phi

    def ned_constraints(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stacked NED-form rows ``Phi (m, 6n)`` and ``b (m,)`` at state X, with Baumgarte if configured.

        One block of :func:`~murkit.multibody.constraints.ned_rows` per connection (6 rows with the minimal
        orientation form, 7 with the quaternion form); with Baumgarte gains ``(alpha, beta)`` the right-hand
        side becomes ``b - 2 alpha c_dot - beta^2 c`` (spec 02, "Drift").

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.

        Returns
        -------
        Phi : (m, 6n) array
            Rows acting on the stacked ``[v_dot, w_dot]`` of all modules (each in its {b}).
        b : (m,) array
            Right-hand side.
        """
        return self.ned_form.rows(X)

    def unconstrained(self, X: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Stacked unconstrained accelerations (6n,) from applied wrenches ``tau`` (n, 6).

        Spec 02, "Simulator loop", step 1: ``M_i nu_dot_u,i = tau_i - C_i nu_i - D_i nu_i - g_i`` per module
        (:func:`~murkit.dynamics.fossen.nu_dot_unconstrained`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.
        tau : (n, 6) array
            Applied body wrench ``[X, Y, Z, K, M, N]`` on each module in its {b} (thrusters plus external),
            N and N m.

        Returns
        -------
        (6n,) array
            ``[v_dot, w_dot]`` of each module in its {b}, m/s^2 and rad/s^2, module after module.
        """
        return np.concatenate(
            [
                np.asarray(
                    nu_dot_unconstrained(NUMPY, X[i, 3:7], X[i, 7:13], tau[i], self.terms[i], X[i, 0:3])
                )
                for i in range(self.n)
            ]
        )

    def constrained(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """Udwadia–Kalaba accelerations and constraint forces at state X.

        Spec 02, "Why Udwadia–Kalaba in quasi-velocities", by the solver chosen once from :attr:`options`
        (:attr:`uk_solver`, :mod:`murkit.sim.constraint_methods`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.
        nu_dot_u : (6n,) array
            Stacked unconstrained accelerations (:meth:`unconstrained`), m/s^2 and rad/s^2 in each {b}.

        Returns
        -------
        ConstrainedAcceleration
            ``nu_dot`` (6n,) and the constraint wrenches ``f_c`` (6n,) in each module's {b}.
        """
        if not self.morphology.connections:
            return ConstrainedAcceleration(nu_dot=nu_dot_u, f_c=np.zeros_like(nu_dot_u))
        return self.uk_solver.solve(X, nu_dot_u)

    def rhs(self, X: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ConstrainedAcceleration]:
        """State derivative (n, 13) and the UK solve at state X under wrenches ``tau`` (n, 6).

        Spec 02, "Simulator loop": ``[eta_dot; nu_dot_c]`` per module, ``eta_dot = J_q(eta) nu`` with the gain
        :attr:`gamma`.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.
        tau : (n, 6) array
            Applied body wrench on each module in its {b}, N and N m.

        Returns
        -------
        Xdot : (n, 13) array
            ``[p_dot (in {n}, m/s), q_dot (1/s), v_dot (m/s^2), w_dot (rad/s^2)]`` of each module.
        acc : ConstrainedAcceleration
            The constrained accelerations and constraint wrenches.
        """
        acc = self.constrained(X, self.unconstrained(X, tau))
        Xdot = np.empty_like(X)
        for i in range(self.n):
            Xdot[i, 0:7] = pose_rate(NUMPY, X[i, 3:7], X[i, 7:13], self.gamma)
        Xdot[:, 7:13] = acc.nu_dot.reshape(self.n, 6)
        return Xdot, acc

    def project_velocities(self, X: np.ndarray) -> np.ndarray:
        """Impulsive projection of all velocities onto the connections (spec 02; used at a connect).

        The momentum-conserving ``Delta nu = -M^-1 Phi^T (Phi M^-1 Phi^T)^+ Phi nu`` of spec 02, "Simulator
        loop", with the constant body-form rows.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.

        Returns
        -------
        (n, 13) array
            A copy of ``X`` with projected velocities (poses unchanged).
        """
        if not self.morphology.connections:
            return X.copy()
        out = X.copy()
        if self.tree is not None:
            out[:, 7:13] = np.array(eliminate(self.tree, list(X[:, 7:13])))
            return out
        nu = velocity_projection(X[:, 7:13].reshape(-1), self.M_inv, self.Phi_body)
        out[:, 7:13] = nu.reshape(self.n, 6)
        return out

    def residuals(self, X: np.ndarray) -> tuple[float, float, float, float]:
        """Worst position (m) and angle (rad) residual over all connections, and their rates (m/s, rad/s).

        Spec 02, "Drift": :func:`murkit.multibody.welds.residuals` of every weld, the largest of each.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.

        Returns
        -------
        tuple of 4 floats
            Position m, angle rad, position rate m/s, angle rate rad/s (zeros without connections).
        """
        r = self.residuals_batch(np.asarray(X)[None])[0]
        return float(r[0]), float(r[1]), float(r[2]), float(r[3])

    def quick_residual(self, X: np.ndarray) -> tuple[float, float]:
        """Worst position (m) and attitude (largest entry of ``R_A C - R_B``, ~rad) residual, vectorised.

        The cheap projection test of the simulator (:func:`murkit.multibody.welds.quick_residual`).

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n, q, v_b, w_b]``.

        Returns
        -------
        tuple of 2 floats
            Position m (infinity norm), attitude (dimensionless, ~rad); zeros without connections.
        """
        if not self.morphology.connections:
            return 0.0, 0.0
        xa, xb = self.welds.ends(X)
        c1, dR = weld_quick_residual(NUMPY, self.welds.stacked, xa, xb)
        return float(np.abs(c1).max()), float(np.abs(dR).max())

    def project_positions(self, X: np.ndarray, iterations: int = 3) -> np.ndarray:
        """Post-step projection of poses onto the connections, then of velocities (spec 02, "Drift").

        Newton steps of :func:`murkit.multibody.welds.project_poses` (the mass-weighted minimal correction with
        the constant body-frame Jacobian; the compiled loop runs the same step), solved by the spanning-tree
        elimination (O(n)) where the connections allow it, else by the dense pseudo-inverse; followed by the
        velocity projection.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n, q, v_b, w_b]``.
        iterations : int
            Most Newton steps (fewer when every residual is below
            :data:`murkit.multibody.welds.PROJECTION_CONVERGED`).

        Returns
        -------
        (n, 13) array
            Projected states (``X`` itself without connections).
        """
        if not self.morphology.connections:
            return X
        tree = self.projection_tree
        solve = tree_solver(tree, self.n) if tree is not None else dense_solver(self.welds, self.M_inv)
        out = X.copy()
        for _ in range(iterations):
            xa, xb = self.welds.ends(out)
            if np.max(np.abs(projection_residual(NUMPY, self.welds.stacked, xa, xb))) < PROJECTION_CONVERGED:
                break
            poses = project_poses(NUMPY, self.welds, list(out), solve)
            for i, (p, q) in enumerate(poses):
                out[i, 0:3], out[i, 3:7] = p, q
        return self.project_velocities(out)

    def residuals_batch(self, Xs: np.ndarray) -> np.ndarray:
        """:meth:`residuals` of many states at once: ``Xs`` (k, n, 13) -> (k, 4), vectorised over connections.

        Parameters
        ----------
        Xs : (k, n, 13) array
            k morphology states (rows ``[p_n, q, v_b, w_b]`` per module).

        Returns
        -------
        (k, 4) array
            Per state: position m, angle rad, position rate m/s, angle rate rad/s (zeros without connections).
        """
        k = Xs.shape[0]
        if not self.morphology.connections or k == 0:
            return np.zeros((k, 4))
        return np.asarray(self.welds.residuals(Xs).max(axis=1))


def applied_wrenches(
    system: MorphologySystem,
    X: np.ndarray,
    wrench: np.ndarray,
    pwm: Mapping[int, np.ndarray],
    voltages: Mapping[int, float] | None = None,
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Body wrenches (n, 6): external wrenches plus thruster wrenches from held PWM commands.

    Returns the wrenches and, per module with thrusters, the per-thruster thrusts (N). Thrust depends on the
    inflow: each module's velocity relative to the current of :attr:`MorphologySystem.env` (spec 03,
    "Propulsion chain").

    Parameters
    ----------
    system : MorphologySystem
        Gives the modules' thrusters, the water density and the current.
    X : (n, 13) array
        Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3), w_b (3)]``.
    wrench : (n, 6) array
        External body wrench ``[X, Y, Z, K, M, N]`` on each module in its {b}, N and N m (not modified).
    pwm : mapping of int to array
        PWM commands per module index (state order), one per thruster of that module, us; modules without an
        entry get no thruster wrench.
    voltages : mapping of int to float, optional
        Supply voltage per module index, V, for the voltage-dependent thrust maps (absent: nominal).

    Returns
    -------
    tau : (n, 6) array
        Total applied body wrenches in each module's {b}, N and N m.
    thrusts : dict of int to array
        Thrust of each thruster, N, for the modules in ``pwm``.
    """
    tau = np.array(wrench, dtype=float, copy=True)
    thrusts: dict[int, np.ndarray] = {}
    if not pwm:
        return tau, thrusts
    from murkit.propulsion.geometry import thruster_thrusts, wrench_from_thrusts

    for i, cmd in pwm.items():
        mod = system.morphology.modules[i]
        R = R_from_quat(NUMPY, X[i, 3:7])
        v_c_b = R.T @ system.env.current_n
        th = np.asarray(
            thruster_thrusts(
                NUMPY, cmd, X[i, 7:13], v_c_b, mod.thrusters, system.env.rho, (voltages or {}).get(i)
            )
        ).reshape(-1)
        tau[i] += np.asarray(wrench_from_thrusts(NUMPY, th, mod.thrusters)).reshape(6)
        thrusts[i] = th
    return tau, thrusts
