"""What a sweep's worker runs: one sample's simulation, and a batch of samples in one task.

A :class:`SampleJob` holds everything a sample needs (no files on the worker); :func:`sample_job` builds it
from the plan and the sample's index; :func:`run_sample` simulates it and never raises for a numerical
failure; :func:`run_batch` runs a few in one task, so the samples of one morphology kind share the worker
process's graphs and compiled library (module parameters are an input of the generated code, decision 021).
The sweep's tasks are :func:`run_draws`: the plan (sent as the same bytes with every task, unpickled once per
worker process, :func:`plan_payload`) and a batch of sample indices; the worker draws and builds each
sample's scenario itself (:func:`drawn_job`: without the loader where only module parameters are drawn), so
the client sends no built scenarios. :func:`prepare_library` compiles that
library once, in the client, when the whole sweep pays for it.
"""

from __future__ import annotations

import hashlib
import importlib
import pickle
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.assembly.config import ControllerConfig
from murkit.assembly.thruster_faults import ThrusterFault
from murkit.errors import MurkitInputError
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.scenario.morphology import MorphologyScenario
from murkit.sim.codegen.parameters import parameters_as_inputs
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions
from murkit.sweep.drawn import direct_applies, direct_morphology_scenario
from murkit.sweep.group import prestep
from murkit.sweep.plan import SweepPlan, sample_scenario
from murkit.sweep.uncertainty import Metric, draw_values

PLANS_KEPT = 4
"""Unpickled plans a worker process keeps (by the SHA-256 of their bytes), most recently used last."""
_PLANS: OrderedDict[str, SweepPlan] = OrderedDict()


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


def sample_job(plan: SweepPlan, k: int) -> tuple[dict[str, float], SampleJob | SampleOutcome]:
    """Draw sample ``k`` and build its job, or its failed outcome when the loader refuses the drawn values.

    Parameters
    ----------
    plan : SweepPlan
    k : int
        Sample index (>= 0).

    Returns
    -------
    (values, job)
        The drawn values (label to value) and the sample's :class:`SampleJob`, or a ``"failed"``
        :class:`SampleOutcome` with no rows whose message is the loader's.
    """
    try:
        values, scenario = sample_scenario(plan, k)
    except MurkitInputError as err:
        columns = ("t", *plan.spec.signals())
        return draw_values(plan.spec, k), SampleOutcome(
            index=k,
            status="failed",
            message=f"drawn values refused: {err}",
            columns=columns,
            data=np.zeros((0, len(columns))),
        )
    return values, _job_of(plan, k, scenario)


def drawn_job(plan: SweepPlan, k: int) -> tuple[dict[str, float], SampleJob | SampleOutcome]:
    """:func:`sample_job` of an already validated plan, without the loader where the draw allows it.

    A sample whose drawn values are all module parameters is built from the nominal scenario with those
    parameters (:func:`murkit.sweep.drawn.direct_morphology_scenario`: the same modules, the physical checks
    that can fail for a drawn value kept); any other sample, and one that such a check refuses, goes through
    :func:`sample_job` (the loader's message).

    Parameters
    ----------
    plan : SweepPlan
    k : int
        Sample index (>= 0).

    Returns
    -------
    (values, job)
        As :func:`sample_job`.
    """
    if direct_applies(plan):
        values = draw_values(plan.spec, k)
        scenario = direct_morphology_scenario(plan, values)
        if scenario is not None:
            return values, _job_of(plan, k, scenario)
    return sample_job(plan, k)


def _job_of(plan: SweepPlan, k: int, scenario: MorphologyScenario) -> SampleJob:
    """The job of sample ``k`` whose scenario is ``scenario``."""
    return SampleJob(
        index=k,
        name=scenario.name,
        morphology=scenario.morphology,
        X0=scenario.X0,
        env=scenario.env,
        inputs=dict(scenario.inputs),
        events=scenario.events,
        options=scenario.options,
        duration=scenario.duration,
        signals=plan.spec.signals(),
        metrics=plan.spec.metrics,
        controller=plan.controller,
        faults=plan.faults,
        model=plan.scenario.morphology if plan.controller is not None else None,
    )


def plan_payload(plan: SweepPlan) -> bytes:
    """The plan as the bytes sent with every task of its sweep (:func:`run_draws`).

    Pickled by ``cloudpickle`` (a dependency of Dask: the plan's presets hold mapping proxies, which the
    standard pickler refuses); the standard ``pickle.loads`` reads it.
    """
    data: bytes = importlib.import_module("cloudpickle").dumps(plan, protocol=pickle.HIGHEST_PROTOCOL)
    return data


def _plan(payload: bytes) -> SweepPlan:
    """The plan of ``payload``, unpickled once per worker process (the last :data:`PLANS_KEPT` are kept)."""
    key = hashlib.sha256(payload).hexdigest()
    plan = _PLANS.get(key)
    if plan is None:
        plan = pickle.loads(payload)  # the bytes of this sweep's own client (plan_payload)
        if not isinstance(plan, SweepPlan):
            raise TypeError(f"a sweep task got a {type(plan).__name__}, not a SweepPlan")
        _PLANS[key] = plan
        while len(_PLANS) > PLANS_KEPT:
            _PLANS.popitem(last=False)
    _PLANS.move_to_end(key)
    return plan


