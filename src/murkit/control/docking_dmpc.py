"""The per-vehicle agent of the distributed docking MPC (spec 05, "The docking controller of the source").

Each :class:`DockingAgent` owns its local problem and its copies of the multipliers of the constraints it
takes part in; it knows nothing about how messages travel (see :mod:`murkit.control.transport`), so the
in-process coordinator and a process-per-vehicle transport drive the same class. One sample is

``begin_sample(x)`` → L × (``solve_round()`` → exchange messages → ``receive(inbox)``) → ``end_sample()``.

Local problem of vehicle i (spec 05): over its states X_i, inputs U_i and consensus sequence Θ_i minimise
``Σ_{k=0}^{N} [ l_i + Σ_{j∈N_i} (λ_jiᵀ A_ji - λ_ijᵀ A_ij) x_i + Σ_{e∈E_i} µ_eᵀ A_e θ_i ]``, with
``l_i = (η_i - θ_i)ᵀ P (η_i - θ_i) + ν_iᵀ W ν_i + u_iᵀ R u_i`` (no input term at k = N), subject to the
RK4 planar dynamics, ``|u| ≤ u_max`` and the purely local constraints: the cone on every inspected object
(exact in the vehicle's own heading) and ``|p_O - p_i|² ≤ d_max²``. The consensus sequence is carried as
three extra states ``θ_{k+1} = θ_k + w_k`` with a free increment ``w_k`` and a free ``θ_0``, an exact
reformulation that keeps the problem in stage-wise optimal-control form.

Coupled cones (a camera of i on vehicle j) use the heading of the camera's owner fixed along its latest
prediction, ``A_ij = A(ψ̄_i + φ, α - margin)``, so they are linear in the positions. ``ψ̄`` is the owner's
heading in its latest message (after round r) and, at the start of a sample, that prediction shifted one step;
both ends of a link hold the same data, so their multiplier copies stay identical. Multiplier updates after
every round (projected sub-gradient):
``λ_ij ← max(0, λ_ij + κ A_ij (p*_j - p*_i))``, ``µ_e ← µ_e + γ (θ*_tail - θ*_head)``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from murkit.control.cones import cone_matrices
from murkit.control.docking_model import cone_rows, dock_pose, dock_pose_np, planar_step, quadratic
from murkit.control.docking_setup import CameraSpec, DmpcSettings, DockingScenario, VehicleSpec
from murkit.control.mpc import MPC, Fallback, OcpDefinition, PlanFallback

NX = 6
"""Planar state size ``[N, E, ψ, u, v, r]``."""
NU = 3
"""Planar input size ``[X, Y, N]``."""
NTHETA = 3
"""Consensus pose size ``[N, E, ψ]``."""
FLOAT_BITS = 64
"""Bits per transmitted number (IEEE float64)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class AgentMessage:
    """What a vehicle broadcasts to its neighbours after a local solve (spec 05, "Communication").

    Parameters
    ----------
    sender : str
    sample, round : int
        Sample index and negotiation round the message belongs to.
    X : (N+1, 6) predicted state trajectory ``[N, E, ψ, u, v, r]``.
    theta : (N+1, 3) consensus sequence ``[N, E, ψ]``.
    success : bool
        Whether the local solve succeeded (otherwise X and theta are the sender's previous plan).
    """

    sender: str
    sample: int
    round: int
    X: np.ndarray
    theta: np.ndarray
    success: bool = True

    VERSION: ClassVar[int] = 1
    """Format version of :meth:`to_bytes`."""

    def payload(self) -> np.ndarray:
        """Return the transmitted numbers: X then theta, row-major, float64."""
        return np.concatenate([np.ravel(self.X), np.ravel(self.theta)]).astype(np.float64)

    @property
    def payload_bits(self) -> int:
        """Size of the payload in bits (numbers x 64); the small header is not counted."""
        return int(self.X.size + self.theta.size) * FLOAT_BITS

    def to_bytes(self) -> bytes:
        """Serialise: a versioned header (sender, sample, round, success, horizon) and the float64 payload."""
        name = self.sender.encode("utf-8")
        header = struct.pack(
            "<BHIIBI", self.VERSION, len(name), self.sample, self.round, int(self.success), self.X.shape[0]
        )
        return header + name + self.payload().tobytes()

    @classmethod
    def from_bytes(cls, data: bytes) -> AgentMessage:
        """Inverse of :meth:`to_bytes`."""
        head = struct.calcsize("<BHIIBI")
        version, n_name, sample, rnd, success, n1 = struct.unpack("<BHIIBI", data[:head])
        if version != cls.VERSION:
            raise ValueError(f"unsupported message version {version}")
        sender = data[head : head + n_name].decode("utf-8")
        values = np.frombuffer(data[head + n_name :], dtype=np.float64)
        X = values[: n1 * NX].reshape(n1, NX).copy()
        theta = values[n1 * NX :].reshape(n1, NTHETA).copy()
        return cls(sender=sender, sample=sample, round=rnd, X=X, theta=theta, success=bool(success))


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
    """

    owner: str
    target: str
    camera: CameraSpec
    alpha: float
    lam: np.ndarray
    heading: np.ndarray

    @property
    def key(self) -> str:
        """``owner.camera`` name."""
        return f"{self.owner}.{self.camera.name}"

    def matrices(self) -> np.ndarray:
        """``A_k`` (N, 2, 2) at stages k = 1 … N."""
        return cone_matrices(self.heading[1:] + self.camera.mounting_angle, self.alpha)


@dataclass(kw_only=True, slots=True)
class ConsensusEdge:
    """A consensus edge ``θ_tail = θ_head`` and its multipliers ``µ`` (N+1, 3)."""

    index: int
    tail: str
    head: str
    mu: np.ndarray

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
    """

    u: np.ndarray
    fallback: Fallback
    X: np.ndarray
    theta: np.ndarray
    solve_times: np.ndarray
    successes: np.ndarray
    iterations: np.ndarray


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


