"""A running simulation of a morphology: step it, connect and disconnect, drive it (spec 02, "Simulator loop").

:class:`Simulation` is the one stateful object (it lives over time); its results are an immutable
:class:`~murkit.sim.trajectory.Trajectory`. :func:`simulate` runs a whole scenario.

Stepping is done in chunks: between two controller calls or events the steps run inside one call of the
compiled code (:class:`~murkit.sim.codegen.runner.StepRunner`, which also checks the weld residuals after every
``project_every``-th step and stops where a projection is due), so Python is paid per chunk, not per step.
Output samples are buffered as raw states and commands and turned into result rows in blocks (Euler angles,
thrusts, constraint forces and residuals vectorised), in memory or streamed to disk (``stream_to``). The
NumPy reference (``backend="numpy"``) follows the same sequence one step at a time in Python.

After each chunk the run is checked for numerical faults (:mod:`murkit.sim.numerical_faults`): the compiled loop stops at
the first non-finite state, and a weld residual over the bound is located to its step (among the stored states,
or by re-running the chunk step by step in CasADi's virtual machine when the stored states are projected).
With ``SimOptions(energy=True)`` the work of the thrusters and external wrenches and the damping dissipation
are integrated inside each step (:mod:`murkit.sim.energy`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.formats.limits import MAX_STEPS
from murkit.interrupt import deferred_interrupts
from murkit.kinematics.rotations import R_from_quat
from murkit.multibody.morphology import Connection, Morphology, connection_from_poses
from murkit.params.vehicle import Environment
from murkit.propulsion.params import ThrusterParams, pwm_limits, pwm_range_text
from murkit.sim.codegen import CompiledStepper, StepRunner, build_stepper
from murkit.sim.energy import EnergyBalance, stored_energy
from murkit.sim.inputs import ModuleInput, table_rows
from murkit.sim.integrators import renormalise_quaternions
from murkit.sim.numerical_faults import (
    WRENCH_TERMS,
    Fault,
    locate_residual_fault,
    nonfinite_input_fault,
    nonfinite_state_fault,
)
from murkit.sim.numpy_engine import NumpyKernel, numpy_outputs
from murkit.sim.options import MAX_CHUNK, SAMPLE_BLOCK, Controller, Event, SimOptions
from murkit.sim.recorder import Recorder, StreamWriter
from murkit.sim.rows import result_headers
from murkit.sim.stepping import advance_steps
from murkit.sim.system import ConstraintOptions, MorphologySystem
from murkit.sim.trajectory import Trajectory

__all__ = ["Event", "SimOptions", "Simulation", "rotation", "simulate"]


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

    Attributes
    ----------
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
        self.X = renormalise_quaternions(NUMPY, X0.reshape(-1), self.system.n).reshape(-1, 13)
        self.t = 0.0
        self.steps = 0
        names = morphology.names
        inputs = dict(inputs or {})
        for key in inputs:
            if key not in names:
                raise ScenarioError(f"inputs for unknown module '{key}'", key=f"inputs.{key}")
        mods = morphology.modules
        self._n_thr = tuple(len(m.thrusters) for m in mods)
        self._u_off = np.concatenate([[0], np.cumsum(self._n_thr)]).astype(int)
        self._wrench = np.zeros((self.system.n, 6))
        self._pwm: dict[int, np.ndarray] = {}
        self._tables: dict[int, ModuleInput] = {}
        self._pwm_range = tuple(pwm_limits(m.thrusters) for m in mods)
        self._pwm_saturated = dict.fromkeys(names, 0)
        for name, inp in inputs.items():
            i = morphology.index(name)
            self._wrench[i] = inp.wrench
            if inp.pwm_values is not None:
                _check_pwm_table(name, inp, mods[i].thrusters)
                self._tables[i] = inp
        self._events: list[Event] = []
        self.event_log: list[dict[str, Any]] = []
        self._controller: Controller | None = None
        self._controller_period = 0
        self._names = tuple(names)
        self._index = {name: i for i, name in enumerate(names)}
        self._u_held = np.full(int(self._u_off[-1]), 1500.0)
        self._mask = np.array([i in self._tables for i in range(len(mods))])
        self._wall = 0.0
        self._out = np.zeros((MAX_CHUNK, 13 * self.system.n))
        self._e_out = np.zeros((MAX_CHUNK, 3 * self.system.n))
        self._work = np.zeros((self.system.n, 3))
        self._e_projections = 0.0
        self.fault: Fault | None = None
        self._stepper: CompiledStepper | None = None
        self._runner: StepRunner | None = None
        self._runners: dict[tuple[Any, ...], StepRunner] = {}
        writer = None
        if stream_to is not None:
            writer = StreamWriter(Path(stream_to), result_headers(names, self._n_thr))
        self._rec = Recorder(len(mods), self._n_thr, SAMPLE_BLOCK, writer)
        self._refresh_stepper()
        # velocities inconsistent with the initial connections are projected (momentum-conserving, spec 02)
        self.X = self.system.project_velocities(self.X)
        self._e0 = sum(stored_energy(self.system, self.X))
        self._sample(0.0, self.X.reshape(1, -1), self._pwm_rows(np.zeros(1)))

    def _use_compiled(self) -> bool:
        o = self.options
        return (
            o.backend == "compiled"
            and o.integrator == "rk4"
            and self.system.options.form == "body"
            and self.system.options.baumgarte is None
        )

    def _refresh_stepper(self) -> None:
        if not self._use_compiled():
            self._stepper, self._runner = None, None
            return
        # runners are kept per connection set, so a morphology that recurs (dock, undock, dock) is built once
        key = tuple((c.a, c.b, c.r_a.tobytes(), c.r_b.tobytes(), c.q_rel.tobytes()) for c in self.connections)
        runner = self._runners.get(key)
        if runner is None:
            stepper = build_stepper(
                self.system, self.options.dt, renormalise=self.options.renormalise, energy=self.options.energy
            )
            runner = StepRunner(stepper, codegen=self.options.codegen)
            self._runners[key] = runner
        self._runner, self._stepper = runner, runner.stepper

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
    def max_residuals(self) -> np.ndarray:
        """Worst residuals so far (position m, angle rad, their rates), recorded samples and projections."""
        self._flush_samples()
        return self._rec.max_res

    @property
    def runner(self) -> StepRunner | None:
        """The compiled runner of the current connection set (None on the NumPy path)."""
        return self._runner

    def _module(self, name: str) -> int:
        i = self._index.get(name)
        if i is None:
            return self.system.morphology.index(name)  # raises the ScenarioError naming the modules
        return i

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
        ScenarioError
            For an unknown module or a wrong shape.
        SolverError
            For a non-finite entry (a numerical fault of the caller, e.g. a controller: recorded in :attr:`fault`).
        """
        i = self._module(name)
        w = np.array(wrench, dtype=float).reshape(-1)
        if w.shape != (6,):
            raise ScenarioError(f"a wrench on module '{name}' needs 6 values [X, Y, Z, K, M, N]")
        if not np.isfinite(w).all():
            bad = [WRENCH_TERMS[j] for j in np.flatnonzero(~np.isfinite(w))]
            self._input_fault(name, bad, "wrench")
        self._wrench[i] = w

    def _input_fault(self, name: str, terms: Sequence[str], what: str) -> None:
        fault = nonfinite_input_fault(name, terms, what, t=self.t, step=self.steps)
        self.fault = fault
        raise fault.error()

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
        ScenarioError
            For an unknown module or a wrong number of values.
        SolverError
            For a non-finite command (a numerical fault, recorded in :attr:`fault`).
        """
        i = self._module(name)
        cmd = np.array(pwm_us, dtype=float).reshape(-1)
        if cmd.shape[0] != self._n_thr[i]:
            raise ScenarioError(f"module '{name}' needs {self._n_thr[i]} PWM values")
        if not np.isfinite(cmd).all():
            self._input_fault(name, [f"pwm{j + 1}" for j in np.flatnonzero(~np.isfinite(cmd))], "PWM command")
        lo, hi = self._pwm_range[i]
        clamped = np.clip(cmd, lo, hi)
        self._pwm_saturated[name] += int(np.count_nonzero(clamped != cmd))
        cmd = clamped
        self._tables.pop(i, None)
        self._pwm[i] = cmd
        self._u_held[self._u_off[i] : self._u_off[i + 1]] = cmd
        self._mask[i] = True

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
        steps = period / self.options.dt if math.isfinite(period) and period > 0 else math.nan
        if not (math.isfinite(steps) and steps <= MAX_STEPS):
            raise ScenarioError(
                f"the controller period must be a positive number of seconds, at most {MAX_STEPS} "
                f"steps of dt = {self.options.dt:g} s; got {period!r}",
                key="controller.period",
            )
        self._controller = controller
        self._controller_period = max(1, round(steps))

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
        conn = connection_from_poses(
            a, b, self.X[ia, 0:3], self.X[ia, 3:7], self.X[ib, 0:3], self.X[ib, 3:7], point_n
        )
        self._flush_samples()
        e_before = sum(stored_energy(self.system, self.X)) if self.options.energy else 0.0
        self.system = self.system.with_connections((*self.connections, conn))
        self.X = self.system.project_velocities(self.X)
        if self.options.energy:
            self._e_projections += sum(stored_energy(self.system, self.X)) - e_before
        self._refresh_stepper()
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
        self._refresh_stepper()
        self.event_log.append({"t": self.t, "type": "disconnect", "between": [a, b]})

    # --- commands -------------------------------------------------------------------------------------------
    def _commands(self, t: float) -> dict[int, np.ndarray]:
        cmds = dict(self._pwm)
        for i, table in self._tables.items():
            value = table.pwm_at(t)
            if value is not None:
                cmds[i] = value
        return cmds

    def _pwm_rows(self, times: np.ndarray) -> np.ndarray:
        """Packed PWM at each of ``times`` (len(times), n_thr), with the tables evaluated."""
        U = np.tile(self._u_held, (times.shape[0], 1))
        for i, table in self._tables.items():
            U[:, self._u_off[i] : self._u_off[i + 1]] = table_rows(table, times)
        return U

    # --- stepping -------------------------------------------------------------------------------------------
    def _apply_events(self) -> None:
        while self._events and self._events[0].t <= self.t + 0.5 * self.options.dt:
            ev = self._events.pop(0)
            if ev.kind == "connect":
                self.connect(ev.a, ev.b, ev.point_n)
            else:
                self.disconnect(ev.a, ev.b)

    def _steps_to_next_stop(self) -> int:
        """Steps that may run before a controller call or an event is due."""
        k = MAX_CHUNK
        if self._controller is not None:
            k = min(k, self._controller_period - self.steps % self._controller_period)
        if self._events:
            dt, t_ev = self.options.dt, self._events[0].t
            s = max(self.steps + 1, math.ceil((t_ev - 0.5 * dt) / dt) - 1)
            while not t_ev <= s * dt + 0.5 * dt:
                s += 1
            k = min(k, s - self.steps)
        return max(1, k)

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
                    k = min(remaining, self._steps_to_next_stop())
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
        check = o.project_every if o.drift == "projection" and self.connections else 0
        tol = o.projection_tolerance
        U_all = self._pwm_rows((s0 + np.arange(k + 1)) * dt) if self._tables else self._u_held
        W = self._wrench.reshape(-1)
        runner = self._runner
        if runner is not None:
            out, E = runner.out, runner.energy_out
            done, info = runner.advance(
                self.X.reshape(-1), W, U_all, k, check_every=check, check_offset=s0, tol=tol
            )
            projects = runner.stepper.project is not None
        else:
            out, E, info = self._out, self._e_out, np.zeros(6)
            done = advance_steps(
                self._numpy_kernel(), self.X.reshape(-1), k, out, E, info,
                check_every=check, check_offset=s0, tol=tol,
            )  # fmt: skip
            projects = False
        bad = info[2] != 0.0
        # worst residual before the projections of this chunk
        pre = (float(info[0]), float(info[1])) if check > 0 else None
        if info[3] > 0:  # projections done inside: fold the residuals seen before them into the report
            self._rec.max_res[:2] = np.maximum(self._rec.max_res[:2], info[:2])
        over = (
            check > 0
            and not bad
            and not projects
            and (info[4] > tol or info[5] > tol)
            and (s0 + done) % check == 0
        )
        # a residual over its bound before the first non-finite state is the earlier fault
        located = self._residual_fault(s0, done - 1 if bad else done, out, U_all, pre)
        if located is not None:
            self._stop(s0, located[0], out, U_all, E, located[1])
        if bad:
            X_good = out[done - 2] if done > 1 else self.X.reshape(-1)
            fault = nonfinite_state_fault(
                self.names, out[done - 1].reshape(n, 13), X_good.reshape(n, 13), step=s0 + done, dt=dt
            )
            self._stop(s0, done - 1, out, U_all, E, fault)
        if over:
            X = out[done - 1].reshape(n, 13)
            self._rec.max_res = np.maximum(self._rec.max_res, self.system.residuals_batch(X[None])[0])
            X_new = self.system.project_positions(X)
            if o.energy:
                self._e_projections += sum(stored_energy(self.system, X_new)) - sum(
                    stored_energy(self.system, X)
                )
            out[done - 1] = X_new.reshape(-1)
        self._finish(s0, done, out, U_all, E)
        return done

    def _stop(
        self, s0: int, keep: int, out: np.ndarray, U_all: np.ndarray, E: np.ndarray, fault: Fault
    ) -> None:
        """Keep the ``keep`` good steps of a chunk, record the fault and raise it."""
        self._finish(s0, keep, out, U_all, E)
        self.fault = fault
        raise fault.error()

    def _residual_fault(
        self, s0: int, done: int, out: np.ndarray, U_all: np.ndarray, pre: tuple[float, float] | None
    ) -> tuple[int, Fault] | None:
        """The first step of a chunk whose weld residual exceeds ``residual_bound`` (index in the chunk), or None.

        Checked on the chunk's last state and, where the compiled loop projected, on the worst residual it saw
        before its projections (``pre``); only then are the steps located: among the stored states, or, when the
        stored states are projected, by re-running the chunk's steps one by one in CasADi's virtual machine
        from the stored states (the same function as the compiled C) and measuring before projecting.
        """
        bp, ba = self.options.residual_bound
        if not self.connections or done <= 0 or (math.isinf(bp) and math.isinf(ba)):
            return None
        n, sys_ = self.system.n, self.system
        runner = self._runner
        last = (
            runner.residuals(out[done - 1])
            if runner
            else sys_.residuals_batch(out[done - 1].reshape(1, n, 13))[0]
        )
        pre_bad = pre is not None and (pre[0] > bp or pre[1] > ba)
        if not (last[0] > bp or last[1] > ba or pre_bad):
            return None
        step_fn = self._runner.stepper.step if pre_bad and self._runner is not None else None
        return locate_residual_fault(
            sys_, self.X.reshape(-1), out[:done], step_fn, self._wrench.reshape(-1), U_all,
            (bp, ba), s0=s0, dt=self.options.dt, projected=self.options.drift == "projection",
        )  # fmt: skip

    def _finish(self, s0: int, done: int, out: np.ndarray, U_all: np.ndarray, E: np.ndarray) -> None:
        """Take the state after ``done`` steps, add their work increments and buffer their output samples."""
        if done <= 0:
            return
        every = self.options.output_every
        j0 = (every - (s0 + 1) % every) % every
        if j0 < done:
            Xs = out[j0:done:every]
            m = Xs.shape[0]
            t = (
                (s0 + 1 + j0 + every * np.arange(m)) * self.options.dt
                if m > 1
                else (s0 + 1 + j0) * self.options.dt
            )
            U = U_all[j0 + 1 : done + 1 : every] if U_all.ndim == 2 else U_all
            self._sample(t, Xs, U)
        if self.options.energy:
            self._work += E[:done].sum(axis=0).reshape(self.system.n, 3)
        self.X = out[done - 1].reshape(self.system.n, 13).copy()
        self.steps = s0 + done
        self.t = self.steps * self.options.dt

    def _numpy_kernel(self) -> NumpyKernel:
        """The reference step of the next chunk (:mod:`murkit.sim.numpy_engine`)."""
        o = self.options
        return NumpyKernel(
            self.system, self._wrench, self._commands, t0=self.steps * o.dt, dt=o.dt,
            integrator=o.integrator, rtol=o.rtol, atol=o.atol, renormalise=o.renormalise, energy=o.energy,
        )  # fmt: skip

    def energy(self) -> EnergyBalance:
        """The energy balance so far (:mod:`murkit.sim.energy`); needs ``SimOptions(energy=True)``."""
        if not self.options.energy:
            raise ValueError("energy accounting is off: run with SimOptions(energy=True)")
        kin, pot = stored_energy(self.system, self.X)
        return EnergyBalance(
            module_names=self.names,
            initial=float(self._e0),
            kinetic=kin,
            potential=pot,
            thruster_work=self._work[:, 0].copy(),
            external_work=self._work[:, 1].copy(),
            dissipated=self._work[:, 2].copy(),
            projections=float(self._e_projections),
            t=self.t,
        )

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
        chunk = max(1, round(0.5 / self.options.dt))
        done = 0
        while done < n_total:
            k = min(chunk, n_total - done)
            self.step(k)
            done += k
            if progress is not None:
                progress.update(k * self.options.dt)
        self._apply_events()

    # --- recording ------------------------------------------------------------------------------------------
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
        self._rec.add(t, Xs, self._wrench.reshape(-1), U, self._mask, self._outputs)

    def _outputs(
        self, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Thrusts, constraint wrenches, Euler angles and residuals at sample states (compiled or NumPy)."""
        if self._runner is not None:
            return self._runner.outputs(X, W, U)
        return numpy_outputs(self.system, X, W, U, mask)

    def _flush_samples(self) -> None:
        """Turn the buffered samples into result rows and store or stream them."""
        self._rec.flush(self._outputs)

    def _trajectory(self, name: str) -> Trajectory:
        self._flush_samples()
        mods = self.system.morphology.modules
        data, residuals, forces, rows, streamed = self._rec.tables()
        mr = self._rec.max_res
        return Trajectory(
            name=name,
            module_names=tuple(m.name for m in mods),
            thruster_counts=tuple(len(m.thrusters) for m in mods),
            data=data,
            residuals=residuals,
            constraint_forces=forces,
            events=tuple(self.event_log),
            max_residuals=(float(mr[0]), float(mr[1]), float(mr[2]), float(mr[3])),
            wall_time=self._wall,
            steps=self.steps,
            dt=self.options.dt,
            integrator=self.options.integrator,
            streamed_to=streamed,
            rows=rows,
        )


