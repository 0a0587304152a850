"""Solvers of a docking agent's local problem (spec 05, "Local problem of vehicle i"; spec 08, "Optimisation").

Local problem of vehicle i (spec 05): over its states X_i, inputs U_i and consensus sequence Θ_i minimise
``Σ_{k=0}^{N} [ l_i + c_p,kᵀ p_k + c_θ,kᵀ θ_k ]`` with ``l_i = (q_k - θ_k)ᵀ P (q_k - θ_k) + ν_kᵀ W ν_k +
u_kᵀ R u_k`` (``q_k`` the pose of the dock point, no input term at k = N; ``c`` the multiplier terms of
:meth:`murkit.docking.dmpc.DockingAgent.stage_coefficients`), subject to the RK4 planar dynamics,
``|u| ≤ u_max`` and the purely local constraints (the cone on every inspected object, exact in the vehicle's
own heading, and ``|p_O - p_i|² ≤ d_max²``) on stages k = 1 … N.

Two transcriptions:

* **Stage-wise** (:class:`StageWiseSolver`, on :class:`murkit.control.mpc.MPC`): variables and constraints
  stage by stage, expanded to SX, warm-started primal and dual from the previous round (and the previous
  sample, shifted), solved by IPOPT, fatrop (which receives the stage structure) or an SQP method with the
  HPIPM QP solver. The consensus sequence is either carried as three extra states ``θ_{k+1} = θ_k + w_k``
  with free increments (``consensus="states"``), or eliminated in closed form (``consensus="closed-form"``):
  every θ_k is free and appears only in ``(q_k - θ_k)ᵀP(q_k - θ_k) + c_θ,kᵀθ_k``, whose minimiser is
  ``θ_k* = q_k - P⁻¹ c_θ,k / 2`` with value ``c_θ,kᵀ q_k - c_θ,kᵀ P⁻¹ c_θ,k / 4``. Substituting it leaves the
  6-state, 3-input problem with the linear term ``c_θ,kᵀ q_k``: the same minimiser in (X, U), and Θ from the
  formula (an exact reduction, needs P > 0).
* **Source-faithful** (:class:`murkit.docking.opti_faithful.OptiFaithfulSolver`): CasADi Opti with matrix variables X (6 x N+1),
  U (3 x N), Θ (3 x N+1), MX graphs not expanded, IPOPT with its default options, and the initial guess of
  every round the last solution of the previous sample (no dual warm start) — the configuration of the
  source, kept as the baseline of issue 7.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np

from murkit.control.mpc import MPC, OcpDefinition
from murkit.docking.model import (
    NTHETA,
    NU,
    NX,
    cone_rows,
    dock_pose,
    dock_pose_np,
    planar_step,
    quadratic,
)
from murkit.docking.setup import DmpcSettings, DockingScenario, VehicleSpec
from murkit.docking.target import ConsensusSlot, consensus_slots

N_STAGE_PARAM = 5
"""Stage parameters of the local problem with one consensus slot: ``[c_p (2), c_θ (3)]``."""


def stage_param_size(n_slots: int) -> int:
    """Stage parameters of a local problem with ``n_slots`` consensus slots: ``[c_p (2), c_θ (3 n_slots)]``."""
    return 2 + NTHETA * n_slots


SQP_QUIET: dict[str, Any] = {
    "qpsol": "hpipm",
    "tol_du": 1e-3,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
}
"""``sqpmethod`` options of the ``"sqp"`` solver, silent. The QP solver is HPIPM by default (an interior-point
method on the stage structure, Riccati recursion: a predictable cost per QP); the sparse active-set ``qrqp`` is
about twice as fast on a typical round of the P7 docking problem but took up to hundreds of milliseconds when
many cone and input constraints changed activity at once (measured), so it is an option, not the default.
The stationarity tolerance ``tol_du`` is 1e-3 (CasADi's default 1e-6 is below what the interior-point QP's
accuracy lets the SQP reach on this problem, whose cost gradients are of order 1 to 1e3: the final solves then
ran to their iteration limit); the primal tolerance stays 1e-6, so the hard constraints hold as before."""

QPSOL_DEFAULTS: dict[str, dict[str, Any]] = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
    "hpipm": {
        "error_on_fail": False,
        "hpipm": {
            "mode": "speed",
            "iter_max": 20,
            "res_g_max": 1e-3,
            "res_b_max": 1e-6,
            "res_d_max": 1e-6,
            "res_m_max": 1e-6,
        },
    },
    "osqp": {
        "error_on_fail": False,
        "warm_start_primal": True,
        "warm_start_dual": True,
        "osqp": {"verbose": False},
    },
}
"""Options of the QP solvers the ``"sqp"`` solver may use (``qpsol`` in ``solver_options``), silent; a failed
QP is reported through the SQP method's status, not raised. HPIPM's stationarity residual ``res_g_max`` is
1e-3, as the SQP's ``tol_du`` and for the same reason (cost gradients of order 1 to 1e3: at its default the
interior-point QP ran to its iteration limit), its feasibility and complementarity residuals 1e-6, and at most
20 iterations. Measured on P7 with R = 0.01 (440 samples through the capture, both runs side by side): against
HPIPM's defaults with 50 iterations, the median compute per vehicle and sample fell by about 12 % with the
tolerances and v2's 99th percentile from 89 ms to 53 ms with the 20 iterations, for the same closed loop (docked
at 21.0 s, cone overshoot equal to 2e-5°, d_max held to 2e-10 m)."""

FINAL_TOL_DU = 1e-2
"""Stationarity tolerance of a sample's final (converged) round, unless ``solver_options`` sets ``tol_du``.

