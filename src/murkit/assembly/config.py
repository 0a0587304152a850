"""What the assembly controller is told: its configuration and the scheduled thruster faults.

Plain, validated settings (the ``controller:`` and ``faults:`` sections of a scenario as objects,
:mod:`murkit.scenario.control_sections`), kept apart from the machinery that uses them
(:mod:`~murkit.assembly.controller`, :mod:`~murkit.assembly.lqr`, :mod:`~murkit.assembly.thruster_faults`) so
that reading a scenario does not import the controller's solvers (SciPy's optimisers, CasADi graphs): a run
without a controller starts without them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from murkit.assembly.reference import Waypoint
from murkit.errors import ScenarioError

CONTROLLER_KINDS = ("lqr", "mpc")
ALLOCATORS = ("qp", "pinv")
FAULT_KINDS = ("dead", "stuck", "weakened")


@dataclass(frozen=True, kw_only=True, slots=True)
class Gains:
    """Bryson scales of the LQR weights (``auto`` = these defaults).

    Attributes
    ----------
    position : float
        Acceptable position error, m.
    attitude : float
        Acceptable roll / pitch / yaw error, rad.
    velocity : float
        Acceptable linear velocity, m/s.
    rate : float
        Acceptable angular velocity, rad/s.
    integral_time : float
        Integral weight time scale ``T_i``, s (acceptable integral = error x T_i; smaller = stronger).
    effort : float
        Fraction of the attainable wrench along each direction that counts as acceptable effort.
    """

    position: float = 0.1
    attitude: float = 0.1
    velocity: float = 0.2
    rate: float = 0.3
    integral_time: float = 4.0
    effort: float = 0.3

    def __post_init__(self) -> None:
        for key in ("position", "attitude", "velocity", "rate", "integral_time", "effort"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0.0):
                raise ScenarioError(f"'{key}' must be a positive number, got {value}", key=f"gains.{key}")


@dataclass(frozen=True, kw_only=True, slots=True)
class DetectionOptions:
    """Settings of the residual test (module docstring).

    Attributes
    ----------
    threshold : float
        Smallest thrust loss that counts, N.
    explained : float
        Smallest share (0..1) of the residual the thruster's column must explain.
    confirm : float
        Time the same thruster must keep passing the test, s.
    filter_time : float
        Time constant of the residual low-pass, s.
    """

    threshold: float = 0.5
    explained: float = 0.8
    confirm: float = 0.2
    filter_time: float = 0.1

    def __post_init__(self) -> None:
        if not (self.threshold > 0.0 and 0.0 < self.explained <= 1.0 and self.confirm >= 0.0):
            raise ScenarioError("detection: threshold > 0, 0 < explained <= 1, confirm >= 0", key="detection")
        if not self.filter_time >= 0.0:
            raise ScenarioError("detection: filter_time >= 0", key="detection.filter_time")


@dataclass(frozen=True, kw_only=True, slots=True)
class ThrusterFault:
    """A scheduled thruster fault.

    Attributes
    ----------
    at : float
        Onset time, s.
    module : str
        Module name.
    thruster : int
        0-based index in the module's thruster list.
    kind : ``"dead"``, ``"stuck"`` or ``"weakened"``
    value : float or None
        ``stuck``: the PWM it is stuck at (us; None = the command at the onset); ``weakened``: the thrust factor
        in (0, 1); ``dead``: None.
    """

    at: float
    module: str
    thruster: int
    kind: str
    value: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ScenarioError(f"fault kind must be one of {FAULT_KINDS}, got '{self.kind}'", key="kind")
        if not (math.isfinite(self.at) and self.at >= 0.0):
            raise ScenarioError("'at' must be a time >= 0 s", key="at")
        if self.kind == "dead" and self.value is not None:
            raise ScenarioError("a dead thruster takes no 'value'", key="value")
        if self.kind == "weakened" and (self.value is None or not 0.0 <= self.value < 1.0):
            raise ScenarioError("a weakened thruster needs 'value' in [0, 1): its thrust factor", key="value")
        if self.kind == "stuck" and self.value is not None and not 1000.0 <= self.value <= 2000.0:
            raise ScenarioError("a stuck thruster's 'value' is its PWM in [1000, 2000] us", key="value")


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """What the controller does (the ``controller:`` section of a scenario, :mod:`murkit.scenario.control_sections`).

    Attributes
    ----------
    kind : ``"lqr"`` or ``"mpc"``
    period : float
        Control period, s.
    reference : str or None
        Module whose assembly follows the setpoint or waypoints (default: the first module with thrusters);
        every other assembly holds station.
    waypoints : tuple of Waypoint
        Path (a setpoint is a one-waypoint path); empty: hold the initial pose.
    speed : float
        Cruise speed along the path, m/s.
    yaw_rate : float
        Heading rate along the path, rad/s.
    gains : Gains
        Bryson scales of the LQR weights.
    allocator : ``"qp"`` or ``"pinv"``
    rate_limit : float or None
        Thrust rate limit of the QP allocator, N/s.
    weights : mapping of module name to per-thruster preference weights
    horizon : int
        MPC horizon (steps of ``period``).
    detect : bool
        Run fault detection.
    detection : DetectionOptions
    blend_time : float
        Time constant over which an assembly's inherited offset is closed onto the path, s.
    """

    kind: str = "lqr"
    period: float = 0.05
    reference: str | None = None
    waypoints: tuple[Waypoint, ...] = ()
    speed: float = 0.2
    yaw_rate: float = 0.2
    gains: Gains = field(default_factory=Gains)
    allocator: str = "qp"
    rate_limit: float | None = None
    weights: Mapping[str, Sequence[float]] = field(default_factory=dict)
    horizon: int = 15
    detect: bool = True
    detection: DetectionOptions = field(default_factory=DetectionOptions)
    blend_time: float = 3.0

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise ScenarioError(f"controller type must be one of {CONTROLLER_KINDS}", key="controller.type")
        if self.allocator not in ALLOCATORS:
            raise ScenarioError(f"allocation must be one of {ALLOCATORS}", key="controller.allocation.method")
        if not self.period > 0.0:
            raise ScenarioError("'period' must be positive", key="controller.period")
        if self.horizon < 1:
            raise ScenarioError("'horizon' must be >= 1", key="controller.mpc.horizon")
