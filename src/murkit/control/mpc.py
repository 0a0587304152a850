"""Receding-horizon optimal control on CasADi (spec 05, "Standard MPC").

An :class:`OcpDefinition` states one finite-horizon problem

``min_{x, u} Σ_{k=0}^{N-1} l(x_k, u_k, p_k, p) + l_N(x_N, p_N, p)``
subject to ``x_0[fixed] = x_init[fixed]``, ``x_{k+1} = F(x_k, u_k)``, ``u_lo ≤ u_k ≤ u_hi``,
``h(x_k, p_k, p) ≤ 0`` for ``k = 1 … N``,

with per-stage parameters ``p_k`` (time-varying references, multiplier terms) and global parameters ``p``.
:class:`MPC` transcribes it by multiple shooting with the decision variables laid out stage by stage
(``x_0, u_0, x_1, u_1, …, x_N``) and the constraints in the same order, the layout structure-exploiting
solvers such as fatrop need; it solves it with IPOPT by default, warm-starts every solve from the previous
one (primal and dual), and records solver statistics per solve. :class:`PlanFallback` supplies inputs when a
solve fails: the last successful plan shifted, then zero.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

SymbolicStageCost = Callable[[Any, Any, Any, Any], Any]
"""``l(x_k, u_k, p_k, p) -> scalar`` on CasADi symbols."""
SymbolicTerminalCost = Callable[[Any, Any, Any], Any]
"""``l_N(x_N, p_N, p) -> scalar`` on CasADi symbols."""
SymbolicPathConstraint = Callable[[Any, Any, Any], Any]
"""``h(x_k, p_k, p) -> (n_h,)`` on CasADi symbols, feasible where ``h ≤ 0``."""
SymbolicStep = Callable[[Any, Any], Any]
"""``F(x_k, u_k) -> x_{k+1}`` on CasADi symbols (see :mod:`murkit.control.discretisation`)."""

IPOPT_QUIET: dict[str, Any] = {"print_level": 0, "sb": "yes"}
"""IPOPT options that silence its banner and iteration log."""

IPOPT_WARM_START: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "mu_init": 1e-3,
}
"""IPOPT options that make a primal–dual initial guess count (used when ``warm_start`` is on)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class OcpDefinition:
    """A stage-wise finite-horizon optimal control problem (spec 05, "Standard MPC").

    Parameters
    ----------
    nx, nu : int
        State and input sizes.
    horizon : int
        Number of steps N.
    step : SymbolicStep
        Discrete dynamics ``F(x, u)``.
    stage_cost : SymbolicStageCost
        ``l(x_k, u_k, p_k, p)``, k = 0 … N-1.
    terminal_cost : SymbolicTerminalCost
        ``l_N(x_N, p_N, p)``.
    u_lo, u_hi : (nu,) input bounds (same unit as the input).
    n_stage_param : int
        Size of ``p_k`` (k = 0 … N); 0 for none.
    n_param : int
        Size of the global ``p``; 0 for none.
    path_constraint : SymbolicPathConstraint, optional
        ``h(x_k, p_k, p) ≤ 0`` on k = 1 … N (the initial state cannot be changed, so it is not constrained).
    n_path : int
        Size of ``h``.
    fixed_initial : tuple of int, optional
        Indices of ``x_0`` fixed to the measured state (all by default); the others are free decision
        variables (e.g. a consensus variable carried as a state).
    name : str
        Name of the generated solver.
    """

    nx: int
    nu: int
    horizon: int
    step: SymbolicStep
    stage_cost: SymbolicStageCost
    terminal_cost: SymbolicTerminalCost
    u_lo: np.ndarray
    u_hi: np.ndarray
    n_stage_param: int = 0
    n_param: int = 0
    path_constraint: SymbolicPathConstraint | None = None
    n_path: int = 0
    fixed_initial: tuple[int, ...] | None = None
    name: str = "ocp"

    def __post_init__(self) -> None:
        if self.horizon < 1 or self.nx < 1 or self.nu < 1:
            raise ValueError("horizon, nx and nu must be >= 1")
        if np.shape(self.u_lo) != (self.nu,) or np.shape(self.u_hi) != (self.nu,):
            raise ValueError("u_lo and u_hi must have nu entries")
        if (self.path_constraint is None) != (self.n_path == 0):
            raise ValueError("give path_constraint together with n_path > 0")

    @property
    def fixed(self) -> tuple[int, ...]:
        """Indices of the initial state fixed to the measurement."""
        return tuple(range(self.nx)) if self.fixed_initial is None else self.fixed_initial


