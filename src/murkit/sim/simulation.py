"""A running simulation of a morphology: step it, connect and disconnect, drive it (spec 02, "Simulator loop").

:class:`Simulation` is the one stateful object (it lives over time); its results are an immutable
:class:`~murkit.sim.trajectory.Trajectory`. :func:`simulate` runs a whole scenario.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError, SolverError
from murkit.kinematics.rotations import R_from_quat, euler_from_quat
from murkit.multibody.morphology import Connection, Morphology, connection_from_poses
from murkit.params.vehicle import Environment
from murkit.sim.compiled import CompiledStepper, build_stepper, pack_commands
from murkit.sim.inputs import ModuleInput
from murkit.sim.integrators import INTEGRATORS, integrate_adaptive, rk4_step
from murkit.sim.system import ConstraintOptions, MorphologySystem, applied_wrenches
from murkit.sim.trajectory import Trajectory

DRIFT_CONTROLS = ("projection", "baumgarte", "none")
BACKENDS = ("compiled", "numpy")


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
    output_every : int
        Record every k-th step.
    backend : ``"compiled"`` (default: one CasADi function per RK4 step, body-form welds) or ``"numpy"``
        (the straightforward reference). The compiled path is used only where it applies (fixed-step RK4,
        body form, no Baumgarte); otherwise the NumPy path runs.
    project_every : int
        Check the residuals every k-th step (drift ``"projection"``).
    projection_tolerance : float
        Project when the position residual (m) or attitude residual (rad) exceeds this; 0 = every check.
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


Controller = Callable[[float, "Simulation"], None]
"""A control callback ``controller(t, sim)``; it may call :meth:`Simulation.set_pwm` / ``set_wrench``."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Event:
    """A connect or disconnect at time ``t`` (s) between modules ``a`` and ``b``.

    For a connect, ``point_n`` is the common point in {n} at that moment (m), or ``None`` for the midpoint
    between the two CoMs; the connection takes the current relative pose.
    """

    t: float
    kind: str
    a: str
    b: str
    point_n: np.ndarray | None = None