The final round exists so that the applied plan meets the hard constraints; the primal tolerance ``tol_pr`` stays
1e-6. At the rounds' 1e-3 the final round of P7's v2 (R = 0.01, no local constraints) ran to ``final_max_iter``
in 182 of 260 recorded samples (session 5): after two or three iterations its objective (about -2e3) no longer
changed in the 7th digit and the primal infeasibility was 1e-10, while the measured stationarity wandered between
1e-2 and 4e-1 with failing line searches (the interior-point QP's finite accuracy on flat input directions: the
input weight is 0.01). With 1e-2 (a relative stationarity of 1e-5 on cost gradients of order 1e3) the same
recorded final rounds end after one iteration in 203 of 260, the objective equal to 3.6e-7 relative, the plans
to a median 6e-6 (m, rad, m/s, N), and their median CPU time falls from 5.6 ms to 1.7 ms."""

QP_STEP_OPTIONS = frozenset({*SQP_QUIET, "max_iter", "tol_du", "tol_pr", "qpsol_options", "print_time"})
"""``sqpmethod`` options under which a round of one SQP iteration (``max_iter`` 1, ``qpsol`` HPIPM) is solved as
the direct QP step (:class:`murkit.control.qp_step.QpStep`): the same QP (exact Hessian), the full step. Any
other option (a Hessian approximation, a globalisation setting) keeps the rounds on ``sqpmethod``. Measured on
P7 (R = 0.01; issue 17, session 6): 0.83 of ``sqpmethod``'s CPU per round, the same step bit for bit in 98.5 %
of v2's rounds and 76 % of v1's (the rest: a line-search step shortened, or none where the guess already met
the tolerances); the final round stays on ``sqpmethod``, and the applied plans agree (decision 022)."""

LocalItem = tuple[str, Any]
"""``("cone", CameraSpec)`` or ``("distance", DistanceLimit)``: a purely local constraint."""


@dataclass(frozen=True, kw_only=True, slots=True)
class LocalSolution:
    """One solve of a local problem.

    Parameters
    ----------
    success : bool
        Whether the solve succeeded (otherwise the arrays hold the last good plan, shifted).
    status : str
        The solver's return status.
    X : (N+1, 6) predicted states ``[N, E, ψ, u, v, r]``.
    theta : (N+1, 3) consensus sequence ``[N, E, ψ]``.
    U : (N, 3) planned inputs.
    iterations : int
        Solver iterations (-1 if unknown).
    solve_time : float
        Wall time of the solve including its set-up calls, s.
    """

    success: bool
    status: str
    X: np.ndarray
    theta: np.ndarray
    U: np.ndarray
    iterations: int
    solve_time: float


class LocalSolver(Protocol):
    """What a docking agent needs from the solver of its local problem."""

    local: list[LocalItem]
    """The vehicle's purely local constraints, in global-parameter order."""

    def start(self, x_meas: np.ndarray) -> None:
        """Set the initial guess of the first sample from the measured state (6,)."""
        ...

    def next_sample(self) -> None:
        """Prepare the initial guess of a new sample (e.g. shift the previous plan)."""
        ...

    def solve(
        self, x_meas: np.ndarray, coeffs: np.ndarray, params: np.ndarray, *, final: bool = False
    ) -> LocalSolution:
        """Solve with measured state (6,), multiplier terms (N+1, 5) and global parameters.

        ``final`` marks the sample's last round (whose plan is applied).
        """
        ...


