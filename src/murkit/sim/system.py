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
from murkit.multibody.constraints import (
    body_rows,
    ned_rows,
    orientation_residual,
    position_residual,
    quaternion_residual,
)
from murkit.multibody.morphology import Connection, Morphology
from murkit.multibody.sparse import (
    SpanningForest,
    SparseFallback,
    TreeElimination,
    constrained_sparse,
    eliminate,
    spanning_forest,
    tree_elimination,
)
from murkit.multibody.udwadia_kalaba import (
    ConstrainedAcceleration,
    inverse_sqrt_spd,
    is_full_row_rank,
    projection_matrix,
    solve_cholesky,
    solve_pinv,
    velocity_projection,
)
from murkit.params.vehicle import Environment

CONSTRAINT_FORMS = ("body", "ned")
UK_METHOD_NAMES = ("auto", "cholesky", "pinv", "sparse")

WrenchFn = Callable[[float, np.ndarray], np.ndarray]
"""Maps ``(t, X)`` to the applied body wrenches, an (n, 6) array."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ConstraintOptions:
    """How connections are imposed.

    Attributes
    ----------
    form : ``"body"`` (constant rows, the fast path) or ``"ned"`` (the source's rows, the reference)
    orientation : ``"minimal"`` or ``"quaternion"`` rows (NED form only)
    method : ``"auto"`` (Cholesky when full row rank, else pseudo-inverse; the constant body-form projection
        ``P``), ``"cholesky"``, ``"pinv"`` or ``"sparse"`` (spanning-tree elimination of
        :mod:`murkit.multibody.sparse`, O(n); dense pseudo-inverse where it does not apply)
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

    def __post_init__(self) -> None:
        terms = tuple(terms_from_params(m.params, self.env) for m in self.morphology.modules)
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

    @cached_property
    def full_rank(self) -> bool:
        """Whether the body-form rows are linearly independent (False for loops)."""
        return is_full_row_rank(self.Phi_body)

    @cached_property
    def P_body(self) -> np.ndarray:
        """Dense constant projection ``I - M^-1 Phi^T (Phi M^-1 Phi^T)^+ Phi`` of the body form (6n x 6n)."""
        Phi = self.Phi_body
        return projection_matrix(self.M_inv, Phi) if Phi.shape[0] else np.eye(self.M.shape[0])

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
        form = self.options.orientation
        per = 6 if form == "minimal" else 7
        conns = self.morphology.connections
        Phi = np.zeros((per * len(conns), 6 * self.n))
        b = np.zeros(per * len(conns))
        nu = X[:, 7:13].reshape(-1)
        for k, c in enumerate(conns):
            ia, ib = self._pair(c)
            rows, rhs = ned_rows(c, X[ia], X[ib], form)
            sl = slice(per * k, per * k + per)
            Phi[sl, 6 * ia : 6 * ia + 6] = rows[:, :6]
            Phi[sl, 6 * ib : 6 * ib + 6] = rows[:, 6:]
            b[sl] = rhs
            if self.options.baumgarte is not None:
                alpha, beta = self.options.baumgarte
                c_pos = position_residual(c, X[ia], X[ib])
                c_ang = (
                    orientation_residual(c, X[ia], X[ib])
                    if form == "minimal"
                    else quaternion_residual(c, X[ia], X[ib])
                )
                c_dot = Phi[sl] @ nu
                b[sl] -= 2.0 * alpha * c_dot + beta**2 * np.concatenate([c_pos, c_ang])
        return Phi, b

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
                np.asarray(nu_dot_unconstrained(NUMPY, X[i, 3:7], X[i, 7:13], tau[i], self.terms[i]))
                for i in range(self.n)
            ]
        )

    def constrained(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """Udwadia–Kalaba accelerations and constraint forces at state X.

        Spec 02, "Why Udwadia–Kalaba in quasi-velocities", by the form and method of :attr:`options`.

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
        method = self.options.method
        if method == "sparse":
            sparse = self._constrained_sparse(X, nu_dot_u)
            if sparse is not None:
                return sparse
            method = "auto"
        if self.options.form == "body" and self.options.baumgarte is None and method == "auto":
            nu_dot = self.P_body @ nu_dot_u
            return ConstrainedAcceleration(nu_dot=nu_dot, f_c=self.M @ (nu_dot - nu_dot_u))
        if self.options.form == "body":
            Phi, b = self.Phi_body, np.zeros(self.Phi_body.shape[0])
            full = self.full_rank
        else:
            Phi, b = self.ned_constraints(X)
            full = self.full_rank and self.options.orientation == "minimal"
        if method == "cholesky" or (method == "auto" and full):
            return solve_cholesky(nu_dot_u, self.M_inv, Phi, b)
        return solve_pinv(nu_dot_u, self.M, self.M_inv_sqrt, Phi, b)

    def _constrained_sparse(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration | None:
        """The sparse solve of :meth:`constrained`, or None where it does not apply (dense fallback)."""
        if self.options.form == "body":
            if self.tree is None:
                return None
            a_u = [nu_dot_u[6 * i : 6 * i + 6] for i in range(self.n)]
            nu_dot = np.concatenate(eliminate(self.tree, a_u))
            return ConstrainedAcceleration(nu_dot=nu_dot, f_c=self.M @ (nu_dot - nu_dot_u))
        if self.options.orientation != "minimal":
            return None
        Phi, b = self.ned_constraints(X)
        rows = []
        for k, c in enumerate(self.morphology.connections):
            ia, ib = self._pair(c)
            rows.append(
                (Phi[6 * k : 6 * k + 6, 6 * ia : 6 * ia + 6], Phi[6 * k : 6 * k + 6, 6 * ib : 6 * ib + 6])
            )
        try:
            return constrained_sparse(self.forest, [t.M for t in self.terms], rows, nu_dot_u, b)
        except SparseFallback:
            return None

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

        Spec 02, "Drift": ``|c1|`` (:func:`~murkit.multibody.constraints.position_residual`), the angle of
        the attitude error (:func:`~murkit.multibody.constraints.orientation_residual`) and the norms of the
        minimal NED rows applied to the velocities.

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
        pos = ang = 0.0
        pos_rate = ang_rate = 0.0
        for c in self.morphology.connections:
            ia, ib = self._pair(c)
            pos = max(pos, float(np.linalg.norm(position_residual(c, X[ia], X[ib]))))
            ang = max(ang, float(np.linalg.norm(orientation_residual(c, X[ia], X[ib]))))
            rows, _ = ned_rows(c, X[ia], X[ib], "minimal")
            rate = rows @ np.concatenate([X[ia, 7:13], X[ib, 7:13]])
            pos_rate = max(pos_rate, float(np.linalg.norm(rate[:3])))
            ang_rate = max(ang_rate, float(np.linalg.norm(rate[3:])))
        return pos, ang, pos_rate, ang_rate

    def quick_residual(self, X: np.ndarray) -> tuple[float, float]:
        """Worst position (m) and attitude (largest entry of ``R_A C - R_B``, ~rad) residual, vectorised.

        The cheap projection test of the simulator: the largest absolute component of ``c1`` over all
        connections and the largest absolute entry of ``R_A C_AB - R_B``.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.

        Returns
        -------
        tuple of 2 floats
            Position m (infinity norm), attitude (dimensionless, ~rad); zeros without connections.
        """
        conns = self.morphology.connections
        if not conns:
            return 0.0, 0.0
        ia = np.array([self.morphology.index(c.a) for c in conns])
        ib = np.array([self.morphology.index(c.b) for c in conns])
        Ra = _rotations(X[ia, 3:7])
        Rb = _rotations(X[ib, 3:7])
        r_a = np.array([c.r_a for c in conns])
        r_b = np.array([c.r_b for c in conns])
        c1 = X[ia, 0:3] + np.einsum("kij,kj->ki", Ra, r_a) - X[ib, 0:3] - np.einsum("kij,kj->ki", Rb, r_b)
        C = np.array([c.C_ab for c in conns])
        dR = np.einsum("kij,kjl->kil", Ra, C) - Rb
        return float(np.abs(c1).max()), float(np.abs(dR).max())

    def project_positions(self, X: np.ndarray, iterations: int = 3) -> np.ndarray:
        """Post-step projection of poses onto the connections (mass-weighted minimal correction).

        Newton steps ``delta = -M^{-1} Phi^T (Phi M^{-1} Phi^T)^+ c`` with ``c = [c1; e_n]`` per connection and the
        minimal NED rows as the Jacobian of a pose perturbation ``p <- p + R dv``, ``R <- R exp(S(dw))``;
        followed by the velocity projection. The minimal-norm step is computed by the spanning-tree
        elimination (O(n), :func:`murkit.multibody.sparse.eliminate` with ``x = 0``, ``b = -c``) when the
        connections allow it, else densely (spec 02, "Drift").

        Parameters
        ----------
        X : (n, 13) array
            Morphology state; row i is module i's ``[p_n (3), q (4, scalar first, body->NED), v_b (3),
            w_b (3)]``.
        iterations : int
            Most Newton steps (fewer when every residual is below 1e-15).

        Returns
        -------
        (n, 13) array
            Projected states (``X`` itself without connections).
        """
        if not self.morphology.connections:
            return X
        if self.tree is not None:
            return self._project_positions_sparse(X, iterations)
        out = X.copy()
        for _ in range(iterations):
            rows = []
            res = []
            for c in self.morphology.connections:
                ia, ib = self._pair(c)
                r, _ = ned_rows(c, out[ia], out[ib], "minimal")
                full = np.zeros((6, 6 * self.n))
                full[:, 6 * ia : 6 * ia + 6] = r[:, :6]
                full[:, 6 * ib : 6 * ib + 6] = r[:, 6:]
                rows.append(full)
                res.append(
                    np.concatenate(
                        [position_residual(c, out[ia], out[ib]), orientation_residual(c, out[ia], out[ib])]
                    )
                )
            Phi = np.vstack(rows)
            cvec = np.concatenate(res)
            if np.max(np.abs(cvec)) < 1e-15:
                break
            MinvPt = self.M_inv @ Phi.T
            delta = -MinvPt @ (np.linalg.pinv(Phi @ MinvPt, rcond=1e-10, hermitian=True) @ cvec)
            for i in range(self.n):
                d = delta[6 * i : 6 * i + 6]
                R = R_from_quat(NUMPY, out[i, 3:7])
                out[i, 0:3] += R @ d[:3]
                out[i, 3:7] = _rotate_body(out[i, 3:7], d[3:])
        return self.project_velocities(out)

    def _project_positions_sparse(self, X: np.ndarray, iterations: int) -> np.ndarray:
        out = X.copy()
        M = [t.M for t in self.terms]
        zeros = [np.zeros(6)] * self.n
        for _ in range(iterations):
            rows, cvec = [], []
            for c in self.morphology.connections:
                ia, ib = self._pair(c)
                r, _ = ned_rows(c, out[ia], out[ib], "minimal")
                rows.append((r[:, :6], r[:, 6:]))
                cvec.append(
                    -np.concatenate(
                        [position_residual(c, out[ia], out[ib]), orientation_residual(c, out[ia], out[ib])]
                    )
                )
            if max(np.max(np.abs(v)) for v in cvec) < 1e-15:
                break
            te = tree_elimination(self.forest, M, rows, check_loops=False)
            delta = eliminate(te, zeros, cvec)
            for i in range(self.n):
                d = delta[i]
                R = R_from_quat(NUMPY, out[i, 3:7])
                out[i, 0:3] += R @ d[:3]
                out[i, 3:7] = _rotate_body(out[i, 3:7], d[3:])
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
        conns = self.morphology.connections
        if not conns or k == 0:
            return np.zeros((k, 4))
        ia = np.array([self.morphology.index(c.a) for c in conns])
        ib = np.array([self.morphology.index(c.b) for c in conns])
        Xa, Xb = Xs[:, ia], Xs[:, ib]  # (k, m, 13)
        Ra = _rotations(Xa[..., 3:7].reshape(-1, 4)).reshape(k, len(conns), 3, 3)
        Rb = _rotations(Xb[..., 3:7].reshape(-1, 4)).reshape(k, len(conns), 3, 3)
        r_a = np.array([c.r_a for c in conns])
        r_b = np.array([c.r_b for c in conns])
        c1 = (
            Xa[..., 0:3]
            + np.einsum("kmij,mj->kmi", Ra, r_a)
            - Xb[..., 0:3]
            - np.einsum("kmij,mj->kmi", Rb, r_b)
        )
        q_rel = np.array([c.q_rel for c in conns])
        q_err = _quat_mult_batch(_quat_mult_batch(Xa[..., 3:7], q_rel[None]), _quat_conj(Xb[..., 3:7]))
        vec_norm = np.linalg.norm(q_err[..., 1:], axis=-1)
        angle = 2.0 * np.arctan2(vec_norm, np.abs(q_err[..., 0]))
        v_a, w_a, v_b, w_b = Xa[..., 7:10], Xa[..., 10:13], Xb[..., 7:10], Xb[..., 10:13]
        pos_rate = np.einsum("kmij,kmj->kmi", Ra, v_a + np.cross(w_a, r_a[None])) - np.einsum(
            "kmij,kmj->kmi", Rb, v_b + np.cross(w_b, r_b[None])
        )
        ang_rate = np.einsum("kmij,kmj->kmi", Ra, w_a) - np.einsum("kmij,kmj->kmi", Rb, w_b)
        return np.stack(
            [
                np.linalg.norm(c1, axis=-1).max(axis=1),
                angle.max(axis=1),
                np.linalg.norm(pos_rate, axis=-1).max(axis=1),
                np.linalg.norm(ang_rate, axis=-1).max(axis=1),
            ],
            axis=1,
        )


def _quat_mult_batch(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products of quaternion arrays (..., 4), scalar first."""
    w0, x0, y0, z0 = np.moveaxis(p, -1, 0)
    w1, x1, y1, z1 = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        ],
        axis=-1,
    )


def _quat_conj(q: np.ndarray) -> np.ndarray:
    return np.asarray(q * np.array([1.0, -1.0, -1.0, -1.0]))


def _rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) of k quaternions (k, 4), vectorised form of ``R_from_quat``."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def _rotate_body(q: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
    """``q (x) exp(dtheta / 2)``: rotate a body by a small body-frame rotation vector, renormalised."""
    angle = float(np.linalg.norm(dtheta))
    if angle < 1e-300:
        return q
    axis = dtheta / angle
    dq = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    w0, x0, y0, z0 = q
    w1, x1, y1, z1 = dq
    out = np.array(
        [
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        ]
    )
    return np.asarray(out / np.linalg.norm(out))


def applied_wrenches(
    system: MorphologySystem,
    X: np.ndarray,
    wrench: np.ndarray,
    pwm: Mapping[int, np.ndarray],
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
            thruster_thrusts(NUMPY, cmd, X[i, 7:13], v_c_b, mod.thrusters, system.env.rho)
        ).reshape(-1)
        tau[i] += np.asarray(wrench_from_thrusts(NUMPY, th, mod.thrusters)).reshape(6)
        thrusts[i] = th
    return tau, thrusts