class Simulation:
    """A running simulation of a morphology.

    Parameters
    ----------
    morphology : Morphology
        Modules and the connections at t = 0.
    X0 : (n, 13) array
        Initial states ``[p, q, v, w]``; must satisfy the connections (checked by the scenario loader).
    env : Environment
    inputs : mapping of module name to ModuleInput
    options : SimOptions
    """

    def __init__(
        self,
        morphology: Morphology,
        X0: np.ndarray,
        env: Environment | None = None,
        inputs: Mapping[str, ModuleInput] | None = None,
        options: SimOptions | None = None,
    ) -> None:
        self.options = options or SimOptions()
        constraint_opts = self.options.constraints
        if self.options.drift == "baumgarte":
            constraint_opts = ConstraintOptions(
                form="ned",
                orientation=constraint_opts.orientation,
                method=constraint_opts.method,
                baumgarte=self.options.baumgarte,
            )
        self.system = MorphologySystem(
            morphology=morphology, env=env or Environment(), options=constraint_opts
        )
        X0 = np.array(X0, dtype=float)
        if X0.shape != (self.system.n, 13) or not np.all(np.isfinite(X0)):
            raise ScenarioError(
                f"initial state must be {self.system.n} finite rows of 13 entries", key="modules"
            )
        for i in range(X0.shape[0]):
            X0[i, 3:7] /= np.linalg.norm(X0[i, 3:7])
        self.X = X0
        self.t = 0.0
        self.steps = 0
        names = morphology.names
        inputs = dict(inputs or {})
        for key in inputs:
            if key not in names:
                raise ScenarioError(f"inputs for unknown module '{key}'", key=f"inputs.{key}")
        self._wrench = np.zeros((self.system.n, 6))
        self._pwm: dict[int, np.ndarray] = {}
        self._tables: dict[int, ModuleInput] = {}
        for name, inp in inputs.items():
            i = morphology.index(name)
            self._wrench[i] = inp.wrench
            if inp.pwm_values is not None:
                n_thr = len(morphology.modules[i].thrusters)
                if inp.n_pwm != n_thr:
                    raise ScenarioError(
                        f"module '{name}' has {n_thr} thrusters but {inp.n_pwm} PWM values were given",
                        key=f"inputs.{name}.pwm",
                    )
                self._tables[i] = inp
        self._events: list[Event] = []
        self.event_log: list[dict[str, Any]] = []
        self._controller: Controller | None = None
        self._controller_period = 0
        self._rows: list[np.ndarray] = []
        self._residual_rows: list[np.ndarray] = []
        self._fc_rows: list[np.ndarray] = []
        self._last_thrusts: dict[int, np.ndarray] = {}
        self._last_fc = np.zeros(6 * self.system.n)
        self.max_residuals = np.zeros(4)
        self._wall = 0.0
        self._stepper: CompiledStepper | None = None
        self._refresh_stepper()
        # velocities inconsistent with the initial connections are projected (momentum-conserving, spec 02)
        self.X = self.system.project_velocities(self.X)
        self._record()

    def _use_compiled(self) -> bool:
        o = self.options
        return (
            o.backend == "compiled"
            and o.integrator == "rk4"
            and self.system.options.form == "body"
            and self.system.options.baumgarte is None
        )

    def _refresh_stepper(self) -> None:
        self._stepper = build_stepper(self.system, self.options.dt) if self._use_compiled() else None

    # --- driving -------------------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Module names in state order."""
        return self.system.morphology.names

    @property
    def connections(self) -> tuple[Connection, ...]:
        """Current connections."""
        return self.system.morphology.connections

    def state(self, name: str) -> np.ndarray:
        """Current state ``[p, q, v, w]`` (13,) of a module (a copy)."""
        return np.asarray(self.X[self.system.morphology.index(name)].copy())

    def set_wrench(self, name: str, wrench: Sequence[float]) -> None:
        """Hold an external body wrench (6,) on a module from now on."""
        self._wrench[self.system.morphology.index(name)] = np.asarray(wrench, dtype=float)

    def set_pwm(self, name: str, pwm_us: Sequence[float] | np.ndarray) -> None:
        """Hold PWM commands (us, one per thruster) on a module from now on (replaces any table)."""
        i = self.system.morphology.index(name)
        cmd = np.asarray(pwm_us, dtype=float).reshape(-1)
        if cmd.shape[0] != len(self.system.morphology.modules[i].thrusters) or not np.all(np.isfinite(cmd)):
            raise ScenarioError(
                f"module '{name}' needs {len(self.system.morphology.modules[i].thrusters)} PWM values"
            )
        self._tables.pop(i, None)
        self._pwm[i] = cmd

    def set_controller(self, controller: Controller, period: float) -> None:
        """Call ``controller(t, sim)`` every ``period`` s (rounded to whole steps); commands are held between."""
        self._controller = controller
        self._controller_period = max(1, round(period / self.options.dt))

    def schedule(self, event: Event) -> None:
        """Schedule a connect/disconnect event."""
        if event.kind not in ("connect", "disconnect"):
            raise ScenarioError(f"unknown event '{event.kind}'", key="events")
        self._events.append(event)
        self._events.sort(key=lambda e: e.t)

    def connect(self, a: str, b: str, point_n: np.ndarray | None = None) -> Connection:
        """Weld two modules now at their current relative pose, projecting velocities (momentum-conserving).

        Parameters
        ----------
        a, b : module names
        point_n : (3,) common point in {n}, m; default the midpoint of the two CoMs.
        """
        ia, ib = self.system.morphology.index(a), self.system.morphology.index(b)
        if point_n is None:
            point_n = 0.5 * (self.X[ia, 0:3] + self.X[ib, 0:3])
        conn = connection_from_poses(
            a, b, self.X[ia, 0:3], self.X[ia, 3:7], self.X[ib, 0:3], self.X[ib, 3:7], point_n
        )
        self.system = self.system.with_connections((*self.connections, conn))
        self.X = self.system.project_velocities(self.X)
        self._refresh_stepper()
        self.event_log.append(
            {"t": self.t, "type": "connect", "between": [a, b], "point_n": np.asarray(point_n)}
        )
        return conn

    def disconnect(self, a: str, b: str) -> None:
        """Break the connection between two modules now."""
        pair = {a, b}
        kept = tuple(c for c in self.connections if {c.a, c.b} != pair)
        if len(kept) == len(self.connections):
            raise ScenarioError(f"no connection between '{a}' and '{b}' to break", key="events")
        self.system = self.system.with_connections(kept)
        self._refresh_stepper()
        self.event_log.append({"t": self.t, "type": "disconnect", "between": [a, b]})

    # --- stepping -------------------------------------------------------------------------------------------
    def _commands(self, t: float) -> dict[int, np.ndarray]:
        cmds = dict(self._pwm)
        for i, table in self._tables.items():
            value = table.pwm_at(t)
            if value is not None:
                cmds[i] = value
        return cmds

    def _rhs_flat(self, cmds: dict[int, np.ndarray]) -> Callable[[float, np.ndarray], np.ndarray]:
        n = self.system.n

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            X = x.reshape(n, 13)
            tau, thrusts = applied_wrenches(self.system, X, self._wrench, cmds)
            Xdot, acc = self.system.rhs(X, tau)
            self._last_thrusts = thrusts
            self._last_fc = acc.f_c
            return Xdot.reshape(-1)

        return rhs

    def _apply_events(self) -> None:
        while self._events and self._events[0].t <= self.t + 0.5 * self.options.dt:
            ev = self._events.pop(0)
            if ev.kind == "connect":
                self.connect(ev.a, ev.b, ev.point_n)
            else:
                self.disconnect(ev.a, ev.b)

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` fixed steps of ``dt`` (events, controller, integration, drift control, output)."""
        dt = self.options.dt
        start = time.perf_counter()
        for _ in range(n_steps):
            self._apply_events()
            if self._controller is not None and self.steps % self._controller_period == 0:
                self._controller(self.t, self)
            cmds = self._commands(self.t)
            rhs = self._rhs_flat(cmds)
            x = self.X.reshape(-1)
            if self._stepper is not None:
                w, u = pack_commands(self._stepper, self._wrench, cmds)
                x_next = np.asarray(self._stepper.step(x, w, u)).reshape(-1)
            elif self.options.integrator == "rk4":
                x_next = rk4_step(rhs, self.t, x, dt)
            else:
                xs, _ = integrate_adaptive(
                    rhs, self.t, x, np.array([self.t + dt]), rtol=self.options.rtol, atol=self.options.atol
                )
                x_next = xs[-1]
            X = x_next.reshape(self.system.n, 13)
            if not np.all(np.isfinite(X)):
                bad = self.names[int(np.argmax(~np.all(np.isfinite(X), axis=1)))]
                raise SolverError(f"state of module '{bad}' became non-finite at t = {self.t + dt:.6g} s")
            if self.options.renormalise:
                X[:, 3:7] /= np.linalg.norm(X[:, 3:7], axis=1, keepdims=True)
            self.steps += 1
            if (
                self.options.drift == "projection"
                and self.connections
                and self.steps % self.options.project_every == 0
                and max(self.system.quick_residual(X)) > self.options.projection_tolerance
            ):
                X = self.system.project_positions(X)
            self.X = X
            self.t = self.steps * dt
            # evaluate outputs (thrusts, constraint forces) at the new state for the record
            if self.steps % self.options.output_every == 0:
                self._evaluate_outputs(rhs)
                self._record()
        self._wall += time.perf_counter() - start

    def _evaluate_outputs(self, rhs: Callable[[float, np.ndarray], np.ndarray]) -> None:
        if self._stepper is None:
            rhs(self.t, self.X.reshape(-1))
            return
        cmds = self._commands(self.t)
        w, u = pack_commands(self._stepper, self._wrench, cmds)
        thrusts, f_c = self._stepper.outputs(self.X.reshape(-1), w, u)
        thrusts = np.asarray(thrusts).reshape(-1)
        self._last_fc = np.asarray(f_c).reshape(-1)
        self._last_thrusts = {}
        j0 = 0
        for i, k in enumerate(self._stepper.n_thrusters):
            if k:
                self._last_thrusts[i] = thrusts[j0 : j0 + k]
                j0 += k

    def run_until(self, t_end: float, progress: Any = None) -> None:
        """Step until ``t_end`` (s); ``progress`` is an optional tqdm-like bar updated in simulated seconds."""
        n_total = round(t_end / self.options.dt) - self.steps
        chunk = max(1, round(0.5 / self.options.dt))
        done = 0
        while done < n_total:
            k = min(chunk, n_total - done)
            self.step(k)
            done += k
            if progress is not None:
                progress.update(k * self.options.dt)
        self._apply_events()

    def _record(self) -> None:
        n = self.system.n
        row = [self.t]
        cmds = self._commands(self.t)
        for i in range(n):
            x = self.X[i]
            eul = np.asarray(euler_from_quat(NUMPY, x[3:7]))
            row.extend(x[0:7].tolist())
            row.extend(eul.tolist())
            row.extend(x[7:13].tolist())
        pwm_cols: list[float] = []
        for i, mod in enumerate(self.system.morphology.modules):
            k = len(mod.thrusters)
            if k:
                cmd = cmds.get(i)
                pwm_cols.extend((cmd if cmd is not None else np.full(k, np.nan)).tolist())
                th = self._last_thrusts.get(i)
                pwm_cols.extend((th if th is not None and cmd is not None else np.full(k, np.nan)).tolist())
        row.extend(pwm_cols)
        self._rows.append(np.asarray(row))
        res = np.asarray(self.system.residuals(self.X))
        self.max_residuals = np.maximum(self.max_residuals, res)
        self._residual_rows.append(np.concatenate([[self.t], res]))
        self._fc_rows.append(np.concatenate([[self.t], self._last_fc]))

    def trajectory(self, name: str = "run") -> Trajectory:
        """The recorded results so far, as an immutable Trajectory."""
        mods = self.system.morphology.modules
        return Trajectory(
            name=name,
            module_names=tuple(m.name for m in mods),
            thruster_counts=tuple(len(m.thrusters) for m in mods),
            data=np.vstack(self._rows),
            residuals=np.vstack(self._residual_rows),
            constraint_forces=np.vstack(self._fc_rows),
            events=tuple(self.event_log),
            max_residuals=(
                float(self.max_residuals[0]),
                float(self.max_residuals[1]),
                float(self.max_residuals[2]),
                float(self.max_residuals[3]),
            ),
            wall_time=self._wall,
            steps=self.steps,
            dt=self.options.dt,
            integrator=self.options.integrator,
        )


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a NumPy quaternion (convenience for users)."""
    return np.asarray(R_from_quat(NUMPY, q))


def simulate(
    morphology: Morphology,
    X0: np.ndarray,
    duration: float,
    *,
    env: Environment | None = None,
    inputs: Mapping[str, ModuleInput] | None = None,
    events: Sequence[Event] = (),
    options: SimOptions | None = None,
    controller: tuple[Controller, float] | None = None,
    name: str = "run",
    progress: Any = None,
) -> Trajectory:
    """Simulate a morphology for ``duration`` seconds and return the Trajectory.

    Parameters
    ----------
    morphology, X0, env, inputs, options : see :class:`Simulation`
    duration : float
        Simulated time, s.
    events : connect/disconnect events
    controller : (callback, period in s) or None
    name : run name stored in the result
    progress : optional tqdm-like bar
    """
    sim = Simulation(morphology, X0, env=env, inputs=inputs, options=options)
    for ev in events:
        sim.schedule(ev)
    if controller is not None:
        sim.set_controller(*controller)
    sim.run_until(duration, progress=progress)
    return sim.trajectory(name)
