"""Chunks of steps: how many run per engine call, which engine runs them, which of them are recorded (spec 02).

A :class:`~murkit.sim.simulation.Simulation` steps in chunks: between two controller calls or events
(:func:`steps_to_next_stop`, at most :data:`~murkit.sim.options.MAX_CHUNK` steps) the steps run inside one call
of an engine, so Python is paid per chunk, not per step. Two engines run a chunk the same way (the loop of
:mod:`murkit.sim.stepping`): :class:`CompiledChunks`, the compiled RK4 of a
:class:`~murkit.sim.codegen.runner.StepRunner` (C or CasADi's virtual machine, the drift projection inside), and
:class:`NumpyChunks`, the NumPy reference one step at a time (:mod:`murkit.sim.numpy_engine`; the caller
projects). :class:`Engines` picks one per connection set and keeps the compiled runners, so a morphology that
recurs (dock, undock, dock) is built once. :func:`chunk_samples` selects the recorded steps of a chunk.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol

import numpy as np

from murkit.sim.codegen import StepRunner, build_stepper
from murkit.sim.codegen.runner import engine_summary
from murkit.sim.numpy_engine import Commands, NumpyKernel, Voltages, numpy_outputs
from murkit.sim.options import MAX_CHUNK, SimOptions
from murkit.sim.stepping import advance_steps
from murkit.sim.system import MorphologySystem


def steps_to_next_stop(steps: int, dt: float, period: int | None, t_event: float | None) -> int:
    """Steps that may run before a controller call or an event is due (at least 1, at most ``MAX_CHUNK``).

    Parameters
    ----------
    steps : int
        Steps done so far.
    dt : float
        Step, s.
    period : int or None
        Controller period in steps (None without a controller).
    t_event : float or None
        Time of the next scheduled event, s; it is due at the first step boundary no earlier than
        ``t_event - dt / 2``.
    """
    k = MAX_CHUNK
    if period is not None:
        k = min(k, period - steps % period)
    if t_event is not None:
        s = max(steps + 1, math.ceil((t_event - 0.5 * dt) / dt) - 1)
        while not t_event <= s * dt + 0.5 * dt:
            s += 1
        k = min(k, s - steps)
    return max(1, k)


def chunk_samples(
    s0: int, done: int, every: int, dt: float, out: np.ndarray, U_all: np.ndarray
) -> tuple[Any, np.ndarray, np.ndarray] | None:
    """The recorded samples of a chunk: every ``every``-th step of the run among its ``done`` steps.

    Parameters
    ----------
    s0 : int
        Steps done before the chunk.
    done : int
        Steps of the chunk kept.
    every : int
        ``SimOptions.output_every``.
    dt : float
        Step, s.
    out : (>= done, 13n) array
        The state after each step of the chunk.
    U_all : (n_thr,) held or (k + 1, n_thr) per-step PWM, us

    Returns
    -------
    (t, Xs, U) or None
        Times (one float for one sample, else (m,)), s; the (m, 13n) states; their PWM. None when no step of
        the chunk is recorded.
    """
    j0 = (every - (s0 + 1) % every) % every
    if j0 >= done:
        return None
    Xs = out[j0:done:every]
    m = Xs.shape[0]
    t = (s0 + 1 + j0 + every * np.arange(m)) * dt if m > 1 else (s0 + 1 + j0) * dt
    U = U_all[j0 + 1 : done + 1 : every] if U_all.ndim == 2 else U_all
    return t, Xs, U


class Chunk(NamedTuple):
    """What one engine call did (a named tuple: made once per chunk, on the controller's hot path).

    Attributes
    ----------
    done : int
        Steps done (fewer than asked at a non-finite state or where the caller must project).
    out : (>= done, 13n) array
        The state after each step (the engine's buffer: valid until its next call).
    work : (>= done, 3n) array
        The work increments of each step (thrusters, external, dissipated per module, J) with energy on.
    info : (6,) array
        :data:`murkit.sim.stepping.INFO_FIELDS`.
    """

    done: int
    out: np.ndarray
    work: np.ndarray
    info: np.ndarray


class ChunkEngine(Protocol):
    """An engine that runs chunks of steps (the module docstring)."""

    projects: bool
    """Whether the drift projection is done inside the chunk (else the caller projects where it stopped)."""
    runner: StepRunner | None
    step_fn: Any
    """The compiled step ``(X, W, U) -> X_next[, work]`` for locating faults, or None."""

    def advance(
        self,
        x: np.ndarray,
        W: np.ndarray,
        U_all: np.ndarray,
        k: int,
        *,
        s0: int,
        check_every: int,
        tol: float,
    ) -> Chunk:
        """Up to ``k`` steps from the flat state ``x`` under wrenches ``W`` (6n,) and PWM ``U_all``.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state at the start of the chunk: entries ``13 i : 13 i + 13`` are module i's
            ``[p_n (m), q (scalar first, body->NED), v_b (m/s), w_b (rad/s)]``.
        W : (6n,) array
            External body wrenches held over the chunk: entries ``6 i : 6 i + 6`` are module i's
            ``[X, Y, Z, K, M, N]`` in its {b}, N and N m.
        U_all : (n_thr,) or (k + 1, n_thr) array
            Packed PWM of all thrusters (modules in state order, :attr:`murkit.sim.inputs.HeldInputs.u_off`),
            us: one row held over the chunk, or one row per step boundary where row j is the command at
            ``t = (s0 + j) dt``, held over step j (the last row goes with the state after the last step).
        k : int
            Most steps to run (1 to :data:`~murkit.sim.options.MAX_CHUNK`).
        s0 : int
            Steps of the run done before the chunk: the chunk starts at ``t = s0 dt``, and the residual checks
            keep the run's phase across chunks.
        check_every : int
            Measure the weld residual after step j of the chunk when ``(s0 + j + 1) % check_every == 0``
            (``SimOptions.project_every``); 0 never (no welds, or drift control other than ``"projection"``).
        tol : float
            Projection threshold (``SimOptions.projection_tolerance``): the state is projected, or the chunk
            stops for the caller to project, when the quick position residual (m) or attitude residual
            (largest entry of ``R_A C - R_B``, ~rad) exceeds it.

        Returns
        -------
        Chunk
            Steps done, the states after them, their work increments and the residual :attr:`Chunk.info`.
        """

    def outputs(
        self, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Thrusts, constraint wrenches, Euler angles and residuals at m sample states.

        Parameters
        ----------
        X : (m, 13n) array
            Sample states, one flat morphology state per row (module i's ``[p_n, q, v_b, w_b]`` at entries
            ``13 i : 13 i + 13``).
        W : (m, 6n) array
            External body wrenches held at each sample, module i's ``[X, Y, Z, K, M, N]`` in its {b} at
            entries ``6 i : 6 i + 6``, N and N m.
        U : (m, n_thr) array
            Packed PWM of all thrusters at each sample, us.
        mask : (m, n) bool array
            Modules whose PWM is commanded at each sample (the recorder writes NaN PWM and thrust for the
            others).

        Returns
        -------
        thrusts : (m, n_thr) array
            Thrust of each thruster, N.
        f_c : (m, 6n) array
            Constraint wrench on each module in its {b}, N and N m.
        euler : (m, 3n) array
            Roll, pitch, yaw of each module, rad.
        residuals : (m, 4) array
            Weld residuals: position m, angle rad, position rate m/s, angle rate rad/s.
        """

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The (4,) weld residuals of one flat state.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state (module i's ``[p_n, q, v_b, w_b]`` at entries ``13 i : 13 i + 13``).

        Returns
        -------
        (4,) array
            Worst weld residual over the connections: position m, angle rad, position rate m/s, angle rate
            rad/s (zeros without connections).
        """


class CompiledChunks:
    """Chunks run by the compiled RK4 of a :class:`~murkit.sim.codegen.runner.StepRunner`.

    Parameters
    ----------
    runner : StepRunner
    """

    def __init__(self, runner: StepRunner) -> None:
        self.runner: StepRunner | None = runner
        self._runner = runner
        self.projects = runner.stepper.project is not None
        self.step_fn = runner.stepper.step

    def advance(
        self,
        x: np.ndarray,
        W: np.ndarray,
        U_all: np.ndarray,
        k: int,
        *,
        s0: int,
        check_every: int,
        tol: float,
    ) -> Chunk:
        """Up to ``k`` steps in one call of the compiled loop (:meth:`StepRunner.advance`, projecting inside).

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state at the start of the chunk: entries ``13 i : 13 i + 13`` are module i's
            ``[p_n (m), q (scalar first, body->NED), v_b (m/s), w_b (rad/s)]``.
        W : (6n,) array
            External body wrenches held over the chunk: entries ``6 i : 6 i + 6`` are module i's
            ``[X, Y, Z, K, M, N]`` in its {b}, N and N m.
        U_all : (n_thr,) or (k + 1, n_thr) array
            Packed PWM of all thrusters (modules in state order, :attr:`murkit.sim.inputs.HeldInputs.u_off`),
            us: one row held over the chunk, or one row per step boundary where row j is the command at
            ``t = (s0 + j) dt``, held over step j (the last row goes with the state after the last step).
        k : int
            Most steps to run (1 to :data:`~murkit.sim.options.MAX_CHUNK`).
        s0 : int
            Steps of the run done before the chunk: the chunk starts at ``t = s0 dt``, and the residual checks
            keep the run's phase across chunks.
        check_every : int
            Measure the weld residual after step j of the chunk when ``(s0 + j + 1) % check_every == 0``
            (``SimOptions.project_every``); 0 never (no welds, or drift control other than ``"projection"``).
        tol : float
            Projection threshold (``SimOptions.projection_tolerance``): the state is projected, or the chunk
            stops for the caller to project, when the quick position residual (m) or attitude residual
            (largest entry of ``R_A C - R_B``, ~rad) exceeds it.

        Returns
        -------
        Chunk
            Steps done, the states after them, their work increments and the residual :attr:`Chunk.info`.
        """
        r = self._runner
        done, info = r.advance(x, W, U_all, k, check_every=check_every, check_offset=s0, tol=tol)
        return Chunk(done, r.out, r.energy_out, info)

    def outputs(
        self, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The recorded quantities of m samples from the compiled outputs (:meth:`StepRunner.outputs`).

        Parameters
        ----------
        X : (m, 13n) array
            Sample states, one flat morphology state per row (module i's ``[p_n, q, v_b, w_b]`` at entries
            ``13 i : 13 i + 13``).
        W : (m, 6n) array
            External body wrenches held at each sample, module i's ``[X, Y, Z, K, M, N]`` in its {b} at
            entries ``6 i : 6 i + 6``, N and N m.
        U : (m, n_thr) array
            Packed PWM of all thrusters at each sample, us.
        mask : (m, n) bool array
            Modules whose PWM is commanded at each sample (the recorder writes NaN PWM and thrust for the
            others). Unused here: the compiled outputs give the thrust of every thruster from ``U``.

        Returns
        -------
        thrusts : (m, n_thr) array
            Thrust of each thruster, N.
        f_c : (m, 6n) array
            Constraint wrench on each module in its {b}, N and N m.
        euler : (m, 3n) array
            Roll, pitch, yaw of each module, rad.
        residuals : (m, 4) array
            Weld residuals: position m, angle rad, position rate m/s, angle rate rad/s.
        """
        return self._runner.outputs(X, W, U)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The weld residuals of one state from the compiled report (:meth:`StepRunner.residuals`).

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state (module i's ``[p_n, q, v_b, w_b]`` at entries ``13 i : 13 i + 13``).

        Returns
        -------
        (4,) array
            Worst weld residual over the connections: position m, angle rad, position rate m/s, angle rate
            rad/s (zeros without connections).
        """
        return self._runner.residuals(x)


class NumpyChunks:
    """Chunks run by the NumPy reference step (:class:`~murkit.sim.numpy_engine.NumpyKernel`).

    Parameters
    ----------
    system : MorphologySystem
    options : SimOptions
    commands : callable
        ``commands(t)``: the PWM per module index held at ``t`` (tables evaluated).
    voltages : callable or None
        ``voltages(t)``: the supply voltage per module index held over the step from ``t``, V.
    """

    projects = False
    runner: StepRunner | None = None
    step_fn: Any = None

    def __init__(
        self,
        system: MorphologySystem,
        options: SimOptions,
        commands: Commands,
        voltages: Voltages | None = None,
    ) -> None:
        self.system, self.options, self.commands = system, options, commands
        self.voltages = voltages
        self._out = np.zeros((MAX_CHUNK, 13 * system.n))
        self._work = np.zeros((MAX_CHUNK, 3 * system.n))

    def advance(
        self,
        x: np.ndarray,
        W: np.ndarray,
        U_all: np.ndarray,
        k: int,
        *,
        s0: int,
        check_every: int,
        tol: float,
    ) -> Chunk:
        """Up to ``k`` reference steps (:func:`~murkit.sim.stepping.advance_steps`); the caller projects.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state at the start of the chunk: entries ``13 i : 13 i + 13`` are module i's
            ``[p_n (m), q (scalar first, body->NED), v_b (m/s), w_b (rad/s)]``.
        W : (6n,) array
            External body wrenches held over the chunk: entries ``6 i : 6 i + 6`` are module i's
            ``[X, Y, Z, K, M, N]`` in its {b}, N and N m.
        U_all : (n_thr,) or (k + 1, n_thr) array
            Packed PWM of all thrusters (modules in state order, :attr:`murkit.sim.inputs.HeldInputs.u_off`),
            us: one row held over the chunk, or one row per step boundary where row j is the command at
            ``t = (s0 + j) dt``, held over step j (the last row goes with the state after the last step).
            Unused here: the reference evaluates ``commands`` at the start of each step instead.
        k : int
            Most steps to run (1 to :data:`~murkit.sim.options.MAX_CHUNK`).
        s0 : int
            Steps of the run done before the chunk: the chunk starts at ``t = s0 dt``, and the residual checks
            keep the run's phase across chunks.
        check_every : int
            Measure the weld residual after step j of the chunk when ``(s0 + j + 1) % check_every == 0``
            (``SimOptions.project_every``); 0 never (no welds, or drift control other than ``"projection"``).
        tol : float
            Projection threshold (``SimOptions.projection_tolerance``): the state is projected, or the chunk
            stops for the caller to project, when the quick position residual (m) or attitude residual
            (largest entry of ``R_A C - R_B``, ~rad) exceeds it.

        Returns
        -------
        Chunk
            Steps done, the states after them, their work increments and the residual :attr:`Chunk.info`.
        """
        o, n = self.options, self.system.n
        kernel = NumpyKernel(
            self.system, W.reshape(n, 6), self.commands, t0=s0 * o.dt, dt=o.dt,
            integrator=o.integrator, rtol=o.rtol, atol=o.atol, renormalise=o.renormalise, energy=o.energy,
            voltages=self.voltages,
        )  # fmt: skip
        info = np.zeros(6)
        done = advance_steps(
            kernel, x, k, self._out, self._work, info, check_every=check_every, check_offset=s0, tol=tol
        )
        return Chunk(done, self._out, self._work, info)

    def outputs(
        self, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The recorded quantities of m samples (:func:`~murkit.sim.numpy_engine.numpy_outputs`).

        Parameters
        ----------
        X : (m, 13n) array
            Sample states, one flat morphology state per row (module i's ``[p_n, q, v_b, w_b]`` at entries
            ``13 i : 13 i + 13``).
        W : (m, 6n) array
            External body wrenches held at each sample, module i's ``[X, Y, Z, K, M, N]`` in its {b} at
            entries ``6 i : 6 i + 6``, N and N m.
        U : (m, n_thr) array
            Packed PWM of all thrusters at each sample, us.
        mask : (m, n) bool array
            Modules whose PWM is commanded at each sample (the recorder writes NaN PWM and thrust for the
            others).

        Returns
        -------
        thrusts : (m, n_thr) array
            Thrust of each thruster, N (zero on the modules ``mask`` leaves out).
        f_c : (m, 6n) array
            Constraint wrench on each module in its {b}, N and N m.
        euler : (m, 3n) array
            Roll, pitch, yaw of each module, rad.
        residuals : (m, 4) array
            Weld residuals: position m, angle rad, position rate m/s, angle rate rad/s.
        """
        return numpy_outputs(self.system, X, W, U, mask)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The weld residuals of one state (:meth:`MorphologySystem.residuals_batch`).

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state (module i's ``[p_n, q, v_b, w_b]`` at entries ``13 i : 13 i + 13``).

        Returns
        -------
        (4,) array
            Worst weld residual over the connections: position m, angle rad, position rate m/s, angle rate
            rad/s (zeros without connections).
        """
        n = self.system.n
        return np.asarray(self.system.residuals_batch(x.reshape(1, n, 13))[0])


def uses_compiled(options: SimOptions, system: MorphologySystem) -> bool:
    """Whether the compiled engine applies: backend ``"compiled"``, fixed-step RK4, body form, no Baumgarte.

    Parameters
    ----------
    options : SimOptions
        The run's options: the compiled engine needs ``backend="compiled"`` and ``integrator="rk4"``.
    system : MorphologySystem
        The system of the current connection set: the compiled engine needs its constraint options to use
        the body-form rows (``form="body"``) without Baumgarte gains.

    Returns
    -------
    bool
        True where :class:`CompiledChunks` runs the chunks, False where :class:`NumpyChunks` does.
    """
    return (
        options.backend == "compiled"
        and options.integrator == "rk4"
        and system.options.form == "body"
        and system.options.baumgarte is None
    )


class Engines:
    """The chunk engine of each connection set of a run (compiled runners kept per connection set).

    Parameters
    ----------
    options : SimOptions
    commands : callable
        ``commands(t)`` for the NumPy engine.
    voltages : callable or None
        ``voltages(t)`` for the NumPy engine (the compiled one takes them in the packed command row).
    """

    def __init__(self, options: SimOptions, commands: Commands, voltages: Voltages | None = None) -> None:
        self.options, self.commands, self.voltages = options, commands, voltages
        self._runners: dict[tuple[Any, ...], StepRunner] = {}
        self._numpy_used = False
        self._end_step: int | None = None

    def plan(self, end_step: int) -> None:
        """Tell the compiled runners the step the run is to reach (their ``codegen: auto`` decision).

        Parameters
        ----------
        end_step : int
            Step count at the end of the run.
        """
        self._end_step = end_step
        for runner in self._runners.values():
            runner.end_step = end_step

    def summary(self) -> dict[str, Any]:
        """Engines used, compile time and cache hit (:func:`murkit.sim.codegen.runner.engine_summary`)."""
        return engine_summary(list(self._runners.values()), self._numpy_used)

    def engine(self, system: MorphologySystem) -> ChunkEngine:
        """The engine of a system (a cached compiled runner where one applies, else the NumPy reference).

        Parameters
        ----------
        system : MorphologySystem
        """
        o = self.options
        if not uses_compiled(o, system):
            self._numpy_used = True
            return NumpyChunks(system, o, self.commands, self.voltages)
        conns = system.morphology.connections
        key = tuple((c.a, c.b, c.r_a.tobytes(), c.r_b.tobytes(), c.q_rel.tobytes()) for c in conns)
        runner = self._runners.get(key)
        if runner is None:
            stepper = build_stepper(system, o.dt, renormalise=o.renormalise, energy=o.energy)
            runner = StepRunner(stepper, codegen=o.codegen, end_step=self._end_step)
            self._runners[key] = runner
        return CompiledChunks(runner)