def build_local_problem(scenario: DockingScenario, vehicle: VehicleSpec) -> tuple[OcpDefinition, list[Any]]:
    """Build the local optimal-control problem of one vehicle (spec 05, "Local problem of vehicle i").

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec

    Returns
    -------
    ocp : OcpDefinition
        State ``[x (6), θ (3)]``, input ``[u (3), w (3)]``, stage parameters ``[c_p (2), c_θ (3)]`` (the
        linear multiplier terms on position and consensus), global parameters: per object camera the object
        position (2), per distance limit the object position (2) and d_max (1).
    local : list
        ``("cone", camera)`` / ``("distance", limit)`` entries in global-parameter order.
    """
    s = scenario.controller
    F = planar_step(vehicle, s.dt, s.tableau)
    local: list[Any] = [("cone", c) for c in vehicle.cameras if c.target in scenario.objects]
    local += [("distance", d) for d in vehicle.distance_limits]
    n_param = sum(2 if kind == "cone" else 3 for kind, _ in local)
    n_path = sum(2 if kind == "cone" else 1 for kind, _ in local)

    def step(z: Any, a: Any) -> Any:
        return ca.vertcat(F(z[0:NX], a[0:NU]), z[NX : NX + NTHETA] + a[NU : NU + NTHETA])

    def state_cost(z: Any, pk: Any) -> Any:
        x, theta = z[0:NX], z[NX : NX + NTHETA]
        e = dock_pose(x, vehicle.dock_point) - theta
        return (
            quadratic(e, vehicle.P)
            + quadratic(x[3:6], vehicle.W)
            + ca.dot(pk[0:2], x[0:2])
            + ca.dot(pk[2:5], theta)
        )

    def stage_cost(z: Any, a: Any, pk: Any, p: Any) -> Any:
        return state_cost(z, pk) + quadratic(a[0:NU], vehicle.R)

    def terminal_cost(z: Any, pk: Any, p: Any) -> Any:
        return state_cost(z, pk)

    def path(z: Any, pk: Any, p: Any) -> Any:
        rows: list[Any] = []
        i = 0
        for kind, item in local:
            if kind == "cone":
                e = p[i : i + 2] - z[0:2]
                rows.append(cone_rows(z[2], item.mounting_angle, item.half_angle - s.cone_margin, e))
                i += 2
            else:
                e = p[i : i + 2] - z[0:2]
                rows.append(ca.dot(e, e) - p[i + 2] ** 2)
                i += 3
        return ca.vertcat(*rows)

    inf = np.full(NTHETA, np.inf)
    ocp = OcpDefinition(
        nx=NX + NTHETA,
        nu=NU + NTHETA,
        horizon=s.horizon,
        step=step,
        stage_cost=stage_cost,
        terminal_cost=terminal_cost,
        u_lo=np.concatenate([-vehicle.u_max, -inf]),
        u_hi=np.concatenate([vehicle.u_max, inf]),
        n_stage_param=5,
        n_param=n_param,
        path_constraint=path if n_path else None,
        n_path=n_path,
        fixed_initial=tuple(range(NX)),
        name=f"dmpc_{vehicle.name}",
    )
    return ocp, local


def make_mpc(ocp: OcpDefinition, settings: DmpcSettings) -> MPC:
    """Build the solver of a docking problem with the scenario's solver settings."""
    return MPC(
        ocp,
        solver=settings.solver,
        expand=settings.expand,
        solver_options=settings.solver_options,
        warm_start=settings.warm_start,
    )


def _shift_rows(a: np.ndarray) -> np.ndarray:
    """Shift a stage-indexed array one stage forward, repeating the last row."""
    return np.concatenate([a[1:], a[-1:]], axis=0)