def _check_pwm_table(name: str, inp: ModuleInput, thrusters: tuple[ThrusterParams, ...]) -> None:
    """Refuse a PWM table with the wrong number of values or leaving the thrusters' range (ScenarioError)."""
    n_thr = len(thrusters)
    if inp.n_pwm != n_thr:
        raise ScenarioError(
            f"module '{name}' has {n_thr} thrusters but {inp.n_pwm} PWM values were given",
            key=f"inputs.{name}.pwm",
        )
    lo, hi = pwm_limits(thrusters)
    values = np.asarray(inp.pwm_values, dtype=float).reshape(-1, n_thr)
    if np.any(values < lo) or np.any(values > hi):
        raise ScenarioError(
            f"PWM inputs of module '{name}' leave its thrusters' range ({pwm_range_text(thrusters)}"
            "; the thrust maps hold only there)",
            key=f"inputs.{name}.pwm",
        )


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a NumPy quaternion (convenience for users).

    Parameters
    ----------
    q : (4,) array
        Unit quaternion, scalar first, body {b} to NED {n} (e.g. ``sim.state(name)[3:7]``).

    Returns
    -------
    (3, 3) array
        ``R_nb`` (spec 01, "Kinematics").
    """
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
    stream_to: str | Path | None = None,
) -> Trajectory:
    """Simulate a morphology for ``duration`` seconds and return the Trajectory.

    Parameters
    ----------
    morphology, X0, env, inputs, options, stream_to : see :class:`Simulation`
    duration : float
        Simulated time, s.
    events : connect/disconnect events
    controller : (callback, period in s) or None
    name : run name stored in the result
    progress : optional tqdm-like bar
    """
    sim = Simulation(morphology, X0, env=env, inputs=inputs, options=options, stream_to=stream_to)
    for ev in events:
        sim.schedule(ev)
    if controller is not None:
        sim.set_controller(*controller)
    sim.run_until(duration, progress=progress)
    traj = sim.trajectory(name)
    sim.close()
    return traj
