"""The per-vehicle agent of the distributed docking MPC (spec 05, "The docking controller of the source").

Each :class:`DockingAgent` owns its local problem and its copies of the multipliers of the constraints it
takes part in; it knows nothing about how messages travel (see :mod:`murkit.docking.transport`), so the
in-process coordinator and a process-per-vehicle transport drive the same class. One sample is

``begin_sample(x)`` → L × (``solve_round()`` → exchange messages → ``receive(inbox)``) → ``end_sample()``.

Local problem of vehicle i (spec 05): over its states X_i, inputs U_i and consensus sequence Θ_i minimise
``Σ_{k=0}^{N} [ l_i + Σ_{j∈N_i} (λ_jiᵀ A_ji - λ_ijᵀ A_ij) x_i + Σ_{e∈E_i} µ_eᵀ A_e θ_i ]``, with
``l_i = (η_i - θ_i)ᵀ P (η_i - θ_i) + ν_iᵀ W ν_i + u_iᵀ R u_i`` (no input term at k = N), subject to the
RK4 planar dynamics, ``|u| ≤ u_max`` and the purely local constraints: the cone on every inspected object
(exact in the vehicle's own heading) and ``|p_O - p_i|² ≤ d_max²``. How it is transcribed and solved (θ as
extra states or eliminated in closed form; IPOPT, fatrop, SQP, or the source's Opti configuration) is the
business of :mod:`murkit.docking.local_solvers`, chosen by ``controller.solver`` and
``controller.consensus``.

Coupled cones (a camera of i on vehicle j) use the heading of the camera's owner fixed along its latest
prediction, ``A_ij = A(ψ̄_i + φ, α - margin)``, so they are linear in the positions. ``ψ̄`` is the owner's
heading in its latest message (after round r) and, at the start of a sample, that prediction shifted one step;
both ends of a link hold the same data, so their multiplier copies stay identical. Multiplier updates after
every round (projected sub-gradient):
``λ_ij ← max(0, λ_ij + κ A_ij (p*_j - p*_i))``, ``µ_e ← µ_e + γ (θ*_tail - θ*_head)``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from murkit.control.mpc import MPC, Fallback, PlanFallback
from murkit.docking.clearance import CoupledClearance, make_clearances
from murkit.docking.cones import cone_matrices
from murkit.docking.local_solvers import (
    LocalSolution,
    StageWiseSolver,
    make_local_solver,
)
from murkit.docking.local_solvers import build_local_problem as build_local_problem
from murkit.docking.local_solvers import make_mpc as make_mpc
from murkit.docking.message import FLOAT_BITS, AgentMessage
from murkit.docking.model import NTHETA, NU, NX
from murkit.docking.neighbour_consensus import neighbour_consensus
from murkit.docking.setup import CameraSpec, DockingScenario
from murkit.docking.target import active_pairs, consensus_links, consensus_slots, pair_levels

__all__ = [
    "FLOAT_BITS",
    "NTHETA",
    "NU",
    "NX",
    "AgentMessage",
    "AgentStep",
    "ConsensusEdge",
    "CoupledCone",
    "DockingAgent",
    "build_local_problem",
    "make_mpc",
]


@dataclass(kw_only=True, slots=True)
class CoupledCone:
    """A camera of ``owner`` on vehicle ``target``: its multipliers and the owner's fixed heading profile.

    Parameters
    ----------
    owner, target : str
    camera : CameraSpec
    alpha : float
        Half-angle used in the constraint (field of view minus the safety margin), rad.
    lam : (N, 2) multipliers ``λ`` of the two half-planes at stages k = 1 … N (>= 0).
    heading : (N+1,) owner's predicted heading ψ̄ the cone is linearised about, rad.
    lam_hat : (N, 2), optional
        The point the local problems are solved at this round: ``lam`` for the sub-gradient method, the
        extrapolated point for Nesterov's; None means ``lam``.
    """

    owner: str
    target: str
    camera: CameraSpec
    alpha: float
    lam: np.ndarray
    heading: np.ndarray
    lam_hat: np.ndarray | None = None
    since_restart: float = 0.0
    _matrices_of: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @property
    def lam_point(self) -> np.ndarray:
        """Multipliers the local problems use this round."""
        return self.lam if self.lam_hat is None else self.lam_hat

    @property
    def key(self) -> str:
        """``owner.camera`` name."""
        return f"{self.owner}.{self.camera.name}"

    def matrices(self) -> np.ndarray:
        """``A_k`` (N, 2, 2) at stages k = 1 … N, read-only.

        Kept while ``heading`` is the same array (a round's update and the next round's stage terms share it).
        """
        if self._matrices_of is None or self._matrices_of[0] is not self.heading:
            A = cone_matrices(self.heading[1:] + self.camera.mounting_angle, self.alpha)
            A.flags.writeable = False
            self._matrices_of = (self.heading, A)
        return self._matrices_of[1]


@dataclass(kw_only=True, slots=True)
class ConsensusEdge:
    """A consensus edge ``θ_tail[tail_slot] = θ_head[head_slot]`` and its multipliers ``µ`` (N+1, 3).

    ``mu_hat``: the round's solve point (None: ``mu``), as ``lam_hat`` of :class:`CoupledCone`. The slots say
    which of each end's consensus poses the edge couples (0 without a target morphology). An edge that is not
    ``active`` yet (a later level of a target's sequence) keeps ``µ = 0``: its ports exert no pull.
    """

    index: int
    tail: str
    head: str
    mu: np.ndarray
    mu_hat: np.ndarray | None = None
    since_restart: float = 0.0
    tail_slot: int = 0
    head_slot: int = 0
    active: bool = True

    def columns(self, vehicle: str) -> slice:
        """Columns of ``vehicle``'s consensus sequence (N+1, 3 S) that this edge couples."""
        slot = self.tail_slot if vehicle == self.tail else self.head_slot
        return slice(NTHETA * slot, NTHETA * (slot + 1))

    @property
    def mu_point(self) -> np.ndarray:
        """Multipliers the local problems use this round."""
        return self.mu if self.mu_hat is None else self.mu_hat

    @property
    def key(self) -> str:
        """``tail-head`` name."""
        return f"{self.tail}-{self.head}"


@dataclass(frozen=True, kw_only=True, slots=True)
class AgentStep:
    """What one agent did in one sample.

    Parameters
    ----------
    u : (3,) applied input (N, N, N m).
    fallback : Fallback
    X : (N+1, 6) final predicted states.
    theta : (N+1, 3) final consensus sequence.
    solve_times : (L,) wall time of each round's local solve, s.
    successes : (L,) whether each round's solve succeeded.
    iterations : (L,) solver iterations per round.
    compute_time : float
        Wall time this agent spent computing in the sample, s: ``begin_sample``, every ``solve_round`` and
        ``receive`` (solves and multiplier updates), ``end_sample``; waiting for messages is not included.
    compute_cpu_time : float
        The same span in CPU time of the process, s (equal to ``compute_time`` on an otherwise idle core; on a
        shared machine it is what the agent itself consumed).
    failure_statuses : tuple of str
        The solver's return status of each failed solve in the sample (e.g. ``"Diverging_Iterates"``,
        ``"Infeasible_Problem_Detected"``), in round order.
    rejected_messages : int
        Neighbour messages of the sample refused as unusable (non-finite numbers, wrong shape, wrong sender,
        sample or round): each is treated as not received (see :meth:`DockingAgent.receive`).
    """

    u: np.ndarray
    fallback: Fallback
    X: np.ndarray
    theta: np.ndarray
    solve_times: np.ndarray
    successes: np.ndarray
    iterations: np.ndarray
    compute_time: float = 0.0
    compute_cpu_time: float = 0.0
    failure_statuses: tuple[str, ...] = ()
    rejected_messages: int = 0


@dataclass(kw_only=True, slots=True)
class _SampleState:
    x_meas: np.ndarray
    sample: int
    round: int = 0
    X: np.ndarray = field(default_factory=lambda: np.zeros((0, NX)))
    theta: np.ndarray = field(default_factory=lambda: np.zeros((0, NTHETA)))
    u_plan: np.ndarray | None = None
    solve_times: list[float] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    failure_statuses: list[str] = field(default_factory=list)
    rejected: int = 0
    converged: bool = False
    """The last round's update met the early-stop test (:attr:`DmpcSettings.stop_gap`): the next is final."""
    finished: bool = False
    """The sample's final round has been solved."""
    compute_time: float = 0.0
    compute_cpu_time: float = 0.0

    def charge(self, wall0: float, cpu0: float) -> None:
        """Add the wall and CPU time since ``(wall0, cpu0)`` to the sample's compute time."""
        self.compute_time += time.perf_counter() - wall0
        self.compute_cpu_time += time.process_time() - cpu0


def _shift_rows(a: np.ndarray) -> np.ndarray:
    """Shift a stage-indexed array one stage forward, repeating the last row."""
    return np.concatenate([a[1:], a[-1:]], axis=0)


class DockingAgent:
    """One vehicle of the distributed docking MPC: local problem and multiplier state (spec 05).

    Parameters
    ----------
    scenario : DockingScenario
        The whole problem (the agent reads its own vehicle, its links and the cameras it takes part in; the
        local solver and the multiplier update follow ``scenario.controller``).
    name : str
        This vehicle's name.

    Attributes
    ----------
    solver : LocalSolver
        The solver of the local problem (:mod:`murkit.docking.local_solvers`).
    mpc : MPC or None
        The stage-wise solver's :class:`~murkit.control.mpc.MPC` (None for the Opti baseline).
    """

    def __init__(self, scenario: DockingScenario, name: str) -> None:
        self.name = name
        self.vehicle = scenario.vehicle(name)
        self.settings = scenario.controller
        self.horizon = self.settings.horizon
        N = self.horizon
        self.solver = make_local_solver(scenario, self.vehicle)
        self.mpc: MPC | None = self.solver.mpc if isinstance(self.solver, StageWiseSolver) else None
        self._local = self.solver.local
        self._nesterov = self.settings.multiplier_update == "nesterov"
        self._objects = scenario.objects
        self._global = self._global_params()
        graph = scenario.graph
        self.neighbours = graph.neighbours(name)
        self.cones: list[CoupledCone] = []
        for v, cam in scenario.cameras():
            if cam.target in scenario.objects:
                continue
            if name in (v.name, cam.target):
                self.cones.append(
                    CoupledCone(
                        owner=v.name,
                        target=cam.target,
                        camera=cam,
                        alpha=cam.half_angle - self.settings.cone_margin,
                        lam=np.zeros((N, 2)),
                        heading=np.full(N + 1, v.x0[2]),
                    )
                )
        self.edges = [
            ConsensusEdge(
                index=link.index,
                tail=link.tail,
                head=link.head,
                mu=np.zeros((N + 1, NTHETA)),
                tail_slot=link.tail_slot,
                head_slot=link.head_slot,
            )
            for link in consensus_links(scenario)
            if name in (link.tail, link.head)
        ]
        self.clearances: list[CoupledClearance] = make_clearances(scenario, name)
        if scenario.sequence == "tree":
            self.set_active_edges(active_pairs(pair_levels(scenario), set()))
        self._theta_width = {v: NTHETA * len(consensus_slots(scenario, v)) for v in scenario.vehicle_names()}
        self._fallback = PlanFallback(NU)
        self.stale_gain: Callable[[float], float] | None = None
        """Factor on the multiplier step for a neighbour's data of a given age, s (None: always 1)."""
        self.consensus_from_pose = False
        """Rebuild a neighbour's θ from its pose and this agent's µ (:mod:`murkit.docking.neighbour_consensus`)."""
        self._rebuild = neighbour_consensus(scenario, name)
        self._sample: _SampleState | None = None
        self._n_samples = 0

    def _global_params(self) -> np.ndarray:
        out: list[float] = []
        for kind, item in self._local:
            out.extend(self._objects[item.target])
            if kind == "distance":
                out.append(item.d_max)
        return np.asarray(out, dtype=float)

    def set_active_edges(self, indices: set[int]) -> None:
        """Negotiate the consensus edges of these indices (a target's sequence); the others keep µ = 0."""
        for edge in self.edges:
            edge.active = edge.index in indices

    def set_object(self, name: str, position: np.ndarray) -> None:
        """Move an object the local constraints refer to (N, E; m), e.g. a drifting inspection target."""
        self._objects = {**self._objects, name: np.asarray(position, dtype=float).reshape(2)}
        self._global = self._global_params()

    def set_distance_limit(self, target: str, d_max: float) -> None:
        """Change ``d_max`` (m) of this vehicle's distance limit to ``target``."""
        local = []
        for kind, item in self._local:
            if kind == "distance" and item.target == target:
                item = type(item)(target=target, d_max=d_max)
            local.append((kind, item))
        self._local = local
        self._global = self._global_params()

    # -- one sample ------------------------------------------------------------------------------------------
    def begin_sample(self, x_meas: np.ndarray, sample: int) -> None:
        """Start a sample from the measured state ``x_meas`` (6,): shift plans, headings and multipliers."""
        t0, c0 = time.perf_counter(), time.process_time()
        x_meas = np.asarray(x_meas, dtype=float).reshape(NX)
        N = self.horizon
        if self._n_samples == 0:
            self.solver.start(x_meas)
            for cone in self.cones:
                if cone.owner == self.name:
                    cone.heading = np.full(N + 1, x_meas[2])
        else:
            self.solver.next_sample()
            for cone in self.cones:
                cone.heading = _shift_rows(cone.heading)
                if self.settings.shift_multipliers:
                    cone.lam = _shift_rows(cone.lam)
            for clr in self.clearances:
                clr.normal = _shift_rows(clr.normal)
                if self.settings.shift_multipliers:
                    clr.lam = _shift_rows(clr.lam)
            if self.settings.shift_multipliers:
                for edge in self.edges:
                    edge.mu = _shift_rows(edge.mu)
        for cone in self.cones:  # restart the momentum: the first round solves at the carried iterate
            cone.lam_hat, cone.since_restart = None, 0.0
        for edge in self.edges:
            edge.mu_hat, edge.since_restart = None, 0.0
        for clr in self.clearances:
            clr.lam_hat, clr.since_restart = None, 0.0
        self._n_samples += 1
        self._sample = _SampleState(x_meas=x_meas, sample=sample)
        self._sample.charge(t0, c0)

    def stage_coefficients(self) -> np.ndarray:
        """Linear multiplier terms ``[c_p (2), c_θ (3 S)]`` per stage, (N+1, 2 + 3 S), from the multipliers.

        ``c_p = Σ_{cameras of i on j} -A_ijᵀ λ_ij + Σ_{cameras of j on i} A_jiᵀ λ_ji`` plus the clearance
        terms (:mod:`murkit.docking.clearance`) at k = 1 … N and, per consensus slot s,
        ``c_θ,s = Σ_{e∈E_i on s} sign(i, e) µ_e`` at k = 0 … N (spec 05, local problem), with λ and µ at the
        round's solve point (the extrapolated point under Nesterov's update).
        """
        N = self.horizon
        c = np.zeros((N + 1, 2 + self._theta_width[self.name]))
        for cone in self.cones:
            sign = -1.0 if cone.owner == self.name else 1.0
            c[1:, 0:2] += sign * np.einsum("kij,ki->kj", cone.matrices(), cone.lam_point)
        for clr in self.clearances:
            c[1:, 0:2] += clr.position_terms(self.name)
        for edge in self.edges:
            cols = edge.columns(self.name)
            c[:, 2 + cols.start : 2 + cols.stop] += (1.0 if edge.tail == self.name else -1.0) * edge.mu_point
        return c

    def solve_round(self, final: bool | None = None) -> AgentMessage:
        """Solve the local problem with the current multipliers and return the message to broadcast.

        Parameters
        ----------
        final : bool, optional
            Whether this is the sample's last round (its plan is applied); by default the round numbered
            ``rounds - 1``, or the round after an update that met the early-stop test
            (:attr:`~murkit.docking.setup.DmpcSettings.stop_gap`). A coordinator that stops early (real-time
            guard) says so, so the last round run gets the final solve (``final_max_iter``).
        """
        t0, c0 = time.perf_counter(), time.process_time()
        st = self._require_sample()
        if final is None:
            final = st.round == self.settings.rounds - 1 or st.converged
        last = st.finished = final
        sol: LocalSolution = self.solver.solve(st.x_meas, self.stage_coefficients(), self._global, final=last)
        if sol.success:
            st.u_plan = sol.U
        st.X = sol.X
        st.theta = sol.theta
        st.solve_times.append(sol.solve_time)
        st.successes.append(sol.success)
        st.iterations.append(sol.iterations)
        if not sol.success:
            st.failure_statuses.append(sol.status)
        for cone in self.cones:
            if cone.owner == self.name:
                cone.heading = st.X[:, 2].copy()
        msg = AgentMessage(
            sender=self.name, sample=st.sample, round=st.round, X=st.X, theta=st.theta, success=sol.success
        )
        st.round += 1
        st.charge(t0, c0)
        return msg

    def receive(self, inbox: dict[str, AgentMessage]) -> None:
        """Take the neighbours' messages of this round and update the multipliers (spec 05).

        Parameters
        ----------
        inbox : dict neighbour name -> AgentMessage
            A missing neighbour leaves the multipliers of its constraints unchanged this round. So does an
            unusable message (see :meth:`message_problem`): it is counted in the sample's
            ``rejected_messages`` and reported on stderr, and never reaches the multipliers, so one NaN from a
            neighbour cannot poison every later solve. A message of an earlier sample (already shifted to
            this one) steps the multipliers that use it by ``stale_gain(age)`` (0: frozen).
        """
        t0, c0 = time.perf_counter(), time.process_time()
        st = self._require_sample()
        plans: dict[str, tuple[np.ndarray, np.ndarray]] = {self.name: (st.X, st.theta)}
        gains: dict[str, float] = {}
        fresh = 0
        for sender, msg in inbox.items():
            problem = self.message_problem(sender, msg, st.sample)
            if problem is not None:
                st.rejected += 1
                sys.stderr.write(
                    f"agent {self.name}: ignored the message from {sender} (sample {st.sample}, round "
                    f"{st.round - 1}): {problem}\n"
                )
                continue
            plans[sender] = (np.asarray(msg.X, dtype=float), np.asarray(msg.theta, dtype=float))
            fresh += msg.sample == st.sample and msg.round == st.round - 1
            if self.stale_gain is not None:
                gains[sender] = self.stale_gain((st.sample - msg.sample) * self.settings.dt)
        kappa, gamma = self.settings.kappa, self.settings.gamma
        step = gap = 0.0  # the largest line-of-sight / clearance multiplier step and consensus gap
        for cone in self.cones:
            g = min(gains.get(cone.owner, 1.0), gains.get(cone.target, 1.0))
            if cone.owner not in plans or cone.target not in plans or g == 0.0:
                continue
            X_o, X_t = plans[cone.owner][0], plans[cone.target][0]
            if cone.owner != self.name:  # an own camera's heading is already this round's (solve_round)
                cone.heading = X_o[:, 2].copy()
            residual = np.einsum("kij,kj->ki", cone.matrices(), X_t[1:, 0:2] - X_o[1:, 0:2])
            point = cone.lam_point
            new = np.maximum(0.0, point + g * kappa * residual)
            if self._nesterov:
                beta, cone.since_restart = self._momentum(new - point, new - cone.lam, cone.since_restart)
                cone.lam_hat = np.maximum(0.0, new + beta * (new - cone.lam))
            step = max(step, float(np.max(np.abs(new - cone.lam))))
            cone.lam = new
        step = max(step, self._update_clearances(plans, kappa, gains))
        for edge in self.edges:
            g = min(gains.get(edge.tail, 1.0), gains.get(edge.head, 1.0))
            if edge.tail not in plans or edge.head not in plans or not edge.active or g == 0.0:
                continue
            point = edge.mu_point
            theta = {v: plans[v][1][:, edge.columns(v)] for v in (edge.tail, edge.head)}
            other = edge.head if edge.tail == self.name else edge.tail
            if self.consensus_from_pose and edge.index in self._rebuild:
                theta[other] = self._rebuild[edge.index].theta(plans[other][0], point)
            diff = theta[edge.tail] - theta[edge.head]
            gap = max(gap, float(np.max(np.abs(diff))))
            new_mu = point + g * gamma * diff
            if self._nesterov:
                beta, edge.since_restart = self._momentum(
                    new_mu - point, new_mu - edge.mu, edge.since_restart
                )
                edge.mu_hat = new_mu + beta * (new_mu - edge.mu)
            edge.mu = new_mu
        tol = self.settings.stop_gap
        st.converged = (
            tol is not None
            and fresh == len(self.neighbours)
            and gap <= tol
            and step <= self.settings.stop_step
        )
        st.charge(t0, c0)

    def _update_clearances(
        self, plans: dict[str, tuple[np.ndarray, np.ndarray]], kappa: float, gains: dict[str, float]
    ) -> float:
        """Projected sub-gradient (or Nesterov) step of the clearance multipliers on the round's plans.

        Returns the largest change of a multiplier (0 without clearances).
        """
        step = 0.0
        for clr in self.clearances:
            g = min(gains.get(clr.a, 1.0), gains.get(clr.b, 1.0))
            if clr.a not in plans or clr.b not in plans or g == 0.0:
                continue
            X_a, X_b = plans[clr.a][0], plans[clr.b][0]
            clr.set_normal(X_a, X_b)
            point = clr.lam_point
            new = np.maximum(0.0, point + g * kappa * clr.residual(X_a, X_b))
            if self._nesterov:
                beta, clr.since_restart = self._momentum(new - point, new - clr.lam, clr.since_restart)
                clr.lam_hat = np.maximum(0.0, new + beta * (new - clr.lam))
            step = max(step, float(np.max(np.abs(new - clr.lam))))
            clr.lam = new
        return step

    @property
    def sample_finished(self) -> bool:
        """Whether this sample's final round has been solved (the cap, the coordinator's word or the early stop)."""
        return self._sample is not None and self._sample.finished

    @property
    def negotiation_converged(self) -> bool:
        """Whether the last multiplier update met the early-stop test (the next round is the final one)."""
        return self._sample is not None and self._sample.converged

    def message_problem(self, sender: str, msg: AgentMessage, sample: int | None = None) -> str | None:
        """Why a neighbour's message cannot be used, or None when it can.

        A usable message comes from a neighbour under its own name, belongs to ``sample`` (when given) or an
        earlier one (a shifted old plan), and carries an (N+1, 6) state and an (N+1, 3) consensus sequence of
        finite numbers.
        """
        if sender not in self.neighbours or msg.sender != sender:
            return f"sender {msg.sender!r} is not the neighbour {sender!r} of {self.name!r}"
        if sample is not None and msg.sample > sample:
            return f"it belongs to the future sample {msg.sample}"
        N = self.horizon
        X, theta = np.asarray(msg.X), np.asarray(msg.theta)
        width = self._theta_width.get(sender, NTHETA)
        if X.shape != (N + 1, NX) or theta.shape != (N + 1, width):
            return f"shapes {X.shape} and {theta.shape} instead of {(N + 1, NX)} and {(N + 1, width)}"
        if not (np.issubdtype(X.dtype, np.number) and np.issubdtype(theta.dtype, np.number)):
            return "the trajectories are not numbers"
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(theta))):
            return "non-finite numbers (NaN or infinity) in the predicted trajectory or consensus sequence"
        return None

    @staticmethod
    def _momentum(step: np.ndarray, change: np.ndarray, since: float) -> tuple[float, float]:
        """Nesterov weight of one multiplier block and its updated restart counter.

        :func:`murkit.control.dual_decomposition.nesterov_weights` for one block, in scalars: the weight
        ``s / (s + 3)``, restarted (``s = 0``) where the step opposes the momentum.
        """
        s = 0.0 if float(np.sum(step * change)) < 0.0 else since
        return s / (s + 3.0), s + 1.0

    def end_sample(self) -> AgentStep:
        """Finish the sample: the input of the last successful round, else the fallback (never raises)."""
        t0, c0 = time.perf_counter(), time.process_time()
        st = self._require_sample()
        if st.u_plan is not None:
            u, kind = self._fallback.accept(st.u_plan), Fallback.NONE
        else:
            u, kind = self._fallback.next()
        self._sample = None
        return AgentStep(
            u=u,
            fallback=kind,
            X=st.X,
            theta=st.theta,
            solve_times=np.asarray(st.solve_times),
            successes=np.asarray(st.successes, dtype=bool),
            iterations=np.asarray(st.iterations, dtype=int),
            compute_time=st.compute_time + time.perf_counter() - t0,
            compute_cpu_time=st.compute_cpu_time + time.process_time() - c0,
            failure_statuses=tuple(st.failure_statuses),
            rejected_messages=st.rejected,
        )

    def _require_sample(self) -> _SampleState:
        if self._sample is None:
            raise RuntimeError("begin_sample() must be called first")
        return self._sample
