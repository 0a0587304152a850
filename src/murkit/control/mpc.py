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

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from murkit.control.buffered_call import BufferedCall as _BufferedCall
from murkit.control.condensed_step import CondensedStep
from murkit.control.fallback import Fallback as Fallback
from murkit.control.fallback import PlanFallback as PlanFallback
from murkit.control.qp_step import QpStep, qp_step_function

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

FATROP_QUIET: dict[str, Any] = {"print_level": 0}
"""fatrop options that silence its iteration log."""

ITERATION_LIMIT_STATUSES = frozenset(
    {"Maximum_Iterations_Exceeded", "Maximum_CpuTime_Exceeded", "Search_Direction_Becomes_Too_Small"}
)
"""Return statuses that mean "stopped with a usable iterate" rather than "failed": at the iteration (or time)
limit, or (SQP) with a step below its minimum size, where the iterate no longer moves but the dual tolerance
was not met (e.g. with an interior-point QP solver's finite accuracy)."""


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


@dataclass(kw_only=True, slots=True)
class _Layout:
    """Index bookkeeping of the stage-wise decision vector and constraint vector."""

    x_idx: list[np.ndarray] = field(default_factory=list)
    u_idx: list[np.ndarray] = field(default_factory=list)
    g_dyn: list[np.ndarray] = field(default_factory=list)
    """Rows of the dynamics gap ``x_{k+1} - F(x_k, u_k)``, k = 0 … N-1."""
    g_path: list[np.ndarray] = field(default_factory=list)
    """Rows of the constraints of stage k = 0 … N (the initial-state fixing at k = 0, ``h(x_k)`` after)."""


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
        Start every solve from the previous solution (primal and dual).
    accept_iteration_limit : bool
        Count a solve that stops with a finite iterate for one of :data:`ITERATION_LIMIT_STATUSES` as a
        success: the real-time-iteration use of an SQP method (``sqpmethod`` with a small ``max_iter``), where
        the iterate is refined by the next call rather than solved to convergence.
    refine_options : mapping, optional
        Options merged over ``solver_options`` for a second solver of the same problem, used by
        ``solve(..., refine=True)`` (e.g. ``{"max_iter": 20}`` to converge a real-time-iteration scheme's
        final solve); both share the warm start.
    qp_step : bool
        With ``solver="sqpmethod"``: solve the calls without ``refine`` by one full SQP step, the method's QP
        (its ``qpsol`` and ``qpsol_options``, exact Hessian) built and solved directly
        (:func:`~murkit.control.qp_step.qp_step_function`), not through ``sqpmethod``: the real-time iteration
        without the line search and the second Jacobian.
    gauss_newton : ((nx,), (nu,)) arrays, optional
        With ``qp_step``: the step's Hessian is the constant diagonal ``(h_x, h_u)`` on every stage instead of
        the exact one, the QP condensed over the inputs and solved by DAQP
        (:class:`~murkit.control.condensed_step.CondensedStep`; the whole initial state fixed).

    Notes
    -----
    ``solver="fatrop"`` and ``solver="sqpmethod"`` with ``qpsol`` ``"hpipm"`` or ``"fatrop"`` receive the
    stage structure (``N``, ``nx``, ``nu``, ``ng`` per stage) of the layout, so they exploit it (spec 08,
    "Optimisation").
    """

    def __init__(
        self,
        ocp: OcpDefinition,
        *,
        solver: str = "ipopt",
        expand: bool = True,
        solver_options: Mapping[str, Any] | None = None,
        warm_start: bool = True,
        accept_iteration_limit: bool = False,
        refine_options: Mapping[str, Any] | None = None,
        qp_step: bool = False,
        gauss_newton: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.ocp = ocp
        self.warm_start = warm_start
        self.accept_iteration_limit = accept_iteration_limit
        self._layout = _Layout()
        nlp, self._bounds = self._transcribe()
        if qp_step and solver != "sqpmethod":
            raise ValueError("qp_step needs solver='sqpmethod' (it takes that method's QP solver)")
        self._solver = None if qp_step else self._nlpsol(nlp, solver, expand, dict(solver_options or {}))
        self._refine_solver = None
        if refine_options is not None:
            self._refine_solver = self._nlpsol(
                nlp, solver, expand, {**dict(solver_options or {}), **dict(refine_options)}
            )
        n_w = int(self._bounds["lbx"].size)
        n_g = int(self._bounds["lbg"].size)
        self._n_p = ocp.nx + (ocp.horizon + 1) * ocp.n_stage_param + ocp.n_param
        self._w0 = np.zeros(n_w)
        self._lam_x0 = np.zeros(n_w)
        self._lam_g0 = np.zeros(n_g)
        self._has_guess = False
        self._x_index = np.array(self._layout.x_idx)
        self._u_index = np.array(self._layout.u_idx)
        self._shift_w, self._shift_g = self._shift_maps()
        self._packed: _BufferedCall | QpStep | CondensedStep
        lay = self._layout
        if qp_step and gauss_newton is not None:
            if len(ocp.fixed) != ocp.nx:
                raise ValueError(
                    "gauss_newton needs the whole initial state fixed (it condenses the states out)"
                )
            hx, hu = gauss_newton
            self._packed = CondensedStep(
                nlp,
                self._bounds,
                x_idx=lay.x_idx,
                u_idx=lay.u_idx,
                g_dyn=lay.g_dyn,
                g_path=lay.g_path[1:],
                hess_x=hx,
                hess_u=hu,
                name=f"{ocp.name}_gn",
            )
        elif qp_step:
            opts = self._sqp_options(dict(solver_options or {}))
            qp = str(opts.get("qpsol", "qpoases"))
            step = qp_step_function(
                nlp,
                self._bounds,
                qpsol=qp,
                qpsol_options=opts.get("qpsol_options", {}),
                expand=expand,
                name=f"{ocp.name}_step",
            )
            self._packed = QpStep(step)
        else:
            self._packed = _BufferedCall(self._pack(self._solver))
        self._packed_refine = (
            None if self._refine_solver is None else _BufferedCall(self._pack(self._refine_solver))
        )

    # -- construction --------------------------------------------------------------------------------------
    def _transcribe(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Multiple-shooting transcription in fatrop's stage order; fills the layout."""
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
        lay = self._layout
        w: list[Any] = []
        lbw: list[np.ndarray] = []
        ubw: list[np.ndarray] = []
        g: list[Any] = []
        lbg: list[np.ndarray] = []
        ubg: list[np.ndarray] = []
        J: Any = 0
        w_off = g_off = 0
        fixed = list(o.fixed)

        def add_g(expr: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
            nonlocal g_off
            g.append(expr)
            lbg.append(lo)
            ubg.append(hi)
            idx = np.arange(g_off, g_off + lo.size)
            g_off += lo.size
            return idx

        def add_w(var: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
            nonlocal w_off
            w.append(var)
            lbw.append(lo)
            ubw.append(hi)
            idx = np.arange(w_off, w_off + lo.size)
            w_off += lo.size
            return idx

        def stage_rows(k: int) -> np.ndarray:
            if k == 0:
                return add_g(x[0][fixed] - x_init[fixed], np.zeros(len(fixed)), np.zeros(len(fixed)))
            if H is None:
                return np.arange(g_off, g_off)
            return add_g(H(x[k], p_stage[:, k], p_glob), np.full(o.n_path, -np.inf), np.zeros(o.n_path))

        # fatrop's stage order: per stage k < N the dynamics gap x_{k+1} - F(x_k, u_k), then the constraints
        # of stage k (x_0 fixing at k = 0, h(x_k) for k >= 1); finally h(x_N)
        for k in range(N):
            lay.x_idx.append(add_w(x[k], np.full(o.nx, -np.inf), np.full(o.nx, np.inf)))
            lay.u_idx.append(add_w(u[k], np.asarray(o.u_lo, dtype=float), np.asarray(o.u_hi, dtype=float)))
            J = J + L(x[k], u[k], p_stage[:, k], p_glob)
            lay.g_dyn.append(add_g(x[k + 1] - F(x[k], u[k]), np.zeros(o.nx), np.zeros(o.nx)))
            lay.g_path.append(stage_rows(k))
        lay.x_idx.append(add_w(x[N], np.full(o.nx, -np.inf), np.full(o.nx, np.inf)))
        J = J + LN(x[N], p_stage[:, N], p_glob)
        lay.g_path.append(stage_rows(N))

        nlp = {
            "x": ca.vertcat(*w),
            "f": J,
            "g": ca.vertcat(*g),
            "p": ca.vertcat(x_init, ca.vec(p_stage), p_glob),
        }
        bounds = {
            "lbx": np.concatenate(lbw),
            "ubx": np.concatenate(ubw),
            "lbg": np.concatenate(lbg),
            "ubg": np.concatenate(ubg),
        }
        return nlp, bounds

    def _nlpsol(self, nlp: dict[str, Any], solver: str, expand: bool, user_opts: dict[str, Any]) -> Any:
        """Create the CasADi solver of the transcribed problem with its (structure-aware) options."""
        o = self.ocp
        N = o.horizon
        lay = self._layout
        opts: dict[str, Any] = {"expand": expand, "print_time": False, "error_on_fail": False}
        if solver == "ipopt":
            ipopt_opts = dict(IPOPT_QUIET)
            if self.warm_start:
                ipopt_opts.update(IPOPT_WARM_START)
            ipopt_opts.update(user_opts)
            opts["ipopt"] = ipopt_opts
        elif solver == "fatrop":
            fatrop_opts = dict(FATROP_QUIET)
            fatrop_opts.update(user_opts)
            opts.update(
                structure_detection="manual",
                N=N,
                nx=[o.nx] * (N + 1),
                nu=[o.nu] * N + [0],
                ng=[int(idx.size) for idx in lay.g_path],
                fatrop=fatrop_opts,
            )
        else:
            opts.update(self._sqp_options(user_opts) if solver == "sqpmethod" else user_opts)
        return ca.nlpsol(o.name, solver, nlp, opts)

    def _sqp_options(self, user_opts: dict[str, Any]) -> dict[str, Any]:
        """``sqpmethod`` options with the stage structure added to HPIPM's or fatrop's ``qpsol_options``."""
        o = self.ocp
        N = o.horizon
        opts = dict(user_opts)
        if opts.get("qpsol") in ("hpipm", "fatrop"):
            structure: dict[str, Any] = {
                "N": N,
                "nx": [o.nx] * (N + 1),
                "nu": [o.nu] * N + [0],
                "ng": [int(idx.size) for idx in self._layout.g_path],
            }
            if opts["qpsol"] == "fatrop":
                structure["structure_detection"] = "manual"
            opts["qpsol_options"] = {**structure, **dict(opts.get("qpsol_options", {}))}
        return opts

    def _pack(self, solver: Any) -> Any:
        """Wrap the solver in one CasADi function with packed input and output, bounds built in.

        Input ``[x0, p, lam_x0, lam_g0]``, output ``[x, lam_x, lam_g, f]``. Converting a NumPy array to a CasADi matrix costs tens of microseconds whatever its size, so one packed
        argument and one packed result instead of eight and four save most of the call overhead of a small
        solve (the solver's statistics are read from the wrapper).
        """
        n_w, n_g, n_p = self._w0.size, self._lam_g0.size, self._n_p
        z = ca.MX.sym("z", 2 * n_w + n_p + n_g)
        x0, p, lam_x0, lam_g0 = ca.vertsplit(z, [0, n_w, n_w + n_p, 2 * n_w + n_p, 2 * n_w + n_p + n_g])
        b = self._bounds
        res = solver(
            x0=x0,
            p=p,
            lam_x0=lam_x0,
            lam_g0=lam_g0,
            lbx=ca.DM(b["lbx"]),
            ubx=ca.DM(b["ubx"]),
            lbg=ca.DM(b["lbg"]),
            ubg=ca.DM(b["ubg"]),
        )
        return ca.Function(
            f"{self.ocp.name}_packed", [z], [ca.vertcat(res["x"], res["lam_x"], res["lam_g"], res["f"])]
        )

    # -- warm start ------------------------------------------------------------------------------------------
    def set_guess(self, x: np.ndarray, u: np.ndarray) -> None:
        """Set the primal initial guess: states ``(N+1, nx)``, inputs ``(N, nu)``; duals reset to zero."""
        self._w0[self._x_index] = np.asarray(x, dtype=float)
        self._w0[self._u_index] = np.asarray(u, dtype=float)
        self._lam_x0[:] = 0.0
        self._lam_g0[:] = 0.0
        self._has_guess = True

    def shift(self) -> None:
        """Shift the primal and dual guesses one stage forward (receding horizon), repeating the last one."""
        if not self._has_guess:
            return
        self._w0 = self._w0[self._shift_w]
        self._lam_x0 = self._lam_x0[self._shift_w]
        self._lam_g0 = self._lam_g0[self._shift_g]

    def _shift_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Index maps that shift the decision and constraint vectors one stage (last stage repeated)."""
        lay = self._layout
        sw = np.arange(self._w0.size)
        for idx in (lay.x_idx, lay.u_idx):
            for k in range(len(idx)):
                sw[idx[k]] = idx[min(k + 1, len(idx) - 1)]
        sg = np.arange(self._lam_g0.size)
        dyn, path = lay.g_dyn, lay.g_path
        for k in range(len(dyn)):
            sg[dyn[k]] = dyn[min(k + 1, len(dyn) - 1)]
        for k in range(1, len(path)):  # the initial-state rows (k = 0) keep their multipliers
            sg[path[k]] = path[min(k + 1, len(path) - 1)]
        return sw, sg

    # -- solving ---------------------------------------------------------------------------------------------
    def solve(
        self,
        x_init: np.ndarray,
        stage_params: np.ndarray | None = None,
        params: np.ndarray | None = None,
        *,
        refine: bool = False,
    ) -> MpcSolution:
        """Solve once from the current guess; on success the solution becomes the next guess.

        Parameters
        ----------
        x_init : (nx,) measured state (entries outside ``fixed_initial`` are ignored).
        stage_params : (N+1, n_stage_param), optional
            Per-stage parameters ``p_k``.
        params : (n_param,), optional
            Global parameters ``p``.
        refine : bool
            Use the solver built with ``refine_options`` (the main one when there is none).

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
        if not self._has_guess:
            self.set_guess(np.tile(x_init, (N + 1, 1)), np.zeros((N, o.nu)))
        n_w, n_g = self._w0.size, self._lam_g0.size
        packed = self._packed_refine if refine and self._packed_refine is not None else self._packed
        packed.fill(self._w0, x_init, ps.reshape(-1), pg, self._lam_x0, self._lam_g0)
        t0 = time.perf_counter()
        try:
            out = packed.call()
            stats = packed.stats()
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False))
            iterations = int(stats.get("iter_count", -1))
            if not success and self.accept_iteration_limit and status in ITERATION_LIMIT_STATUSES:
                success = True
        except RuntimeError as err:  # evaluation errors inside the solver: a failed solve, not a crash
            out, status, success, iterations = None, f"exception: {err}", False, -1
        solve_time = time.perf_counter() - t0
        if out is not None:
            w = out[0:n_w]
            cost = float(out[-1])
            success = success and bool(np.all(np.isfinite(w))) and math.isfinite(cost)
        else:
            w, cost = np.full(n_w, np.nan), math.nan
        if success and out is not None:
            self._w0 = w.copy()
            if self.warm_start:
                self._lam_x0 = out[n_w : 2 * n_w].copy()
                self._lam_g0 = out[2 * n_w : 2 * n_w + n_g].copy()
        return MpcSolution(
            success=success,
            status=status,
            x=w[self._x_index],
            u=w[self._u_index],
            cost=cost if success else math.nan,
            iterations=iterations,
            solve_time=solve_time,
        )

    def guess(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the current primal guess: states ``(N+1, nx)`` and inputs ``(N, nu)``."""
        return self._w0[self._x_index], self._w0[self._u_index]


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
