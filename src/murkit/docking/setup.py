"""Validated description of a rendezvous-and-docking problem (spec 05; Table P7 of spec 06).

These frozen dataclasses are what the controllers and the run take; :mod:`murkit.scenario.docking` builds them
from a scenario file. Angles are in rad and lengths in m here (files use ``_deg`` keys where they say so).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.control.discretisation import RK4, ButcherTableau
from murkit.control.graph import Graph


def _vec(value: Any, n: int, what: str, *, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be {n} finite numbers")
    if positive and np.any(arr <= 0.0):
        raise ValueError(f"{what} must be positive")
    if nonneg and np.any(arr < 0.0):
        raise ValueError(f"{what} must be non-negative")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True, slots=True)
class CameraSpec:
    """A camera on a vehicle and the one target it must keep in view (spec 05, "Line-of-sight cones").

    Parameters
    ----------
    name : str
        Camera name, unique on its vehicle.
    mounting_angle : float
        φ, angle of the camera axis from the vehicle's x-axis (towards starboard positive), rad.
    half_angle : float
        α, half-angle of the field of view, rad, in (0, π/2).
    target : str
        Name of a vehicle (coupled cone, negotiated) or of an object (purely local cone).
    """

    name: str
    mounting_angle: float
    half_angle: float
    target: str

    def __post_init__(self) -> None:
        if not 0.0 < self.half_angle < np.pi / 2:
            raise ValueError(f"camera {self.name!r}: half-angle must be in (0, 90) deg")


@dataclass(frozen=True, kw_only=True, slots=True)
class DistanceLimit:
    """``|p_object - p_i|² ≤ d_max²``: stay within reach of an object (spec 05, Table P7).

    Parameters
    ----------
    target : str
        Object name.
    d_max : float
        Largest allowed distance, m (> 0).
    """

    target: str
    d_max: float

    def __post_init__(self) -> None:
        if not self.d_max > 0.0:
            raise ValueError("d_max must be positive")


@dataclass(frozen=True, kw_only=True, slots=True)
class PortSpec:
    """A docking port of a planar vehicle (issue 18, "Target morphologies").

    Parameters
    ----------
    name : str
        Port name, unique on its vehicle.
    position : (2,) position of the port in the body frame (x forward, y starboard), m.
    facing : float
        Direction the port faces, from the body x-axis towards starboard, rad. Two ports meet when their
        positions coincide and their facings are opposite.
    """

    name: str
    position: np.ndarray
    facing: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec(self.position, 2, f"port {self.name!r} position"))
        if not math.isfinite(self.facing):
            raise ValueError(f"port {self.name!r}: facing must be finite")


@dataclass(frozen=True, kw_only=True, slots=True)
class PortPair:
    """Two ports of a target morphology that must meet: ``a.a_port`` against ``b.b_port`` (issue 18).

    Parameters
    ----------
    a, a_port : str
        First vehicle and its port (the tail of the pair's consensus edge).
    b, b_port : str
        Second vehicle and its port (the head).
    """

    a: str
    a_port: str
    b: str
    b_port: str

    @property
    def between(self) -> tuple[str, str]:
        """The two vehicles ``(a, b)``."""
        return (self.a, self.b)

    @property
    def label(self) -> str:
        """``a.port-b.port``."""
        return f"{self.a}.{self.a_port}-{self.b}.{self.b_port}"


@dataclass(frozen=True, kw_only=True, slots=True)
class VehicleSpec:
    """A planar vehicle of a docking problem (spec 05, "The docking controller of the source").

    Parameters
    ----------
    name : str
    M_diag : (3,) diagonal of the mass matrix including added mass (kg, kg, kg m²).
    D_diag : (3,) diagonal of the linear damping (kg/s, kg/s, kg m²/s).
    u_max : (3,) input bounds ``|u| ≤ u_max`` (N, N, N m).
    x0 : (6,) initial state ``[N, E, ψ, u, v, r]`` (m, m, rad, m/s, m/s, rad/s).
    P, W, R : (3,) diagonals of the stage-cost weights on pose error, velocity and input.
    cameras : tuple of CameraSpec
    distance_limits : tuple of DistanceLimit
    dock_point : (2,) point of the vehicle (body frame x, y; m) that must meet the rendezvous point; zero by
        default (the source's formulation: the vehicle's origin).
    size : (3,) length, width, height, m (for reports).
    ports : tuple of PortSpec
        Docking ports a target morphology names (issue 18); none by default.
    hull_radius : float or None
        Radius of the circular hull about the vehicle's origin that the clearance constraint keeps apart from
        the other vehicles' hulls, m; None: no hull (no clearance constraint).
    """

    name: str
    M_diag: np.ndarray
    D_diag: np.ndarray
    u_max: np.ndarray
    x0: np.ndarray
    P: np.ndarray
    W: np.ndarray
    R: np.ndarray
    cameras: tuple[CameraSpec, ...] = ()
    distance_limits: tuple[DistanceLimit, ...] = ()
    dock_point: np.ndarray = field(default_factory=lambda: np.zeros(2))
    size: np.ndarray = field(default_factory=lambda: np.array([0.46, 0.34, 0.25]))
    ports: tuple[PortSpec, ...] = ()
    hull_radius: float | None = None

    def __post_init__(self) -> None:
        for attr, n, pos, nonneg in (
            ("M_diag", 3, True, False),
            ("D_diag", 3, False, True),
            ("u_max", 3, True, False),
            ("x0", 6, False, False),
            ("P", 3, False, True),
            ("W", 3, False, True),
            ("R", 3, True, False),
            ("dock_point", 2, False, False),
            ("size", 3, True, False),
        ):
            object.__setattr__(
                self, attr, _vec(getattr(self, attr), n, f"{self.name}.{attr}", positive=pos, nonneg=nonneg)
            )
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"vehicle {self.name!r}: camera names must be unique")
        ports = [p.name for p in self.ports]
        if len(set(ports)) != len(ports):
            raise ValueError(f"vehicle {self.name!r}: port names must be unique")
        if self.hull_radius is not None and not (math.isfinite(self.hull_radius) and self.hull_radius > 0.0):
            raise ValueError(f"vehicle {self.name!r}: hull_radius must be positive")

    def port(self, name: str) -> PortSpec:
        """Return the port of that name (KeyError if there is none)."""
        for p in self.ports:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, kw_only=True, slots=True)
class CaptureSpec:
    """Docking detection between two vehicles (issue 5, "Docking detection").

    Captured when the distance between the two dock points is at most ``position_tol``, the heading difference
    at most ``heading_tol`` and the relative speed of the dock points at most ``speed_tol``.

    Parameters
    ----------
    between : (str, str)
    position_tol : float
        m.
    heading_tol : float
        rad.
    speed_tol : float
        m/s.
    ports : (str, str) or None
        For a pair of a target morphology, the two ports that must meet (the heading difference is then
        that of the port facings from opposite); None: the vehicles' dock points (the source's docking).
    """

    between: tuple[str, str]
    position_tol: float
    heading_tol: float
    speed_tol: float
    ports: tuple[str, str] | None = None

    def __post_init__(self) -> None:
        if min(self.position_tol, self.heading_tol, self.speed_tol) <= 0.0:
            raise ValueError("capture tolerances must be positive")


SOLVERS = ("ipopt", "fatrop", "sqp", "ipopt-opti-faithful")
"""Local-problem solvers of the docking agents (see :class:`DmpcSettings`)."""
MULTIPLIER_UPDATES = ("subgradient", "nesterov")
"""Multiplier update schemes of the negotiation rounds."""
CONSENSUS_FORMS = ("states", "closed-form")
"""How the local problem carries the consensus sequence θ."""
DEFAULT_MAX_ITER = {"sqp": 1, "ipopt": 200, "fatrop": 200, "ipopt-opti-faithful": 200}
"""Iterations per round when a scenario does not give ``max_iter``: one SQP iteration (the real-time iteration
of the default configuration), 200 for the interior-point solvers (unused by the source-faithful one, which runs
IPOPT's defaults)."""
DEFAULT_FINAL_MAX_ITER = 4
"""SQP iterations of a sample's final round by default (``"sqp"`` only). Measured on P7 with R = 0.01 (440
samples, through the capture): 4 and 20 give the same closed loop (docked at 21.0 s, worst negotiated cone
overshoot 0.1145° in both, d_max held to 1e-15 m, no failed solves), while 4 cuts v2's 99th percentile of
compute per sample from 272 ms to 162 ms and its maximum from 289 ms to 185 ms (same machine, load 4-5 on 2
cores): the long final rounds are the samples in which many constraints change activity."""


STOP_GAP: float | None = 1e-3
"""Default consensus-gap bound of the negotiation's early stop, m and rad (:class:`DmpcSettings`)."""

STOP_STEP = 0.3
"""Default multiplier-step bound of the negotiation's early stop (:class:`DmpcSettings`)."""

ROUND_QPS = ("exact", "gauss-newton")
"""The QPs of the real-time rounds (:class:`DmpcSettings` ``round_qp``)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class DmpcSettings:
    """Tuning of the docking controllers (spec 05; Table P7).

    Parameters
    ----------
    dt : float
        Sample time δt, s.
    horizon : int
        Prediction horizon N (steps).
    rounds : int
        Negotiation rounds L per sample.
    kappa : float
        κ, sub-gradient step of the line-of-sight multipliers.
    gamma : float
        γ, sub-gradient step of the consensus multipliers.
    tableau : ButcherTableau
        Discretisation of the prediction model.
    cone_margin : float
        Safety margin subtracted from every camera half-angle in the constraints, rad (>= 0).
    shift_multipliers : bool
        Shift the multiplier sequences one stage at each new sample (aligned with the receding horizon)
        instead of keeping them as they are.
    solver : str
        Local-problem solver, one of :data:`SOLVERS` (default ``"sqp"`` with ``max_iter`` 1, ``final_max_iter``
        20, closed-form consensus and Nesterov updates: the real-time configuration, issue 17):
        ``"ipopt"`` (stage-wise layout, expanded, primal–dual
        warm start from the previous round), ``"fatrop"`` (the same layout handed to fatrop with its stage
        structure), ``"sqp"`` (CasADi ``sqpmethod`` with the HPIPM QP solver on the stage structure,
        primal–dual warm start; with ``max_iter: 1`` a real-time iteration per round) and ``"ipopt-opti-faithful"`` (the source's
        configuration: CasADi Opti, IPOPT defaults, warm start from the previous sample only).
    expand : bool
        Expand the problem graphs to SX (stage-wise solvers).
    warm_start : bool
        Warm-start every solve (primal and dual; stage-wise solvers).
    solver_options : mapping
        Options of the solver: IPOPT or fatrop sub-options, ``sqpmethod`` options (``max_iter`` = SQP
        iterations per round).
    multiplier_update : str
        One of :data:`MULTIPLIER_UPDATES`: ``"subgradient"`` (spec 05: projected sub-gradient steps κ, γ) or
        ``"nesterov"`` (the same steps taken from Nesterov's extrapolated point, momentum restarted every
        sample).
    consensus : str
        One of :data:`CONSENSUS_FORMS`: ``"states"`` (θ carried as three extra states with free increments)
        or ``"closed-form"`` (θ eliminated: for P > 0 the minimiser over θ is ``θ_k = q_k - c_θ,k / (2P)``,
        an exact reduction to the 6-state problem; falls back to ``"states"`` when some P entry is 0).
    final_max_iter : int or None
        ``"sqp"`` only: SQP iterations of the final round of a sample (the round whose plan is applied), so a
        real-time-iteration scheme (``max_iter: 1``) applies a converged plan that meets its hard constraints.
        None: as every other round. Ignored by the other solvers.
    time_budget : float or None
        Real-time guard of the in-process coordinator, s per sample: no new negotiation round starts when the
        time used so far plus the slowest round of the sample would exceed it (measured by the
        coordinator's own clock; at least one round always runs). None: every round runs.
    stop_gap : float or None
        Early stop of a sample's negotiation (issue 17; decision 027): after a round in which every neighbour's
        message of that round was used, the consensus gap ``max |θ_tail - θ_head|`` over the vehicle's active
        edges is at most ``stop_gap`` (m and rad alike) and every line-of-sight and clearance multiplier moved
        by at most ``stop_step``, the next round is the sample's final one. Both ends of a link compute the
        same numbers from the same two plans, so they stop at the same round; ``rounds`` stays the cap.
        None: every sample runs ``rounds`` rounds (the source's fixed count).
    stop_step : float
        The multiplier step bound of ``stop_gap``'s test (multiplier units: cost per metre).
    round_qp : str
        One of :data:`ROUND_QPS`, the QP of the rounds solved as direct QP steps (``"sqp"`` with ``max_iter``
        1): ``"exact"`` (the exact Hessian of the Lagrangian, HPIPM on the stage structure) or
        ``"gauss-newton"`` (the cost's constant Hessian, condensed over the inputs, DAQP; closed-form
        consensus only, else exact). The final round is ``sqpmethod``'s either way (decision 027).
    """

    dt: float = 0.05
    horizon: int = 30
    rounds: int = 15
    kappa: float = 30.0
    gamma: float = 2.0
    tableau: ButcherTableau = RK4
    cone_margin: float = 0.0
    shift_multipliers: bool = True
    solver: str = "sqp"
    expand: bool = True
    warm_start: bool = True
    solver_options: Mapping[str, Any] = field(default_factory=lambda: {"max_iter": DEFAULT_MAX_ITER["sqp"]})
    multiplier_update: str = "nesterov"
    consensus: str = "closed-form"
    final_max_iter: int | None = DEFAULT_FINAL_MAX_ITER
    time_budget: float | None = None
    stop_gap: float | None = STOP_GAP
    stop_step: float = STOP_STEP
    round_qp: str = "gauss-newton"

    def __post_init__(self) -> None:
        if not self.dt > 0.0 or self.horizon < 1 or self.rounds < 1:
            raise ValueError("dt must be positive, horizon and rounds at least 1")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}")
        if self.multiplier_update not in MULTIPLIER_UPDATES:
            raise ValueError(f"multiplier_update must be one of {MULTIPLIER_UPDATES}")
        if self.consensus not in CONSENSUS_FORMS:
            raise ValueError(f"consensus must be one of {CONSENSUS_FORMS}")
        if self.final_max_iter is not None and self.final_max_iter < 1:
            raise ValueError("final_max_iter must be at least 1 (or None)")
        if self.time_budget is not None and not self.time_budget > 0.0:
            raise ValueError("time_budget must be positive (or None)")
        if not (self.kappa > 0.0 and self.gamma > 0.0):
            raise ValueError("kappa and gamma must be positive")
        if self.round_qp not in ROUND_QPS:
            raise ValueError(f"round_qp must be one of {ROUND_QPS}")
        if (self.stop_gap is not None and not self.stop_gap >= 0.0) or not self.stop_step >= 0.0:
            raise ValueError("stop_gap (or None) and stop_step must be non-negative")
        if self.cone_margin < 0.0:
            raise ValueError("cone_margin must be non-negative")


@dataclass(frozen=True, kw_only=True, slots=True)
class HoldGains:
    """Gains of the vehicles' own depth and attitude hold (the inner loop of :class:`BlueRovPlant`).

    Parameters
    ----------
    k_z : float
        Depth stiffness, N/m.
    d_z : float
        Depth damping, N s/m.
    k_att : float
        Roll/pitch stiffness, N m/rad.
    d_att : float
        Roll/pitch damping, N m s/rad.

    Notes
    -----
    Defaults place the heave loop of a ``bluerov-tank`` (m + Z_ẇ = 24.7 kg) near ω = 2 rad/s, ζ = 1, and add
    roll damping to the buoyancy moment (B · 0.1 m ≈ 11 N m/rad).
    """

    k_z: float = 100.0
    d_z: float = 100.0
    k_att: float = 4.0
    d_att: float = 2.0

    def __post_init__(self) -> None:
        if min(self.k_z, self.d_z, self.k_att, self.d_att) < 0.0:
            raise ValueError("hold gains must be non-negative")


@dataclass(frozen=True, kw_only=True, slots=True)
class BlueRovPlantOptions:
    """Settings of :class:`BlueRovPlant` (scenario key ``simulation.bluerov``).

    Parameters
    ----------
    preset : str
        Vehicle preset name or file (every vehicle of the scenario uses it).
    depth : float
        Depth the hold keeps (and the initial depth), m (NED z, down positive).
    dt : float
        Simulation step (RK4), s; must divide the controller's sample time.
    hold_period : float
        Period of the vehicles' inner loop (hold + allocation), s, rounded to whole simulation steps (100 Hz
        by default; the commands are held in between).
    rho : float
        Water density, kg/m³.
    gains : HoldGains
    """

    preset: str = "bluerov-tank"
    depth: float = 1.0
    dt: float = 0.005
    hold_period: float = 0.01
    rho: float = 1000.0
    gains: HoldGains = field(default_factory=HoldGains)

    def __post_init__(self) -> None:
        if not (self.dt > 0.0 and self.rho > 0.0 and self.hold_period > 0.0 and math.isfinite(self.depth)):
            raise ValueError("bluerov plant: dt, hold_period and rho must be positive and depth finite")


PLANTS = ("planar", "bluerov-6dof")
"""Plants a docking scenario can name (``simulation.plant``)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class DockingScenario:
    """A complete rendezvous-and-docking problem.

    Parameters
    ----------
    name : str
    vehicles : tuple of VehicleSpec
    objects : mapping name -> (2,) fixed object positions (North, East), m.
    links : tuple of (str, str)
        Communication/cooperation edges, oriented as given.
    controller : DmpcSettings
    capture : tuple of CaptureSpec
    samples : int
        Number of samples to run.
    plant_substeps : int
        RK4 sub-steps of the planar plant per sample.
    stop_at_capture : bool
        End the run at the first capture.
    source : str, optional
        File the scenario came from.
    plant : str
        ``"planar"`` (the planar model, default) or ``"bluerov-6dof"`` (:class:`murkit.docking.plant_bluerov.
        BlueRovPlant`).
    bluerov : BlueRovPlantOptions
        Settings of the 6-DOF plant (used when ``plant`` is ``"bluerov-6dof"``).
    target : tuple of PortPair
        The target morphology as port pairs (issue 18). Empty: the source's rendezvous, one consensus pose
        shared over every link. Given: one consensus edge per pair, on the pose of its two ports; every pair
        must be a link, and at most one pair joins two vehicles.
    clearance : float
        Least gap between the hulls of two linked vehicles that are not a target pair, m (>= 0); used for
        vehicles with a ``hull_radius``.
    weld : bool
        Weld a target pair in the plant when it is captured (planar plant): the formed part then moves as
        one rigid body (:mod:`murkit.docking.weld`).
    sequence : str
        ``"simultaneous"`` (every pair negotiated from the start) or ``"tree"`` (level by level along a
        spanning tree of the target, :func:`murkit.docking.target.pair_levels`).
    """

    name: str
    vehicles: tuple[VehicleSpec, ...]
    objects: Mapping[str, np.ndarray]
    links: tuple[tuple[str, str], ...]
    controller: DmpcSettings
    capture: tuple[CaptureSpec, ...] = ()
    samples: int = 800
    plant_substeps: int = 1
    stop_at_capture: bool = False
    source: str | None = None
    plant: str = "planar"
    bluerov: BlueRovPlantOptions = field(default_factory=BlueRovPlantOptions)
    target: tuple[PortPair, ...] = ()
    clearance: float = 0.0
    weld: bool = True
    sequence: str = "simultaneous"

    def __post_init__(self) -> None:
        names = [v.name for v in self.vehicles]
        if len(set(names)) != len(names) or not names:
            raise ValueError("vehicle names must be unique and at least one vehicle given")
        clash = set(names) & set(self.objects)
        if clash:
            raise ValueError(f"names used for both a vehicle and an object: {sorted(clash)}")
        object.__setattr__(self, "objects", {k: _vec(v, 2, f"objects.{k}") for k, v in self.objects.items()})
        graph = Graph(vertices=tuple(names), edges=tuple(self.links))
        for v in self.vehicles:
            for cam in v.cameras:
                if cam.target == v.name:
                    raise ValueError(f"{v.name}.{cam.name}: a camera cannot target its own vehicle")
                if cam.target in names and cam.target not in graph.neighbours(v.name):
                    raise ValueError(
                        f"{v.name}.{cam.name}: target {cam.target!r} is not linked to {v.name!r}"
                    )
                if cam.target not in names and cam.target not in self.objects:
                    raise ValueError(f"{v.name}.{cam.name}: unknown target {cam.target!r}")
            for lim in v.distance_limits:
                if lim.target not in self.objects:
                    raise ValueError(f"{v.name}: distance limit names unknown object {lim.target!r}")
        for cap in self.capture:
            if cap.between[0] not in names or cap.between[1] not in names or cap.between[0] == cap.between[1]:
                raise ValueError(f"capture {cap.between}: must name two different vehicles")
        if self.samples < 1 or self.plant_substeps < 1:
            raise ValueError("samples and plant_substeps must be at least 1")
        if self.plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS}")
        if self.sequence not in ("simultaneous", "tree"):
            raise ValueError("sequence must be 'simultaneous' or 'tree'")
        if not (math.isfinite(self.clearance) and self.clearance >= 0.0):
            raise ValueError("clearance must be non-negative")
        self._check_target(graph)

    def _check_target(self, graph: Graph) -> None:
        """Every pair names known ports of two different linked vehicles, at most one pair per two vehicles."""
        seen: set[frozenset[str]] = set()
        vehicles = {v.name: v for v in self.vehicles}
        for pair in self.target:
            for veh, port in ((pair.a, pair.a_port), (pair.b, pair.b_port)):
                if veh not in vehicles:
                    raise ValueError(f"target pair {pair.label}: unknown vehicle {veh!r}")
                if port not in [p.name for p in vehicles[veh].ports]:
                    raise ValueError(f"target pair {pair.label}: {veh!r} has no port {port!r}")
            couple = frozenset(pair.between)
            if len(couple) != 2 or couple in seen:
                raise ValueError(
                    f"target pair {pair.label}: two different vehicles, one pair per two vehicles"
                )
            if pair.b not in graph.neighbours(pair.a):
                raise ValueError(f"target pair {pair.label}: {pair.a} and {pair.b} must be linked")
            seen.add(couple)

    @property
    def graph(self) -> Graph:
        """The communication graph."""
        return Graph(vertices=tuple(v.name for v in self.vehicles), edges=tuple(self.links))

    def pair_of(self, a: str, b: str) -> PortPair | None:
        """The target pair joining vehicles ``a`` and ``b`` (either order), or None."""
        for pair in self.target:
            if {pair.a, pair.b} == {a, b}:
                return pair
        return None

    def vehicle(self, name: str) -> VehicleSpec:
        """Return the vehicle of that name."""
        for v in self.vehicles:
            if v.name == name:
                return v
        raise KeyError(name)

    def vehicle_names(self) -> tuple[str, ...]:
        """Vehicle names in file order."""
        return tuple(v.name for v in self.vehicles)

    def cameras(self) -> list[tuple[VehicleSpec, CameraSpec]]:
        """Every camera with its vehicle, in file order."""
        return [(v, c) for v in self.vehicles for c in v.cameras]