def local_items(scenario: DockingScenario, vehicle: VehicleSpec) -> list[LocalItem]:
    """The purely local constraints of a vehicle, in global-parameter order (object cones, then limits)."""
    items: list[LocalItem] = [("cone", c) for c in vehicle.cameras if c.target in scenario.objects]
    items += [("distance", d) for d in vehicle.distance_limits]
    return items


def _local_rows(items: Sequence[LocalItem], x: Any, p: Any, margin: float) -> Any:
    """Rows ``≤ 0`` of the local constraints at planar state ``x`` with global parameters ``p`` (CasADi)."""
    rows: list[Any] = []
    i = 0
    for kind, item in items:
        e = p[i : i + 2] - x[0:2]
        if kind == "cone":
            rows.append(cone_rows(x[2], item.mounting_angle, item.half_angle - margin, e))
            i += 2
        else:
            rows.append(ca.dot(e, e) - p[i + 2] ** 2)
            i += 3
    return ca.vertcat(*rows)


def _sizes(items: Sequence[LocalItem]) -> tuple[int, int]:
    """Global-parameter and path-constraint sizes of the local items."""
    n_param = sum(2 if kind == "cone" else 3 for kind, _ in items)
    n_path = sum(2 if kind == "cone" else 1 for kind, _ in items)
    return n_param, n_path


def closed_form_applies(vehicle: VehicleSpec) -> bool:
    """Whether θ can be eliminated in closed form (every P entry positive)."""
    return bool(np.all(np.asarray(vehicle.P) > 0.0))


def closed_form_theta(
    X: np.ndarray, slot: ConsensusSlot, c: np.ndarray, half_inv_P: np.ndarray
) -> np.ndarray:
    """The consensus pose of one slot eliminated in closed form, ``θ = q - P⁻¹ c / 2`` (module docstring).

    Parameters
    ----------
    X : (N+1, 6) planar states.
    slot : ConsensusSlot
        The slot (its point in the body frame, m, and heading offset, rad).
    c : (N+1, 3) the slot's multiplier term per stage (``+µ`` at an edge's tail, ``-µ`` at its head).
    half_inv_P : (3,) ``1 / (2 P)`` of the vehicle's pose weights.

    Returns
    -------
    (N+1, 3) ndarray
        θ per stage: N, E in m, heading in rad.
    """
    return np.asarray(dock_pose_np(X, slot.point, slot.offset) - np.asarray(c) * half_inv_P)


def build_local_problem(
    scenario: DockingScenario, vehicle: VehicleSpec, *, consensus: str = "states"
) -> tuple[OcpDefinition, list[LocalItem]]:
    """Build the local optimal-control problem of one vehicle (spec 05, "Local problem of vehicle i").

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec
    consensus : ``"states"`` or ``"closed-form"``
        How θ is carried (module docstring); ``"closed-form"`` needs every P entry positive.

    Returns
    -------
    ocp : OcpDefinition
        ``"states"``: state ``[x (6), θ (3)]``, input ``[u (3), w (3)]``; ``"closed-form"``: state x (6),
        input u (3); θ is 3 numbers per consensus slot (:func:`murkit.docking.target.consensus_slots`: one
        without a target, one per port pair with one). Stage parameters ``[c_p (2), c_θ (3 per slot)]``; global
        parameters: per object camera the
        object position (2), per distance limit the object position (2) and d_max (1).
    local : list
        ``("cone", camera)`` / ``("distance", limit)`` entries in global-parameter order.
    """
    local = local_items(scenario, vehicle)
    slots = consensus_slots(scenario, vehicle.name)
    if consensus == "closed-form":
        if not closed_form_applies(vehicle):
            raise ValueError(f"{vehicle.name}: closed-form consensus needs every P entry positive")
        return _closed_form_problem(scenario, vehicle, local, slots), local
    if consensus != "states":
        raise ValueError(f"unknown consensus form {consensus!r}")
    return _states_problem(scenario, vehicle, local, slots), local