@dataclass(frozen=True, kw_only=True, slots=True)
class MpcSolution:
    """One solve of the optimal control problem.

    Parameters
    ----------
    success : bool
        Whether the solver reported success and the result is finite.
    status : str
        The solver's return status (or the exception text).
    x : (N+1, nx) predicted states.
    u : (N, nu) planned inputs.
    cost : float
        Objective value (NaN on failure).
    iterations : int
        Solver iterations (-1 if unknown).
    solve_time : float
        Wall-clock time of the solver call, s.
    """

    success: bool
    status: str
    x: np.ndarray
    u: np.ndarray
    cost: float
    iterations: int
    solve_time: float


class Fallback(enum.Enum):
    """Which input a controller applied."""

    NONE = "none"
    """The input of a successful solve."""
    SHIFTED = "shifted"
    """The next input of the last successful plan (the plan shifted by the samples since)."""
    ZERO = "zero"
    """Zero input: no successful plan left."""


class PlanFallback:
    """Inputs after failed solves: the last successful plan shifted, then zero (issue 5, "Robustness").

    Parameters
    ----------
    nu : int
        Input size.
    """

    def __init__(self, nu: int) -> None:
        self._nu = nu
        self._plan: np.ndarray | None = None
        self._age = 0

    def accept(self, u_plan: np.ndarray) -> np.ndarray:
        """Store a successful plan ``(N, nu)`` made at this sample and return its first input."""
        self._plan = np.array(u_plan, dtype=float)
        self._age = 0
        return np.array(self._plan[0])

    def next(self) -> tuple[np.ndarray, Fallback]:
        """Input for a sample without a successful solve, and which fallback it is."""
        self._age += 1
        if self._plan is not None and self._age < self._plan.shape[0]:
            return np.array(self._plan[self._age]), Fallback.SHIFTED
        return np.zeros(self._nu), Fallback.ZERO


@dataclass(kw_only=True, slots=True)
class _Layout:
    """Index bookkeeping of the stage-wise decision vector and constraint vector."""

    x_idx: list[np.ndarray] = field(default_factory=list)
    u_idx: list[np.ndarray] = field(default_factory=list)
    g_init: int = 0
    g_stage: int = 0