class DockingAgent:
    """One vehicle of the distributed docking MPC: local problem and multiplier state (spec 05).

    Parameters
    ----------
    scenario : DockingScenario
        The whole problem (the agent reads its own vehicle, its links and the cameras it takes part in).
    name : str
        This vehicle's name.
    """

    def __init__(self, scenario: DockingScenario, name: str) -> None:
        self.name = name
        self.vehicle = scenario.vehicle(name)
        self.settings = scenario.controller
        self.horizon = self.settings.horizon
        N = self.horizon
        ocp, self._local = build_local_problem(scenario, self.vehicle)
        self.mpc = make_mpc(ocp, self.settings)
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
            ConsensusEdge(index=e, tail=t, head=h, mu=np.zeros((N + 1, NTHETA)))
            for e, (t, h) in enumerate(graph.edges)
            if name in (t, h)
        ]
        self._fallback = PlanFallback(NU)
        self._sample: _SampleState | None = None
        self._n_samples = 0

    def _global_params(self) -> np.ndarray:
        out: list[float] = []
        for kind, item in self._local:
            out.extend(self._objects[item.target])
            if kind == "distance":
                out.append(item.d_max)
        return np.asarray(out, dtype=float)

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
        x_meas = np.asarray(x_meas, dtype=float).reshape(NX)
        N = self.horizon
        if self._n_samples == 0:
            theta0 = dock_pose_np(x_meas, self.vehicle.dock_point)
            guess = np.concatenate([np.tile(x_meas, (N + 1, 1)), np.tile(theta0, (N + 1, 1))], axis=1)
            self.mpc.set_guess(guess, np.zeros((N, NU + NTHETA)))
            for cone in self.cones:
                if cone.owner == self.name:
                    cone.heading = np.full(N + 1, x_meas[2])
        else:
            self.mpc.shift()
            for cone in self.cones:
                cone.heading = _shift_rows(cone.heading)
                if self.settings.shift_multipliers:
                    cone.lam = _shift_rows(cone.lam)
            if self.settings.shift_multipliers:
                for edge in self.edges:
                    edge.mu = _shift_rows(edge.mu)
        self._n_samples += 1
        self._sample = _SampleState(x_meas=x_meas, sample=sample)

    def stage_coefficients(self) -> np.ndarray:
        """Linear multiplier terms ``[c_p (2), c_θ (3)]`` per stage, (N+1, 5), from the current multipliers.

        ``c_p = Σ_{cameras of i on j} -A_ijᵀ λ_ij + Σ_{cameras of j on i} A_jiᵀ λ_ji`` at k = 1 … N and
        ``c_θ = Σ_{e∈E_i} sign(i, e) µ_e`` at k = 0 … N (spec 05, local problem).
        """
        N = self.horizon
        c = np.zeros((N + 1, 5))
        for cone in self.cones:
            sign = -1.0 if cone.owner == self.name else 1.0
            c[1:, 0:2] += sign * np.einsum("kij,ki->kj", cone.matrices(), cone.lam)
        for edge in self.edges:
            c[:, 2:5] += (1.0 if edge.tail == self.name else -1.0) * edge.mu
        return c

    def solve_round(self) -> AgentMessage:
        """Solve the local problem with the current multipliers and return the message to broadcast."""
        st = self._require_sample()
        z0 = np.concatenate([st.x_meas, np.zeros(NTHETA)])
        sol = self.mpc.solve(z0, self.stage_coefficients(), self._global)
        if sol.success:
            Z, A = sol.x, sol.u
            st.u_plan = A[:, 0:NU]
        else:
            Z, A = self.mpc.guess()  # the last good plan (shifted): what the neighbours get instead
        st.X = Z[:, 0:NX].copy()
        st.theta = Z[:, NX : NX + NTHETA].copy()
        st.solve_times.append(sol.solve_time)
        st.successes.append(sol.success)
        st.iterations.append(sol.iterations)
        for cone in self.cones:
            if cone.owner == self.name:
                cone.heading = st.X[:, 2].copy()
        msg = AgentMessage(
            sender=self.name, sample=st.sample, round=st.round, X=st.X, theta=st.theta, success=sol.success
        )
        st.round += 1
        return msg

    def receive(self, inbox: dict[str, AgentMessage]) -> None:
        """Take the neighbours' messages of this round and update the multipliers (spec 05).

        Parameters
        ----------
        inbox : dict neighbour name -> AgentMessage
            A missing neighbour leaves the multipliers of its constraints unchanged this round.
        """
        st = self._require_sample()
        plans: dict[str, tuple[np.ndarray, np.ndarray]] = {self.name: (st.X, st.theta)}
        for sender, msg in inbox.items():
            plans[sender] = (np.asarray(msg.X), np.asarray(msg.theta))
        kappa, gamma = self.settings.kappa, self.settings.gamma
        for cone in self.cones:
            if cone.owner not in plans or cone.target not in plans:
                continue
            X_o, X_t = plans[cone.owner][0], plans[cone.target][0]
            cone.heading = X_o[:, 2].copy()
            residual = np.einsum("kij,kj->ki", cone.matrices(), X_t[1:, 0:2] - X_o[1:, 0:2])
            cone.lam = np.maximum(0.0, cone.lam + kappa * residual)
        for edge in self.edges:
            if edge.tail not in plans or edge.head not in plans:
                continue
            edge.mu = edge.mu + gamma * (plans[edge.tail][1] - plans[edge.head][1])

    def end_sample(self) -> AgentStep:
        """Finish the sample: the input of the last successful round, else the fallback (never raises)."""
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
        )

    def _require_sample(self) -> _SampleState:
        if self._sample is None:
            raise RuntimeError("begin_sample() must be called first")
        return self._sample