def run_draws(payload: bytes, indices: tuple[int, ...]) -> tuple[tuple[SampleOutcome, dict[str, float]], ...]:
    """The task of a sweep: draw, build and simulate the samples ``indices`` of the plan in ``payload``.

    Each sample's scenario is built here, on the worker, by :func:`drawn_job`: from the validated plan with the
    drawn module parameters where the draw allows it, else by the same loader and checks as in the client; a
    sample whose drawn values are refused is a ``"failed"`` outcome with the loader's message. The simulations
    are those of :func:`run_batch`.

    Parameters
    ----------
    payload : bytes
        :func:`plan_payload` of the sweep's plan.
    indices : tuple of int
        Sample indices.

    Returns
    -------
    tuple of (SampleOutcome, dict of str to float)
        Each sample's outcome and its drawn values (label to value), in the order of ``indices``.
    """
    plan = _plan(payload)
    with parameters_as_inputs():
        drawn = [drawn_job(plan, k) for k in indices]
        jobs = [job for _, job in drawn if isinstance(job, SampleJob)]
        simulated = iter(run_group(jobs))
        return tuple(
            (job if isinstance(job, SampleOutcome) else next(simulated), values) for values, job in drawn
        )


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
    start = time.perf_counter()
    sim, err = _start(job)
    if err is not None:
        return _failed(job, sim, err, time.perf_counter() - start)
    return _finish(job, sim, time.perf_counter() - start)


def _start(job: SampleJob) -> tuple[Any, Exception | None]:
    """The sample's simulation, built with its events and controller (not stepped yet), or why not.

    Returns
    -------
    (sim, error)
        The simulation (None when its construction failed) and None, or the exception that stopped the
        construction (a sample's failure is a result, not a crash of the sweep).
    """
    from murkit.sim.simulation import Simulation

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
    except Exception as err:
        return sim, err
    return sim, None


def _finish(job: SampleJob, sim: Any, seconds: float) -> SampleOutcome:
    """Run the built simulation ``sim`` of ``job`` to its end; ``seconds`` already spent on the sample."""
    start = time.perf_counter()
    try:
        _simulate(sim, job.duration)
    except Exception as err:  # a sample's failure is a result, not a crash of the sweep
        return _failed(job, sim, err, seconds + time.perf_counter() - start)
    traj = sim.trajectory(job.name)
    t = traj.t
    columns = ("t", *job.signals)
    metrics = {m.name: m.evaluate(t, traj.column(m.signal)) for m in job.metrics}
    data = np.column_stack([traj.column(c) for c in columns])
    return SampleOutcome(
        index=job.index,
        status="done",
        message=None,
        columns=columns,
        data=data,
        metrics=metrics,
        wall_time=seconds + time.perf_counter() - start,
        steps=traj.steps,
    )


def _failed(job: SampleJob, sim: Any, err: Exception, seconds: float) -> SampleOutcome:
    """The failed outcome of ``job`` with the rows ``sim`` (None: not built) recorded before ``err``."""
    columns = ("t", *job.signals)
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
        wall_time=seconds,
        steps=steps,
    )


def run_group(jobs: Sequence[SampleJob]) -> tuple[SampleOutcome, ...]:
    """Simulate samples with those of one morphology kind stepped together (:func:`murkit.sweep.group.prestep`).

    Every sample gets its own simulation, built and run as :func:`run_sample` builds and runs it; before they
    run, the samples that can go together (no controller, faults or events; compiled C; the same chunks) are
    stepped in one compiled call per group, and each simulation takes its chunks from there. The outcomes are
    those of :func:`run_sample` of each job under the same lifting of the parameters (the caller's
    :func:`~murkit.sim.codegen.parameters.parameters_as_inputs`), ``wall_time`` aside.

    Parameters
    ----------
    jobs : sequence of SampleJob

    Returns
    -------
    tuple of SampleOutcome
        In the order of ``jobs``.
    """
    built: list[tuple[SampleJob, Any]] = []
    outcomes: dict[int, SampleOutcome] = {}
    spent: dict[int, float] = {}
    for i, job in enumerate(jobs):
        start = time.perf_counter()
        sim, err = _start(job)
        if err is not None:
            outcomes[i] = _failed(job, sim, err, time.perf_counter() - start)
        else:
            built.append((job, sim))
            spent[i] = time.perf_counter() - start
    ready = [i for i in range(len(jobs)) if i not in outcomes]
    shares = prestep(built)
    for j, (job, sim) in enumerate(built):
        i = ready[j]
        outcomes[i] = _finish(job, sim, spent[i] + shares.get(j, 0.0))
    return tuple(outcomes[i] for i in range(len(jobs)))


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
    """Simulate a batch of samples in one task (:func:`run_group`: one simulation each, stepped in groups).

    The compiled step takes the module parameters as an input (decision 021): samples of one morphology kind
    share the worker process's graphs and compiled library, and those that can are stepped in one compiled
    call per group; each keeps its own simulation, so its events, faults and failure are its own.

    Parameters
    ----------
    jobs : tuple of SampleJob

    Returns
    -------
    tuple of SampleOutcome
        In the order of ``jobs``.
    """
    with parameters_as_inputs():
        return run_group(jobs)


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