class MPC:
    """A receding-horizon controller for an :class:`OcpDefinition` (spec 05, "Standard MPC").

    Parameters
    ----------
    ocp : OcpDefinition
    solver : str
        CasADi ``nlpsol`` plugin (``"ipopt"`` by default).
    expand : bool
        Expand the MX graph to SX before solving (faster function evaluation for small problems).
    solver_options : mapping, optional
        Plugin options (for IPOPT: the ``ipopt`` sub-options), merged over the quiet defaults.
    warm_start : bool
        Start every solve from the previous solution (primal and, for IPOPT, dual).
    """

    def __init__(
        self,
        ocp: OcpDefinition,
        *,
        solver: str = "ipopt",
        expand: bool = True,
        solver_options: Mapping[str, Any] | None = None,
        warm_start: bool = True,
    ) -> None:
        self.ocp = ocp
        self.warm_start = warm_start
        self._layout = _Layout()
        self._solver, self._bounds = self._build(solver, expand, dict(solver_options or {}))
        n_w = int(self._bounds["lbx"].size)
        n_g = int(self._bounds["lbg"].size)
        self._w0 = np.zeros(n_w)
        self._lam_x0 = np.zeros(n_w)
        self._lam_g0 = np.zeros(n_g)
        self._has_guess = False

    # -- construction --------------------------------------------------------------------------------------
    def _build(
        self, solver: str, expand: bool, user_opts: dict[str, Any]
    ) -> tuple[Any, dict[str, np.ndarray]]:
        o = self.ocp
        N = o.horizon
        xs, us = ca.SX.sym("x", o.nx), ca.SX.sym("u", o.nu)
        pks, pgs = ca.SX.sym("p_k", o.n_stage_param), ca.SX.sym("p", o.n_param)
        F = ca.Function("F", [xs, us], [o.step(xs, us)])
        L = ca.Function("l", [xs, us, pks, pgs], [o.stage_cost(xs, us, pks, pgs)])
        LN = ca.Function("l_N", [xs, pks, pgs], [o.terminal_cost(xs, pks, pgs)])
        H = None
        if o.path_constraint is not None:
            H = ca.Function("h", [xs, pks, pgs], [o.path_constraint(xs, pks, pgs)])

        x = [ca.MX.sym(f"x_{k}", o.nx) for k in range(N + 1)]
        u = [ca.MX.sym(f"u_{k}", o.nu) for k in range(N)]
        x_init = ca.MX.sym("x_init", o.nx)
        p_stage = ca.MX.sym("p_stage", o.n_stage_param, N + 1)
        p_glob = ca.MX.sym("p_glob", o.n_param)
        w: list[Any] = []
        lbw: list[np.ndarray] = []
        ubw: list[np.ndarray] = []
        g: list[Any] = []
        lbg: list[np.ndarray] = []
        ubg: list[np.ndarray] = []
        J: Any = 0
        offset = 0
        fixed = list(o.fixed)
        for k in range(N + 1):
            w.append(x[k])
            lbw.append(np.full(o.nx, -np.inf))
            ubw.append(np.full(o.nx, np.inf))
            self._layout.x_idx.append(np.arange(offset, offset + o.nx))
            offset += o.nx
            if k == 0:
                g.append(x[0][fixed] - x_init[fixed])
                lbg.append(np.zeros(len(fixed)))
                ubg.append(np.zeros(len(fixed)))
            else:
                if H is not None:
                    g.append(H(x[k], p_stage[:, k], p_glob))
                    lbg.append(np.full(o.n_path, -np.inf))
                    ubg.append(np.zeros(o.n_path))
            if k == N:
                J = J + LN(x[k], p_stage[:, k], p_glob)
                break
            w.append(u[k])
            lbw.append(np.asarray(o.u_lo, dtype=float))
            ubw.append(np.asarray(o.u_hi, dtype=float))
            self._layout.u_idx.append(np.arange(offset, offset + o.nu))
            offset += o.nu
            J = J + L(x[k], u[k], p_stage[:, k], p_glob)
            g.append(x[k + 1] - F(x[k], u[k]))
            lbg.append(np.zeros(o.nx))
            ubg.append(np.zeros(o.nx))
        self._layout.g_init = len(fixed)
        self._layout.g_stage = o.nx + o.n_path

        nlp = {
            "x": ca.vertcat(*w),
            "f": J,
            "g": ca.vertcat(*g),
            "p": ca.vertcat(x_init, ca.vec(p_stage), p_glob),
        }
        opts: dict[str, Any] = {"expand": expand, "print_time": False, "error_on_fail": False}
        if solver == "ipopt":
            ipopt_opts = dict(IPOPT_QUIET)
            if self.warm_start:
                ipopt_opts.update(IPOPT_WARM_START)
            ipopt_opts.update(user_opts)
            opts["ipopt"] = ipopt_opts
        else:
            opts.update(user_opts)
        nlp_solver = ca.nlpsol(o.name, solver, nlp, opts)
        bounds = {
            "lbx": np.concatenate(lbw),
            "ubx": np.concatenate(ubw),
            "lbg": np.concatenate(lbg),
            "ubg": np.concatenate(ubg),
        }
        return nlp_solver, bounds

    # -- warm start ------------------------------------------------------------------------------------------
    def set_guess(self, x: np.ndarray, u: np.ndarray) -> None:
        """Set the primal initial guess: states ``(N+1, nx)``, inputs ``(N, nu)``; duals reset to zero."""
        for k, idx in enumerate(self._layout.x_idx):
            self._w0[idx] = x[k]
        for k, idx in enumerate(self._layout.u_idx):
            self._w0[idx] = u[k]
        self._lam_x0[:] = 0.0
        self._lam_g0[:] = 0.0
        self._has_guess = True

    def shift(self) -> None:
        """Shift the primal and dual guesses one stage forward (receding horizon), repeating the last one."""
        if not self._has_guess:
            return
        xi, ui = self._layout.x_idx, self._layout.u_idx
        for arr in (self._w0, self._lam_x0):
            old = arr.copy()
            for k in range(len(xi)):
                arr[xi[k]] = old[xi[min(k + 1, len(xi) - 1)]]
            for k in range(len(ui)):
                arr[ui[k]] = old[ui[min(k + 1, len(ui) - 1)]]
        gi, gs = self._layout.g_init, self._layout.g_stage
        old_g = self._lam_g0.copy()
        # stage blocks after the initial one: [dyn_0, h_1], [dyn_1, h_2], ... (dynamics of k, path of k+1)
        n_blocks = self.ocp.horizon
        for k in range(n_blocks):
            src = min(k + 1, n_blocks - 1)
            self._lam_g0[gi + k * gs : gi + (k + 1) * gs] = old_g[gi + src * gs : gi + (src + 1) * gs]

    # -- solving ---------------------------------------------------------------------------------------------
    def solve(
        self,
        x_init: np.ndarray,
        stage_params: np.ndarray | None = None,
        params: np.ndarray | None = None,
    ) -> MpcSolution:
        """Solve once from the current guess; on success the solution becomes the next guess.

        Parameters
        ----------
        x_init : (nx,) measured state (entries outside ``fixed_initial`` are ignored).
        stage_params : (N+1, n_stage_param), optional
            Per-stage parameters ``p_k``.
        params : (n_param,), optional
            Global parameters ``p``.

        Returns
        -------
        MpcSolution
            Never raises for a failed or infeasible solve: ``success`` is False instead.
        """
        o = self.ocp
        N = o.horizon
        x_init = np.asarray(x_init, dtype=float).reshape(o.nx)
        ps = np.zeros((N + 1, o.n_stage_param)) if stage_params is None else np.asarray(stage_params, float)
        pg = np.zeros(o.n_param) if params is None else np.asarray(params, dtype=float).reshape(o.n_param)
        p = np.concatenate([x_init, ps.reshape(N + 1, o.n_stage_param).ravel(), pg])
        if not self._has_guess:
            self.set_guess(np.tile(x_init, (N + 1, 1)), np.zeros((N, o.nu)))
        args: dict[str, Any] = dict(self._bounds, p=p, x0=self._w0)
        if self.warm_start:
            args["lam_x0"] = self._lam_x0
            args["lam_g0"] = self._lam_g0
        t0 = time.perf_counter()
        try:
            out = self._solver(**args)
            stats = self._solver.stats()
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False))
            iterations = int(stats.get("iter_count", -1))
        except RuntimeError as err:  # evaluation errors inside the solver: a failed solve, not a crash
            out, status, success, iterations = None, f"exception: {err}", False, -1
        solve_time = time.perf_counter() - t0
        if out is not None:
            w = np.asarray(out["x"]).ravel()
            cost = float(out["f"])
            success = success and bool(np.all(np.isfinite(w))) and math.isfinite(cost)
        else:
            w, cost = np.full(self._w0.size, np.nan), math.nan
        X = np.array([w[idx] for idx in self._layout.x_idx])
        U = np.array([w[idx] for idx in self._layout.u_idx])
        if success and out is not None:
            self._w0 = w.copy()
            if self.warm_start:
                self._lam_x0 = np.asarray(out["lam_x"]).ravel().copy()
                self._lam_g0 = np.asarray(out["lam_g"]).ravel().copy()
        return MpcSolution(
            success=success,
            status=status,
            x=X,
            u=U,
            cost=cost if success else math.nan,
            iterations=iterations,
            solve_time=solve_time,
        )

    def guess(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the current primal guess: states ``(N+1, nx)`` and inputs ``(N, nu)``."""
        X = np.array([self._w0[idx] for idx in self._layout.x_idx])
        U = np.array([self._w0[idx] for idx in self._layout.u_idx])
        return X, U


@dataclass(frozen=True, kw_only=True, slots=True)
class MpcStep:
    """The input an :class:`MpcController` applies at one sample.

    Parameters
    ----------
    u : (nu,) applied input.
    fallback : Fallback
        Which input it is.
    solution : MpcSolution
        The solve of this sample.
    """

    u: np.ndarray
    fallback: Fallback
    solution: MpcSolution


class MpcController:
    """Standard MPC: solve, apply the first input, shift, repeat (spec 05, "Standard MPC").

    Parameters
    ----------
    mpc : MPC
        The problem and solver.
    """

    def __init__(self, mpc: MPC) -> None:
        self.mpc = mpc
        self._fallback = PlanFallback(mpc.ocp.nu)
        self._started = False

    def step(
        self, x_init: np.ndarray, stage_params: np.ndarray | None = None, params: np.ndarray | None = None
    ) -> MpcStep:
        """Compute the input of one sample (never raises on a failed solve; see :class:`PlanFallback`)."""
        if self._started:
            self.mpc.shift()
        self._started = True
        sol = self.mpc.solve(x_init, stage_params, params)
        if sol.success:
            return MpcStep(u=self._fallback.accept(sol.u), fallback=Fallback.NONE, solution=sol)
        u, kind = self._fallback.next()
        return MpcStep(u=u, fallback=kind, solution=sol)
