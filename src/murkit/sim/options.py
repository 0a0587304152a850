"""Options and scheduled events of a simulation (spec 00, "simulation" section; spec 02).

:class:`SimOptions` holds the numerical options of a run (step, integrator, drift control, engine);
:class:`Event` a connect or disconnect at a time. Both are frozen and validated where they are made.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from murkit.errors import ScenarioError
from murkit.formats.limits import MAX_STEPS
from murkit.results.parquet import check_output_format
from murkit.sim.codegen.runner import CODEGEN_MODES
from murkit.sim.integrators import INTEGRATORS
from murkit.sim.system import ConstraintOptions

if TYPE_CHECKING:
    from murkit.sim.simulation import Simulation

DRIFT_CONTROLS = ("projection", "baumgarte", "none")
BACKENDS = ("compiled", "numpy")

#: Most steps integrated per call of the compiled code (bounds the state buffer, 13n x this many doubles).
MAX_CHUNK = 256
#: Output samples buffered before they are turned into rows (and written, when streaming).
SAMPLE_BLOCK = 1024


@dataclass(frozen=True, kw_only=True, slots=True)
class SimOptions:
    """Numerical options.

    Attributes
    ----------
    dt : float
        Fixed step (RK4) or output interval (adaptive), s.
    integrator : ``"rk4"`` or ``"adaptive"``
    rtol, atol : float
        Tolerances of the adaptive reference integrator.
    drift : ``"projection"`` (default: post-step projection of poses and velocities onto the connections),
        ``"baumgarte"`` (NED form with gains ``baumgarte``) or ``"none"``
    baumgarte : (alpha, beta) in 1/s
    renormalise : bool
        Renormalise quaternions after each step.
    constraints : ConstraintOptions
        How connections are imposed; the default integrates each rigidly welded component as one composite
        rigid body where that applies and the Udwadia–Kalaba reference elsewhere (``method="auto"``,
        decision 013); ``ConstraintOptions(method="udwadia-kalaba")`` asks for the reference.
    output_every : int
        Record every k-th step.
    backend : ``"compiled"`` (default: CasADi functions of the whole RK4 step, body-form welds, k steps per
        call) or ``"numpy"`` (the straightforward reference, one step at a time). The compiled path is used
        only where it applies (fixed-step RK4, body form, no Baumgarte); otherwise the NumPy path runs.
    project_every : int
        Check the residuals every k-th step (drift ``"projection"``).
    projection_tolerance : float
        Project when the position residual (m) or attitude residual (rad) exceeds this; 0 = every check.
    codegen : ``"auto"`` (default), ``"always"`` or ``"never"``
        Whether the compiled backend generates and compiles C (cached per morphology) or stays in CasADi's
        virtual machine; ``"auto"`` uses the cached library when there is one and otherwise compiles when the
        steps left repay the compile time (:mod:`murkit.sim.codegen.policy`). Results are the same either way.
    residual_bound : (position m, angle rad)
        The run stops with a numerical fault (:mod:`murkit.sim.numerical_faults`) when a weld residual exceeds these
        after a step (measured before the drift projection); default 1 mm and 1 mrad, far above what a healthy
        run reaches (~1e-12 with projection, ~1e-8 over ten minutes without). ``inf`` disables a bound.
    energy : bool
        Account for the energy balance (:mod:`murkit.sim.energy`): the work of the thrusters and of the external
        wrenches and the dissipated energy are integrated inside each step; see :meth:`Simulation.energy`.
    output_format : ``"csv"`` (default) or ``"parquet"``
        Format of the row files a streamed run writes (:mod:`murkit.results.parquet`; Parquet needs pyarrow).
    """

    dt: float = 0.005
    integrator: str = "rk4"
    rtol: float = 1e-9
    atol: float = 1e-11
    drift: str = "projection"
    baumgarte: tuple[float, float] = (5.0, 5.0)
    renormalise: bool = True
    constraints: ConstraintOptions = field(default_factory=ConstraintOptions)
    output_every: int = 1
    backend: str = "compiled"
    project_every: int = 1
    projection_tolerance: float = 1e-12
    codegen: str = "auto"
    residual_bound: tuple[float, float] = (1e-3, 1e-3)
    energy: bool = False
    output_format: str = "csv"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ScenarioError(f"'dt' must be a positive number, got {self.dt}", key="simulation.dt")
        if self.integrator not in INTEGRATORS:
            raise ScenarioError(f"'integrator' must be one of {INTEGRATORS}", key="simulation.integrator")
        if self.drift not in DRIFT_CONTROLS:
            raise ScenarioError(f"'drift' must be one of {DRIFT_CONTROLS}", key="simulation.drift")
        if self.output_every < 1:
            raise ScenarioError("'output_every' must be >= 1", key="simulation.output_every")
        if self.project_every < 1:
            raise ScenarioError("'project_every' must be >= 1", key="simulation.project_every")
        if self.backend not in BACKENDS:
            raise ScenarioError(f"'backend' must be one of {BACKENDS}", key="simulation.backend")
        if self.codegen not in CODEGEN_MODES:
            raise ScenarioError(f"'codegen' must be one of {CODEGEN_MODES}", key="simulation.codegen")
        check_output_format(self.output_format)
        bound = tuple(self.residual_bound)
        if len(bound) != 2 or not all(isinstance(b, (int, float)) and b > 0.0 for b in bound):
            raise ScenarioError(
                "'residual_bound' must be two positive numbers (position m, angle rad; inf disables)",
                key="simulation.residual_bound",
            )

    def system_constraints(self) -> ConstraintOptions:
        """The constraint options the morphology's system is built with.

        ``constraints`` as given, except with ``drift="baumgarte"``: the NED form (the stabilisation acts on
        its rows) with the gains ``baumgarte``, the orientation rows and method of ``constraints`` (``"auto"``
        then serves the welds by the Udwadia–Kalaba reference; ``"composite"`` is refused by
        :class:`~murkit.sim.system.ConstraintOptions` with a ``ValueError``).

        Returns
        -------
        ConstraintOptions
        """
        c = self.constraints
        if self.drift != "baumgarte":
            return c
        return ConstraintOptions(
            form="ned", orientation=c.orientation, method=c.method, baumgarte=self.baumgarte
        )


def controller_period_steps(period: float, dt: float) -> int:
    """A controller period in whole steps (at least one), refusing what is no controller period.

    Parameters
    ----------
    period : float
        Control period, s.
    dt : float
        Step, s.

    Raises
    ------
    ScenarioError
        At ``controller.period`` for a period that is not a positive finite number of at most
        :data:`murkit.formats.limits.MAX_STEPS` steps (a longer one never runs: a mistake, not a controller).
    """
    steps = period / dt if math.isfinite(period) and period > 0 else math.nan
    if not (math.isfinite(steps) and steps <= MAX_STEPS):
        raise ScenarioError(
            f"the controller period must be a positive number of seconds, at most {MAX_STEPS} "
            f"steps of dt = {dt:g} s; got {period!r}",
            key="controller.period",
        )
    return max(1, round(steps))


Controller = Callable[[float, "Simulation"], None]
"""A control callback ``controller(t, sim)``; it may call :meth:`Simulation.set_pwm` / ``set_wrench``."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Event:
    """A connect or disconnect at time ``t`` (s) between modules ``a`` and ``b``.

    For a connect, ``point_n`` is the common point in {n} at that moment (m), or ``None`` for the midpoint
    between the two CoMs; the connection takes the current relative pose.

    Attributes
    ----------
    t : float
        Simulation time of the event, s; it is applied at the first step boundary no earlier than
        ``t - dt / 2`` (the nearest boundary; at once when that has passed).
    kind : str
        ``"connect"`` or ``"disconnect"`` (checked by :meth:`Simulation.schedule`).
    a, b : str
        Names of the two modules.
    point_n : (3,) array or None
        Connect only: the common (welding) point in {n}, m; None for the midpoint of the two CoMs.
    """

    t: float
    kind: str
    a: str
    b: str
    point_n: np.ndarray | None = None
