"""What a sweep's worker runs: one sample's simulation, and a batch of samples in one task.

A :class:`SampleJob` holds everything a sample needs (no files on the worker); :func:`run_sample` simulates
it and never raises for a numerical failure; :func:`run_batch` runs a few in one task, so the samples of one
morphology kind share the worker process's graphs and compiled library (module parameters are an input of
the generated code, decision 021). :func:`prepare_library` compiles that library once, in the client, when
the whole sweep pays for it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.assembly.controller import ControllerConfig
from murkit.assembly.thruster_faults import ThrusterFault
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.sim.codegen.parameters import parameters_as_inputs
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions
from murkit.sweep.uncertainty import Metric


@dataclass(frozen=True, kw_only=True, slots=True)
class SampleJob:
    """One sample, as sent to a worker (picklable; needs no files on the worker).

    Attributes
    ----------
    index : int
        Sample index k.
    name : str
        Scenario name.
    morphology, X0, env, inputs, events, options, duration
        The sample's scenario (see :class:`murkit.scenario.morphology.MorphologyScenario`).
    signals : tuple of str
        Trajectory columns the sample keeps.
    metrics : tuple of Metric
        End metrics to compute.
    controller : ControllerConfig or None
        Closed loop: the assembly controller's configuration (None: open loop).
    faults : tuple of ThrusterFault
        Thruster faults injected between the controller and the thrusters.
    model : Morphology or None
        The nominal morphology the controller is designed for (its modules' parameters; the sample's plant is
        ``morphology``).
    """

    index: int
    name: str
    morphology: Morphology
    X0: np.ndarray
    env: Environment
    inputs: Mapping[str, ModuleInput]
    events: tuple[Event, ...]
    options: SimOptions
    duration: float
    signals: tuple[str, ...]
    metrics: tuple[Metric, ...]
    controller: ControllerConfig | None = None
    faults: tuple[ThrusterFault, ...] = ()
    model: Morphology | None = None


@dataclass(frozen=True, kw_only=True, slots=True)
class SampleOutcome:
    """What one sample produced.

    Attributes
    ----------
    index : int
    status : ``"done"`` or ``"failed"``
    message : str or None
        Why it failed.
    columns : tuple of str
        ``t`` then the kept signals.
    data : (k, len(columns)) array
        Trajectory subset (up to the failure for a failed sample; may have no rows).
    metrics : dict of str to float
        End metrics (empty for a failed sample).
    wall_time : float
        Seconds the worker spent on it.
    steps : int
        Integration steps taken.
    """

    index: int
    status: str
    message: str | None
    columns: tuple[str, ...]
    data: np.ndarray
    metrics: dict[str, float] = field(default_factory=dict)
    wall_time: float = 0.0
    steps: int = 0


def run_sample(job: SampleJob) -> SampleOutcome:
    """Simulate one sample (the task each worker runs); never raises for a numerical failure.

    Called alone it gives exactly what a :class:`~murkit.sim.simulation.Simulation` of the sample gives (the
    baked compiled step); inside :func:`run_batch` (the sweep's tasks) the compiled step takes the module
    parameters as an input (:func:`murkit.sim.codegen.parameters.parameters_as_inputs`, ~1e-14 per step from
    the baked one, decision 021).

    Parameters
    ----------
    job : SampleJob

    Returns
    -------
    SampleOutcome
        ``"done"`` with the kept signals and end metrics, or ``"failed"`` with the error's type and message
        (``SolverError``, non-finite states, linear-algebra and CasADi errors...) and the rows recorded so far.
    """
    from murkit.sim.simulation import Simulation

    start = time.perf_counter()
    columns = ("t", *job.signals)
    sim = None
    try:
        sim = Simulation(job.morphology, job.X0, env=job.env, inputs=job.inputs, options=job.options)
        for ev in job.events:
            sim.schedule(ev)
        if job.controller is not None:
            from murkit.assembly.controller import AssemblyController
            from murkit.assembly.thruster_faults import FaultInjector

            injector = FaultInjector(job.faults, job.morphology, rho=job.env.rho) if job.faults else None
            sim.set_controller(
                AssemblyController(job.controller, faults=injector, model=job.model), job.controller.period
            )
        _simulate(sim, job.duration)
    except Exception as err:  # a sample's failure is a result, not a crash of the sweep
        data = np.zeros((0, len(columns)))
        steps = 0
        if sim is not None:
            traj = sim.trajectory(job.name)
            data = np.column_stack([traj.column(c) for c in columns]) if traj.data.shape[0] else data
            steps = traj.steps
        return SampleOutcome(
            index=job.index,
            status="failed",
            message=f"{type(err).__name__}: {err}",
            columns=columns,
            data=data,
            wall_time=time.perf_counter() - start,
            steps=steps,
        )
    traj = sim.trajectory(job.name)
    t = traj.t
    metrics = {m.name: m.evaluate(t, traj.column(m.signal)) for m in job.metrics}
    data = np.column_stack([traj.column(c) for c in columns])
    return SampleOutcome(
        index=job.index,
        status="done",
        message=None,
        columns=columns,
        data=data,
        metrics=metrics,
        wall_time=time.perf_counter() - start,
        steps=traj.steps,
    )


def _simulate(sim: Any, t_end: float) -> None:
    """Run ``sim`` to ``t_end`` (s) in the simulator's longest chunks, then :meth:`Simulation.run_until`.

    :meth:`~murkit.sim.simulation.Simulation.run_until` steps in chunks of 0.5 s (its progress bar); a sweep
    shows no progress per sample, so all but the last step go in one :meth:`~murkit.sim.simulation.Simulation.step`
    (the simulator cuts it at every controller call and event, as ``run_until`` does) and ``run_until`` takes
    the last step and applies the events due at the end. The trajectory is the same.
    """
    n = round(t_end / sim.options.dt) - sim.steps
    if n > 1:
        sim.step(n - 1)
    sim.run_until(t_end)


def run_batch(jobs: tuple[SampleJob, ...]) -> tuple[SampleOutcome, ...]:
    """Simulate a batch of samples in one task, one after the other (:func:`run_sample` each).

    The compiled step takes the module parameters as an input (decision 021): samples of one morphology kind
    share the worker process's graphs and compiled library; each keeps its own simulation, so its events,
    faults and failure are its own.

    Parameters
    ----------
    jobs : tuple of SampleJob

    Returns
    -------
    tuple of SampleOutcome
        In the order of ``jobs``.
    """
    with parameters_as_inputs():
        return tuple(run_sample(job) for job in jobs)


def prepare_library(job: SampleJob, n_samples: int) -> bool:
    """Compile the library of a sample's morphology kind in the client when the sweep pays for it.

    The ``codegen: auto`` rule of :mod:`murkit.sim.codegen.policy` applied to the whole sweep: the virtual
    machine's cost per step is measured on the first :data:`~murkit.sim.codegen.policy.MEASURE_STEPS` steps of
    this sample, and the library is compiled (into the cache the workers read) when the steps of all
    ``n_samples`` samples repay the expected compile time. Nothing is done for ``codegen`` other than
    ``auto``, where the library is already cached, or where no compiled engine applies.

    Parameters
    ----------
    job : SampleJob
        A sample of the sweep (its morphology kind is the one prepared).
    n_samples : int
        Samples of the sweep still to run.

    Returns
    -------
    bool
        Whether the library is in the cache now.
    """
    from murkit.sim.codegen import policy
    from murkit.sim.simulation import Simulation

    if job.options.codegen != "auto":
        return False
    try:
        with parameters_as_inputs():
            sim = Simulation(job.morphology, job.X0, env=job.env, inputs=job.inputs, options=job.options)
            runner = sim.runner
            if runner is None or runner.mode == "c":
                return runner is not None
            steps = max(1, round(job.duration / job.options.dt))
            sim.step(min(policy.MEASURE_STEPS, steps))
            left = n_samples * steps - runner.vm_steps
            if policy.compile_pays(left, runner.vm_time, runner.vm_steps, runner.expected_compile_time):
                return runner.compile()
    except Exception:  # the sample itself will report its failure; the sweep runs as it would have
        return False
    return False
