"""The constrained equations of motion of a morphology: stacked states, forces, Udwadia–Kalaba (spec 02).

State of a morphology of n modules: an (n, 13) array, row i = ``[p, q, v, w]`` of module i (see
:mod:`murkit.dynamics.fossen`). :class:`MorphologySystem` is immutable; making or breaking a connection returns
a new system (its constant matrices are rebuilt then, and only then).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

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

WrenchFn = Callable[[float, np.ndarray], np.ndarray]
"""Maps ``(t, X)`` to the applied body wrenches, an (n, 6) array."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ConstraintOptions:
    """How connections are imposed.

    Attributes
    ----------
    form : ``"body"`` (constant rows, the fast path) or ``"ned"`` (the source's rows, the reference)
    orientation : ``"minimal"`` or ``"quaternion"`` rows (NED form only)
    method : ``"auto"`` (Cholesky when full row rank, else pseudo-inverse), ``"cholesky"`` or ``"pinv"``
    baumgarte : (alpha, beta) gains in 1/s for ``b <- b - 2 alpha c_dot - beta^2 c`` (NED form), or None
    """

    form: str = "body"
    orientation: str = "minimal"
    method: str = "auto"
    baumgarte: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.form not in CONSTRAINT_FORMS:
            raise ValueError(f"form must be one of {CONSTRAINT_FORMS}")
        if self.method not in ("auto", "cholesky", "pinv"):
            raise ValueError("method must be auto, cholesky or pinv")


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
    P_body: np.ndarray = field(init=False)
    full_rank: bool = field(init=False)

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
        object.__setattr__(self, "full_rank", is_full_row_rank(Phi))
        P = projection_matrix(self.M_inv, Phi) if Phi.shape[0] else np.eye(self.M.shape[0])
        object.__setattr__(self, "P_body", P)

    @property
    def n(self) -> int:
        """Number of modules."""
        return len(self.morphology.modules)

    def with_connections(self, connections: tuple[Connection, ...]) -> MorphologySystem:
        """A new system with another connection set (constant matrices rebuilt)."""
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
        """Stacked NED-form rows ``Phi (m, 6n)`` and ``b (m,)`` at state X, with Baumgarte if configured."""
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
        """Stacked unconstrained accelerations (6n,) from applied wrenches ``tau`` (n, 6)."""
        return np.concatenate(
            [
                np.asarray(nu_dot_unconstrained(NUMPY, X[i, 3:7], X[i, 7:13], tau[i], self.terms[i]))
                for i in range(self.n)
            ]
        )

    def constrained(self, X: np.ndarray, nu_dot_u: np.ndarray) -> ConstrainedAcceleration:
        """Udwadia–Kalaba accelerations and constraint forces at state X."""
        if not self.morphology.connections:
            return ConstrainedAcceleration(nu_dot=nu_dot_u, f_c=np.zeros_like(nu_dot_u))
        method = self.options.method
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

    def rhs(self, X: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ConstrainedAcceleration]:
        """State derivative (n, 13) and the UK solve at state X under wrenches ``tau`` (n, 6)."""
        acc = self.constrained(X, self.unconstrained(X, tau))
        Xdot = np.empty_like(X)
        for i in range(self.n):
            Xdot[i, 0:7] = pose_rate(NUMPY, X[i, 3:7], X[i, 7:13], self.gamma)
        Xdot[:, 7:13] = acc.nu_dot.reshape(self.n, 6)
        return Xdot, acc

    def project_velocities(self, X: np.ndarray) -> np.ndarray:
        """Impulsive projection of all velocities onto the connections (spec 02; used at a connect)."""
        if not self.morphology.connections:
            return X.copy()
        out = X.copy()
        nu = velocity_projection(X[:, 7:13].reshape(-1), self.M_inv, self.Phi_body)
        out[:, 7:13] = nu.reshape(self.n, 6)
        return out

    def residuals(self, X: np.ndarray) -> tuple[float, float, float, float]:
        """Worst position (m) and angle (rad) residual over all connections, and their rates (m/s, rad/s)."""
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
        """Worst position (m) and attitude (Frobenius of ``R_A C - R_B``, ~rad) residual, vectorised (cheap)."""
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
        followed by the velocity projection.
        """
        if not self.morphology.connections:
            return X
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

    Returns the wrenches and, per module with thrusters, the per-thruster thrusts (N).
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
