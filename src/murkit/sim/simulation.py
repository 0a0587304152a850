"""A running simulation of a morphology: step it, connect and disconnect, drive it (spec 02, "Simulator loop").

:class:`Simulation` is the one stateful object (it lives over time): the run itself, its inputs
(:class:`~murkit.sim.inputs.HeldInputs`), events, controller schedule and the hand-off of its samples to the
recorder (:mod:`murkit.sim.recorder`); its results are an immutable :class:`~murkit.sim.trajectory.Trajectory`.
:func:`simulate` runs a whole scenario.

Stepping is done in chunks (:mod:`murkit.sim.chunks`): between two controller calls or events the steps run
inside one call of an engine (the compiled :class:`~murkit.sim.codegen.runner.StepRunner`, which also checks the
weld residuals after every ``project_every``-th step and projects, or the NumPy reference with
``backend="numpy"``, which stops where a projection is due), so Python is paid per chunk, not per step, and
checked for numerical faults after it (:mod:`murkit.sim.numerical_faults`; energy: :mod:`murkit.sim.energy`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.interrupt import deferred_interrupts
from murkit.multibody.morphology import Connection, Morphology, connection_from_poses
from murkit.params.vehicle import Environment
from murkit.results.decimate import DecimatedTable
from murkit.sim.chunks import ChunkEngine, Engines, chunk_samples, steps_to_next_stop
from murkit.sim.codegen import StepRunner
from murkit.sim.constraint_methods import method_name
from murkit.sim.energy import ElectricalMeter, EnergyAccount, EnergyBalance, stored_total
from murkit.sim.inputs import HeldInputs, ModuleInput, checked_values
from murkit.sim.integrators import renormalise_quaternions
from murkit.sim.numerical_faults import (
    WRENCH_TERMS,
    Fault,
    chunk_residual_fault,
    nonfinite_input_fault,
    nonfinite_state_fault,
)
from murkit.sim.options import SAMPLE_BLOCK, Controller, Event, SimOptions, controller_period_steps
from murkit.sim.recorder import Recorder, SampleObserver, StreamWriter
from murkit.sim.rows import result_headers
from murkit.sim.runaway import RunawayWatch
from murkit.sim.system import MorphologySystem
from murkit.sim.trajectory import Trajectory
from murkit.sim.water import WaterWatch
from murkit.sim.weld_reach import check_weld_reach

__all__ = ["Event", "SimOptions", "Simulation"]


class Simulation:
    """A running simulation of a morphology.

    Each chunk of steps (with its controller call and recording) runs inside
    :func:`~murkit.interrupt.deferred_interrupts`: under :func:`~murkit.interrupt.signal_handlers` a
    SIGINT/SIGTERM interrupts between chunks, never inside one.

    Parameters
    ----------
    morphology : Morphology
        Modules and the connections at t = 0.
    X0 : (n, 13) array
        Initial states ``[p, q, v, w]``; must satisfy the connections (checked by the scenario loader).
    env : Environment
    inputs : mapping of module name to ModuleInput
    options : SimOptions
    stream_to : path or None
        Result folder to stream ``trajectory.csv``, ``residuals.csv`` and ``constraint_forces.csv`` to while
        running (complete rows, flushed about every second; the files must not exist yet). The trajectory then
        keeps only its last row in memory (see :class:`Trajectory`); call :meth:`close` at the end.
    observer : :data:`~murkit.sim.recorder.SampleObserver` or None
        Called with the samples as they are recorded (``murkit simulate --live`` shows them in Foxglove).

    Attributes
    ----------
    water_warnings : list of dict
        Hulls wholly above ``z = 0`` in a run without a water surface (:mod:`murkit.sim.water`; not events).
    fault : Fault or None
        Why the run stopped, when a step raised :class:`~murkit.errors.SolverError` for a numerical fault
        (non-finite state or command, weld residual over ``SimOptions.residual_bound``; :mod:`murkit.sim.numerical_faults`).
        The state, time and recorded rows are those of the last good step.
    """

    def __init__(
        self,
        morphology: Morphology,
        X0: np.ndarray,
        env: Environment | None = None,
        inputs: Mapping[str, ModuleInput] | None = None,
        options: SimOptions | None = None,
        stream_to: str | Path | None = None,
        observer: SampleObserver | None = None,
    ) -> None:
        self.options = options or SimOptions()
        self.system = MorphologySystem(
            morphology=morphology, env=env or Environment(), options=self.options.system_constraints()
        )
        X0 = np.array(X0, dtype=float)
        if X0.shape != (self.system.n, 13) or not np.all(np.isfinite(X0)):
            raise ScenarioError(
                f"initial state must be {self.system.n} finite rows of 13 entries", key="modules"
            )
        self.X = renormalise_quaternions(NUMPY, X0.reshape(-1), self.system.n).reshape(-1, 13)
        self.t = 0.0
        self.steps = 0
        names = morphology.names
        inputs = dict(inputs or {})
        for key in inputs:
            if key not in names:
                raise ScenarioError(f"inputs for unknown module '{key}'", key=f"inputs.{key}")
        self._inputs = HeldInputs([m.thrusters for m in morphology.modules])
        for name, inp in inputs.items():
            self._inputs.use(morphology.index(name), name, inp)
        self._n_thr = self._inputs.n_thr
        self._pwm_saturated = dict.fromkeys(names, 0)
        self._events: list[Event] = []
        self.event_log: list[dict[str, Any]] = []
        self._controller: Controller | None = None
        self._controller_period = 0
        self._names = tuple(names)
        self._index = {name: i for i, name in enumerate(names)}
        self._wall = 0.0
        self.fault: Fault | None = None
        self._water = WaterWatch(morphology, self.system.env, unit_quaternions=self.options.renormalise)
        self.water_warnings: list[dict[str, Any]] = []
        held = self._inputs
        self._engines = Engines(self.options, held.commands, held.voltages if held.v_modules else None)
        self._engine: ChunkEngine = self._engines.engine(self.system)
        self._methods = [method_name(self.system)]
        writer = None
        if stream_to is not None:
            headers = result_headers(names, self._n_thr)
            writer = StreamWriter(Path(stream_to), headers, file_format=self.options.output_format)
        self._rec = Recorder(len(names), self._n_thr, SAMPLE_BLOCK, writer, observer, len(held.v_modules))
        # velocities inconsistent with the initial connections are projected (momentum-conserving, spec 02)
        self.X = self.system.project_velocities(self.X)
        meter = ElectricalMeter(held.thrusters, held.v_modules)
        self._energy = EnergyAccount(self.system, self.X, meter) if self.options.energy else None
        self._sizes = np.array([np.asarray(m.size, dtype=float) for m in morphology.modules])
        self._in_current = any(np.any(t.v_c_n != 0.0) for t in self.system.terms)
        self._runaway = RunawayWatch(names, self._sizes, self.system)
        # without a current the balance closes and is checked after every chunk (murkit.sim.runaway)
        self._balance_checked = self._energy if not self._in_current else None
        self._sample(0.0, self.X.reshape(1, -1), held.command_rows(np.zeros(1)))

    def engine_summary(self) -> dict[str, Any]:
        """``summary.json``'s ``engine``, ``compile_time_s`` and ``compile_cache_hit`` (:mod:`murkit.sim.codegen.runner`)."""
        return self._engines.summary()

    def constraint_summary(self) -> dict[str, str]:
        """``summary.json``'s ``constraint_method``: the run's methods in order, joined by ``+`` (``"none+composite"``).

        :func:`murkit.sim.constraint_methods.method_name` names them; ``"none"`` is a set without connections.
        """
        return {"constraint_method": "+".join(dict.fromkeys(self._methods))}

    def _refresh_engine(self) -> None:
        """The chunk engine of the current connection set (:class:`~murkit.sim.chunks.Engines`)."""
        self._engine = self._engines.engine(self.system)
        self._methods.append(method_name(self.system))

    # --- driving -------------------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Module names in state order."""
        return self._names

    @property
    def connections(self) -> tuple[Connection, ...]:
        """Current connections."""
        return self.system.morphology.connections

    @property
    def supply_voltages(self) -> dict[str, float]:
        """Supply voltage (V) held over the step that starts now, per module with a voltage-dependent map.

        Its input's constant or time table at :attr:`t`, else its maps' nominal voltage (not clamped; the maps
        clamp); modules whose maps ignore voltage are absent (:meth:`~murkit.sim.inputs.HeldInputs.voltages`).
        """
        return {self._names[i]: v for i, v in self._inputs.voltages(self.t).items()}

    @property
    def max_residuals(self) -> np.ndarray:
        """Worst residuals so far (position m, angle rad, their rates), recorded samples and projections."""
        self._flush_samples()
        return self._rec.max_res

    @property
    def runner(self) -> StepRunner | None:
        """The compiled runner of the current connection set (None on the NumPy path)."""
        return self._engine.runner

    def _module(self, name: str) -> int:
        i = self._index.get(name)  # else morphology.index raises the ScenarioError naming the modules
        return self.system.morphology.index(name) if i is None else i

    def state(self, name: str) -> np.ndarray:
        """Current state ``[p, q, v, w]`` (13,) of a module (a copy).

        Parameters
        ----------
        name : str
            Module name (:attr:`names`); an unknown name raises :class:`~murkit.errors.ScenarioError`.

        Returns
        -------
        (13,) array
            ``[p_n (3) m, q (4, scalar first, body->NED), v_b (3) m/s, w_b (3) rad/s]``.
        """
        return np.array(self.X[self._module(name)])

    def set_wrench(self, name: str, wrench: Sequence[float] | np.ndarray) -> None:
        """Hold an external body wrench (6,) on a module from now on.

        Parameters
        ----------
        name : str
            Module name (:attr:`names`); an unknown name raises :class:`~murkit.errors.ScenarioError`.
        wrench : (6,) array_like
            ``[X, Y, Z, K, M, N]`` in the module's {b}, N and N m; replaces the wrench held so far (thruster
            wrenches are added to it).

        Raises
        ------
        ScenarioError, SolverError
            For an unknown module or a wrong shape; for a non-finite entry (a numerical fault of the caller, e.g.
            a controller: recorded in :attr:`fault`).
        """
        i = self._module(name)
        w, bad = checked_values(name, wrench, WRENCH_TERMS, "a wrench")
        if bad:
            self._input_fault(name, bad, "wrench")
        self._inputs.wrench[i] = w

    def _input_fault(self, name: str, terms: Sequence[str], what: str) -> None:
        self.fault = nonfinite_input_fault(name, terms, what, t=self.t, step=self.steps)
        raise self.fault.error()

    @property
    def pwm_saturations(self) -> dict[str, int]:
        """Commands of :meth:`set_pwm` clamped to a thruster's ``[pwm_min_us, pwm_max_us]``, per module."""
        return dict(self._pwm_saturated)

    def set_pwm(self, name: str, pwm_us: Sequence[float] | np.ndarray) -> None:
        """Hold PWM commands (us, one per thruster) on a module from now on (replaces any table).

        A command outside a thruster's ``[pwm_min_us, pwm_max_us]`` is clamped to it, as the ESC does, and
        counted in :attr:`pwm_saturations` (the thrust maps are not extrapolated).

        Parameters
        ----------
        name : str
            Module name (:attr:`names`); an unknown name raises :class:`~murkit.errors.ScenarioError`.
        pwm_us : (n_thrusters,) array_like
            PWM pulse width per thruster of the module, in the order of its thrusters, us.

        Raises
        ------
        ScenarioError, SolverError
            For an unknown module or a wrong number of values; for a non-finite command (a numerical fault,
            recorded in :attr:`fault`).
        """
        i = self._module(name)
        terms = [f"pwm{j + 1}" for j in range(self._n_thr[i])]
        cmd, bad = checked_values(name, pwm_us, terms, "a PWM command")
        if bad:
            self._input_fault(name, bad, "PWM command")
        self._pwm_saturated[name] += self._inputs.hold_pwm(i, cmd)

    def set_controller(self, controller: Controller, period: float) -> None:
        """Call ``controller(t, sim)`` every ``period`` s (rounded to whole steps); commands are held between.

        Parameters
        ----------
        controller : callable
            ``controller(t, sim) -> None`` with the simulation time ``t`` (s) and this simulation; it acts
            through :meth:`set_pwm` / :meth:`set_wrench`. Called by :meth:`step` at every step boundary whose
            step count is a multiple of the period (after the events due there, before the steps that follow;
            t = 0 for a new simulation).
        period : float
            Control period, s; rounded to a whole number of steps ``dt`` (at least one).

        Raises
        ------
        ScenarioError
            For a period that is not a positive finite number of at most
            :data:`murkit.formats.limits.MAX_STEPS` steps (a longer one never runs: a mistake, not a controller).
        """
        self._controller_period = controller_period_steps(period, self.options.dt)
        self._controller = controller

    def schedule(self, event: Event) -> None:
        """Schedule a connect/disconnect event.

        Parameters
        ----------
        event : Event
            Applied by :meth:`step` / :meth:`run_until` at the first step boundary no earlier than
            ``event.t - dt / 2`` (see :class:`Event`).

        Raises
        ------
        ScenarioError
            For a kind other than ``"connect"`` or ``"disconnect"``.
        """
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
        check_weld_reach(
            a, b, self.X[ia, 0:3], self.X[ib, 0:3], self._sizes[ia], self._sizes[ib], point_n, t=self.t
        )
        conn = connection_from_poses(
            a, b, self.X[ia, 0:3], self.X[ia, 3:7], self.X[ib, 0:3], self.X[ib, 3:7], point_n
        )
        self._flush_samples()
        e_before = stored_total(self.system, self.X) if self._energy is not None else 0.0
        self.system = self.system.with_connections((*self.connections, conn))
        self.X = self.system.project_velocities(self.X)
        if self._energy is not None:
            self._energy.add_projection(e_before, stored_total(self.system, self.X))
        self._refresh_engine()
        self.event_log.append(
            {"t": self.t, "type": "connect", "between": [a, b], "point_n": np.asarray(point_n)}
        )
        return conn

    def disconnect(self, a: str, b: str) -> None:
        """Break the connection between two modules now.

        Parameters
        ----------
        a, b : str
            Names of the two modules (in either order).

        Raises
        ------
        ScenarioError
            When the two modules are not connected.
        """
        pair = {a, b}
        kept = tuple(c for c in self.connections if {c.a, c.b} != pair)
        if len(kept) == len(self.connections):
            raise ScenarioError(f"no connection between '{a}' and '{b}' to break", key="events")
        self._flush_samples()
        self.system = self.system.with_connections(kept)
        self._refresh_engine()
        self.event_log.append({"t": self.t, "type": "disconnect", "between": [a, b]})

    # --- stepping -------------------------------------------------------------------------------------------
    def _apply_events(self) -> None:
        while self._events and self._events[0].t <= self.t + 0.5 * self.options.dt:
            ev = self._events.pop(0)
            if ev.kind == "connect":
                self.connect(ev.a, ev.b, ev.point_n)
            else:
                self.disconnect(ev.a, ev.b)

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` fixed steps of ``dt`` (events, controller, integration, drift control, output).

        Parameters
        ----------
        n_steps : int
            Number of steps of ``SimOptions.dt`` to integrate (0 or less: no step is taken).

        Raises
        ------
        SolverError
            At a numerical fault (recorded in :attr:`fault`; the steps before it are kept).
        """
        start = time.perf_counter()
        remaining = n_steps
        last_control = -1
        try:
            while remaining > 0:
                # one chunk (events, controller call, integration, recording) is never cut by SIGINT/SIGTERM
                with deferred_interrupts():
                    self._apply_events()
                    period = self._controller_period
                    if (
                        self._controller is not None
                        and self.steps % period == 0
                        and last_control != self.steps
                    ):
                        last_control = self.steps
                        self._controller(self.t, self)
                    # steps until the next controller call or event is due (murkit.sim.chunks)
                    every = self._controller_period if self._controller is not None else None
                    t_event = self._events[0].t if self._events else None
                    k = min(remaining, steps_to_next_stop(self.steps, self.options.dt, every, t_event))
                    remaining -= self._advance(k)
            with deferred_interrupts():
                if self._rec.writer is not None and self._rec.writer.due():
                    self._flush_samples()
                    self._rec.writer.flush()
        finally:
            self._wall += time.perf_counter() - start

    def _advance(self, k: int) -> int:
        """Integrate up to k steps, project where due, buffer the output samples; returns the steps done.

        Stops at a numerical fault (non-finite state, weld residual over ``residual_bound``): the steps before
        the bad one are kept, :attr:`fault` is set and SolverError raised.
        """
        dt, s0, n = self.options.dt, self.steps, self.system.n
        o = self.options
        # composite rigid bodies rebuild the module states on the welds every step: nothing drifts to check
        projecting = o.drift == "projection" and self.connections and self.system.components is None
        check = o.project_every if projecting else 0
        tol = o.projection_tolerance
        held = self._inputs
        U_all = held.command_rows((s0 + np.arange(k + 1)) * dt) if held.varying else held.held_row()
        W = self._inputs.wrench.reshape(-1)
        chunk = self._engine.advance(self.X.reshape(-1), W, U_all, k, s0=s0, check_every=check, tol=tol)
        done, out, info = chunk.done, chunk.out, chunk.info
        bad = info[2] != 0.0
        # worst residual before the projections of this chunk
        pre = (float(info[0]), float(info[1])) if check > 0 else None
        if info[3] > 0:  # projections done inside: fold the residuals seen before them into the report
            self._rec.max_res[:2] = np.maximum(self._rec.max_res[:2], info[:2])
        over = (
            check > 0
            and not bad
            and not self._engine.projects
            and (info[4] > tol or info[5] > tol)
            and (s0 + done) % check == 0
        )
        # a residual over its bound before the first non-finite state is the earlier fault
        kept = done - 1 if bad else done
        located = None
        if self.connections:  # nothing to measure without welds
            located = chunk_residual_fault(
                self.system, self.X.reshape(-1), out, kept, W, U_all,
                last_residuals=self._engine.residuals, step_fn=self._engine.step_fn, pre=pre,
                bound=o.residual_bound, s0=s0, dt=dt, projected=o.drift == "projection",
            )  # fmt: skip
        if located is not None:
            self._stop(s0, located[0], out, U_all, chunk.work, located[1])
        if bad:
            X_good = out[done - 2] if done > 1 else self.X.reshape(-1)
            fault = nonfinite_state_fault(
                self.names, out[done - 1].reshape(n, 13), X_good.reshape(n, 13), step=s0 + done, dt=dt
            )
            self._stop(s0, done - 1, out, U_all, chunk.work, fault)
        grounded, keep = self._water.scan(out[:done], s0, dt, self.event_log, self.water_warnings)
        if grounded is not None:
            self._stop(s0, keep, out, U_all, chunk.work, grounded)
        if over:
            out[done - 1] = self._project(out[done - 1].reshape(n, 13)).reshape(-1)
        self._finish(s0, done, out, U_all, chunk.work)
        self._check_runaway()
        return done

    def _check_runaway(self) -> None:
        """Stop as failed when the state or the energy balance has left physics (:mod:`murkit.sim.runaway`)."""
        fault = self._runaway.check(
            self.system, self.X, self._balance_checked, t=self.t, step=self.steps, dt=self.options.dt
        )
        if fault is not None:
            self.fault = fault
            raise fault.error()

    def _project(self, X: np.ndarray) -> np.ndarray:
        """The drift projection the NumPy engine leaves to the caller (residuals recorded, energy counted)."""
        self._rec.max_res = np.maximum(self._rec.max_res, self.system.residuals_batch(X[None])[0])
        X_new = self.system.project_positions(X)
        if self._energy is not None:
            self._energy.add_projection(stored_total(self.system, X), stored_total(self.system, X_new))
        return X_new

    def _stop(
        self, s0: int, keep: int, out: np.ndarray, U_all: np.ndarray, E: np.ndarray, fault: Fault
    ) -> None:
        """Keep the ``keep`` good steps of a chunk, record the fault and raise it."""
        self._finish(s0, keep, out, U_all, E)
        self.fault = fault
        raise fault.error()

    def _finish(self, s0: int, done: int, out: np.ndarray, U_all: np.ndarray, E: np.ndarray) -> None:
        """Take the state after ``done`` steps, add their work increments and buffer their output samples."""
        if done <= 0:
            return
        samples = chunk_samples(s0, done, self.options.output_every, self.options.dt, out, U_all)
        if samples is not None:
            self._sample(*samples)
        if self._energy is not None:
            self._energy.add_work(E[:done])
            if self._energy.meter is not None:
                self._energy.meter.add(U_all, done, self.options.dt)
        self.X = out[done - 1].reshape(self.system.n, 13).copy()
        self.steps = s0 + done
        self.t = self.steps * self.options.dt

    def energy(self) -> EnergyBalance:
        """The energy balance so far (:mod:`murkit.sim.energy`); needs ``SimOptions(energy=True)``."""
        if self._energy is None:
            raise ValueError("energy accounting is off: run with SimOptions(energy=True)")
        return self._energy.balance(self.system, self.X, self.t)

    def run_until(self, t_end: float, progress: Any = None) -> None:
        """Step until ``t_end`` (s); ``progress`` is an optional tqdm-like bar updated in simulated seconds.

        Events due at the end time are applied before returning.

        Parameters
        ----------
        t_end : float
            Absolute simulation time to reach, s (rounded to a whole number of steps; at or before the current
            time no step is taken).
        progress : object with ``update(seconds)``, or None
            Updated with the simulated seconds of every chunk of about 0.5 s.
        """
        n_total = round(t_end / self.options.dt) - self.steps
        self._engines.plan(self.steps + max(0, n_total))
        chunk = max(1, round(0.5 / self.options.dt))
        done = 0
        while done < n_total:
            k = min(chunk, n_total - done)
            self.step(k)
            done += k
            if progress is not None:
                progress.update(k * self.options.dt)
        self._apply_events()
        if self._rec.writer is not None and n_total > 0:
            # the run's last rows on disk before returning: the writer thread's work counts as stepping time
            start = time.perf_counter()
            with deferred_interrupts():
                self._flush_samples()
                self._rec.writer.flush()
            self._wall += time.perf_counter() - start

    # --- recording ------------------------------------------------------------------------------------------
    def keep_display_rows(self, t_end: float, max_rows: int, exact: Callable[[str], bool]) -> bool:
        """Reduce a streamed run's rows for display as written (:meth:`display_rows`); False for one in memory.

        Parameters
        ----------
        t_end : float
            The time the run will be stepped to (ask before the first step), s.
        max_rows, exact
            As :func:`murkit.results.decimate.read_decimated`'s.
        """
        every, n_end = self.options.output_every, round(t_end / self.options.dt)
        return self._rec.keep_display_rows(max(0, n_end // every - self.steps // every), max_rows, exact)

    def display_rows(self) -> DecimatedTable | None:
        """The rows of :meth:`keep_display_rows` once written; None without, or for a run ended elsewhere."""
        with deferred_interrupts():
            self._flush_samples()
            return self._rec.display_rows()

    def close(self) -> None:
        """Write the remaining samples and close the streamed files (no-op without ``stream_to``)."""
        with deferred_interrupts():
            self._flush_samples()
            self._rec.close()

    def trajectory(self, name: str = "run") -> Trajectory:
        """The recorded results so far, as an immutable Trajectory (streamed files are flushed first).

        Parameters
        ----------
        name : str
            Run name stored in the result (``Trajectory.name``, the ``name`` of ``summary.json``).
        """
        with deferred_interrupts():
            return self._trajectory(name)

    def _sample(self, t: Any, Xs: np.ndarray, U: np.ndarray) -> None:
        """Buffer output samples: times (m,) in s, flat states (m, 13n) and the PWM at those times."""
        self._rec.add(t, Xs, self._inputs.wrench.reshape(-1), U, self._inputs.mask, self._engine.outputs)

    def _flush_samples(self) -> None:
        """Turn the buffered samples into result rows and store or stream them."""
        self._rec.flush(self._engine.outputs)

    def _trajectory(self, name: str) -> Trajectory:
        self._flush_samples()
        o = self.options
        return self._rec.trajectory(
            name, self.names, events=tuple(self.event_log), wall_time=self._wall, steps=self.steps, dt=o.dt,
            integrator=o.integrator,
        )  # fmt: skip