def _closed_form_problem(
    scenario: DockingScenario, vehicle: VehicleSpec, local: list[LocalItem], slots: Sequence[ConsensusSlot]
) -> OcpDefinition:
    """The local problem with θ eliminated in closed form: state x (6), input u (3) (module docstring).

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec
        Every entry of its P positive.
    local : list
        The vehicle's local constraint items (:func:`local_items`).
    slots : sequence of ConsensusSlot
        The points whose poses the consensus couples (one term per slot).
    """
    s = scenario.controller
    F = planar_step(vehicle, s.dt, s.tableau)
    n_param, n_path = _sizes(local)
    inv4P = ca.DM(0.25 / np.asarray(vehicle.P))

    def state_cost(x: Any, pk: Any) -> Any:
        J = quadratic(x[3:6], vehicle.W) + ca.dot(pk[0:2], x[0:2])
        for i, slot in enumerate(slots):
            c_theta = pk[2 + NTHETA * i : 2 + NTHETA * (i + 1)]
            J = J + ca.dot(c_theta, dock_pose(x, slot.point, slot.offset)) - ca.dot(c_theta, inv4P * c_theta)
        return J

    def stage_cost(x: Any, u: Any, pk: Any, p: Any) -> Any:
        return state_cost(x, pk) + quadratic(u, vehicle.R)

    def terminal_cost(x: Any, pk: Any, p: Any) -> Any:
        return state_cost(x, pk)

    def path(x: Any, pk: Any, p: Any) -> Any:
        return _local_rows(local, x, p, s.cone_margin)

    return OcpDefinition(
        nx=NX,
        nu=NU,
        horizon=s.horizon,
        step=F,
        stage_cost=stage_cost,
        terminal_cost=terminal_cost,
        u_lo=-np.asarray(vehicle.u_max),
        u_hi=np.asarray(vehicle.u_max),
        n_stage_param=stage_param_size(len(slots)),
        n_param=n_param,
        path_constraint=path if n_path else None,
        n_path=n_path,
        name=f"dmpc_{vehicle.name}",
    )


def _states_problem(
    scenario: DockingScenario, vehicle: VehicleSpec, local: list[LocalItem], slots: Sequence[ConsensusSlot]
) -> OcpDefinition:
    """The local problem with θ carried as states: state ``[x (6), θ (3 per slot)]``, input ``[u (3), w]``.

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec
    local : list
        The vehicle's local constraint items (:func:`local_items`).
    slots : sequence of ConsensusSlot
        The points whose poses the consensus couples (three θ states per slot).
    """
    s = scenario.controller
    F = planar_step(vehicle, s.dt, s.tableau)
    n_param, n_path = _sizes(local)
    nth = NTHETA * len(slots)

    def step(z: Any, a: Any) -> Any:
        return ca.vertcat(F(z[0:NX], a[0:NU]), z[NX : NX + nth] + a[NU : NU + nth])

    def state_cost_z(z: Any, pk: Any) -> Any:
        x = z[0:NX]
        J = quadratic(x[3:6], vehicle.W) + ca.dot(pk[0:2], x[0:2])
        for i, slot in enumerate(slots):
            theta = z[NX + NTHETA * i : NX + NTHETA * (i + 1)]
            e = dock_pose(x, slot.point, slot.offset) - theta
            J = J + quadratic(e, vehicle.P) + ca.dot(pk[2 + NTHETA * i : 2 + NTHETA * (i + 1)], theta)
        return J

    def stage_cost_z(z: Any, a: Any, pk: Any, p: Any) -> Any:
        return state_cost_z(z, pk) + quadratic(a[0:NU], vehicle.R)

    def terminal_cost_z(z: Any, pk: Any, p: Any) -> Any:
        return state_cost_z(z, pk)

    def path_z(z: Any, pk: Any, p: Any) -> Any:
        return _local_rows(local, z[0:NX], p, s.cone_margin)

    inf = np.full(nth, np.inf)
    return OcpDefinition(
        nx=NX + nth,
        nu=NU + nth,
        horizon=s.horizon,
        step=step,
        stage_cost=stage_cost_z,
        terminal_cost=terminal_cost_z,
        u_lo=np.concatenate([-vehicle.u_max, -inf]),
        u_hi=np.concatenate([vehicle.u_max, inf]),
        n_stage_param=stage_param_size(len(slots)),
        n_param=n_param,
        path_constraint=path_z if n_path else None,
        n_path=n_path,
        fixed_initial=tuple(range(NX)),
        name=f"dmpc_{vehicle.name}",
    )


def make_mpc(
    ocp: OcpDefinition, settings: DmpcSettings, gauss_newton: tuple[np.ndarray, np.ndarray] | None = None
) -> MPC:
    """Build a stage-wise solver of an optimal-control problem with a scenario's solver settings.

    ``"ipopt"`` and ``"fatrop"`` pass ``solver_options`` as the plugin's sub-options; ``"sqp"`` runs
    ``sqpmethod`` + HPIPM (:data:`SQP_QUIET`) with ``solver_options`` as ``sqpmethod`` options, accepts the
    iterate at its iteration limit (real-time iteration; with ``max_iter`` 1 as the direct QP step, see
    :data:`QP_STEP_OPTIONS`) and converges the final round with
    ``final_max_iter`` iterations when given (to the stationarity :data:`FINAL_TOL_DU` unless ``solver_options``
    sets ``tol_du``), the direct QP steps with the Gauss–Newton Hessian ``gauss_newton`` (condensed, DAQP:
    :class:`~murkit.control.condensed_step.CondensedStep`) where ``settings.round_qp`` says so and it is given;
    ``"ipopt-opti-faithful"`` (meaningful only for the agents, see
    :class:`~murkit.docking.opti_faithful.OptiFaithfulSolver`) maps to IPOPT with its defaults, not expanded, not warm-started.
    """
    name = settings.solver
    if name == "ipopt-opti-faithful":
        return MPC(ocp, solver="ipopt", expand=False, solver_options={}, warm_start=False)
    if name == "sqp":
        user = dict(settings.solver_options)
        opts = {**SQP_QUIET, **user}
        qp = str(opts["qpsol"])
        opts["qpsol_options"] = {
            **QPSOL_DEFAULTS.get(qp, {"error_on_fail": False}),
            **user.get("qpsol_options", {}),
        }
        final = settings.final_max_iter
        qp_step = opts.get("max_iter") == 1 and qp == "hpipm" and set(user) <= QP_STEP_OPTIONS
        return MPC(
            ocp,
            solver="sqpmethod",
            expand=settings.expand,
            solver_options=opts,
            warm_start=settings.warm_start,
            accept_iteration_limit=True,
            refine_options=None
            if final is None
            else {"max_iter": final, "tol_du": user.get("tol_du", FINAL_TOL_DU)},
            qp_step=qp_step,
            gauss_newton=gauss_newton if qp_step and settings.round_qp == "gauss-newton" else None,
        )
    return MPC(
        ocp,
        solver=name,
        expand=settings.expand,
        solver_options=settings.solver_options,
        warm_start=settings.warm_start,
    )


def probe_solver_options(settings: DmpcSettings) -> str | None:
    """Try a scenario's solver settings on a one-step problem; the solver's complaint, or None if accepted.

    The options reach CasADi / IPOPT / fatrop through :func:`make_mpc`, as the agents' do, so an unknown name,
    a wrong type or an out-of-range value shows here rather than when a run starts.
    """
    probe = OcpDefinition(
        nx=1,
        nu=1,
        horizon=1,
        step=lambda x, u: x + u,
        stage_cost=lambda x, u, pk, p: x * x + u * u,
        terminal_cost=lambda x, pk, p: x * x,
        u_lo=np.array([-1.0]),
        u_hi=np.array([1.0]),
        name="probe",
    )
    try:
        status = make_mpc(probe, settings).solve(np.array([0.5])).status
    except RuntimeError as err:
        status = f"exception: {err}"
    if not (status.startswith("exception") or status == "Invalid_Option"):
        return None
    lines = [ln.strip() for ln in status.removeprefix("exception: ").strip().splitlines() if ln.strip()]
    words = ("nknown option", "not supported", "No such", "mismatch", "Invalid")
    telling = [ln for ln in lines if any(w in ln for w in words)]
    return (telling or lines[-1:] or [status])[0]


class StageWiseSolver:
    """The stage-wise transcription of a vehicle's local problem on :class:`~murkit.control.mpc.MPC`.

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec
    """

    def __init__(self, scenario: DockingScenario, vehicle: VehicleSpec) -> None:
        settings = scenario.controller
        self.vehicle = vehicle
        self.horizon = settings.horizon
        self.consensus = settings.consensus
        if self.consensus == "closed-form" and not closed_form_applies(vehicle):
            self.consensus = "states"
        ocp, self.local = build_local_problem(scenario, vehicle, consensus=self.consensus)
        self.slots = consensus_slots(scenario, vehicle.name)
        gauss_newton = None
        if self.consensus == "closed-form":  # the cost's least-squares part: ν'Wν and u'Ru (θ eliminated)
            gauss_newton = (np.r_[0.0, 0.0, 0.0, 2.0 * np.asarray(vehicle.W)], 2.0 * np.asarray(vehicle.R))
        self.mpc = make_mpc(ocp, settings, gauss_newton)
        self._half_inv_P = 0.5 / np.where(np.asarray(vehicle.P) > 0.0, vehicle.P, 1.0)
        self._coeffs = np.zeros((self.horizon + 1, stage_param_size(len(self.slots))))

    def start(self, x_meas: np.ndarray) -> None:
        """Initial guess: the measured state held over the horizon, θ at the dock pose, zero inputs."""
        N = self.horizon
        X = np.tile(x_meas, (N + 1, 1))
        if self.consensus == "states":
            theta0 = np.concatenate([dock_pose_np(x_meas, sl.point, sl.offset) for sl in self.slots])
            self.mpc.set_guess(
                np.concatenate([X, np.tile(theta0, (N + 1, 1))], axis=1),
                np.zeros((N, NU + theta0.size)),
            )
        else:
            self.mpc.set_guess(X, np.zeros((N, NU)))

    def next_sample(self) -> None:
        """Shift the primal and dual guesses one stage (receding horizon)."""
        self.mpc.shift()

    def _split(self, Z: np.ndarray, A: np.ndarray, coeffs: np.ndarray) -> tuple[np.ndarray, ...]:
        X = np.array(Z[:, 0:NX])
        nth = NTHETA * len(self.slots)
        if self.consensus == "states":
            return X, np.array(Z[:, NX : NX + nth]), np.array(A[:, 0:NU])
        theta = np.concatenate(
            [
                closed_form_theta(X, sl, coeffs[:, 2 + NTHETA * i : 2 + NTHETA * (i + 1)], self._half_inv_P)
                for i, sl in enumerate(self.slots)
            ],
            axis=1,
        )
        return X, theta, np.array(A[:, 0:NU])

    def solve(
        self, x_meas: np.ndarray, coeffs: np.ndarray, params: np.ndarray, *, final: bool = False
    ) -> LocalSolution:
        """Solve once from the current guess (see :meth:`murkit.control.mpc.MPC.solve`).

        ``final``: the sample's last round, solved with the refining solver when there is one
        (``final_max_iter``).
        """
        t0 = time.perf_counter()
        nth = NTHETA * len(self.slots)
        z0 = x_meas if self.consensus == "closed-form" else np.concatenate([x_meas, np.zeros(nth)])
        sol = self.mpc.solve(z0, coeffs, params, refine=final)
        if sol.success:
            self._coeffs = np.array(coeffs)
            X, theta, U = self._split(sol.x, sol.u, coeffs)
        else:  # the last good plan (shifted), with the multiplier terms it was made with
            Zg, Ag = self.mpc.guess()
            X, theta, U = self._split(Zg, Ag, self._coeffs)
        return LocalSolution(
            success=sol.success,
            status=sol.status,
            X=X,
            theta=theta,
            U=U,
            iterations=sol.iterations,
            solve_time=time.perf_counter() - t0,
        )


def make_local_solver(scenario: DockingScenario, vehicle: VehicleSpec) -> LocalSolver:
    """The local solver the scenario's ``controller.solver`` names (see :class:`DmpcSettings`)."""
    if scenario.controller.solver == "ipopt-opti-faithful":
        from murkit.docking.opti_faithful import OptiFaithfulSolver

        return OptiFaithfulSolver(scenario, vehicle)
    return StageWiseSolver(scenario, vehicle)
