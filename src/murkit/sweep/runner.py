"""Running a sweep on Dask: one whole sample per task, results written per sample as they finish.

Layout of a sweep folder::

    sweep.json                  what the folder was started from (scenario digest, seed); --resume checks it
    samples/sample-00042.csv    t + the sample's kept signals (band and metric signals)
    samples/sample-00042.json   status (done | failed), message, seed, drawn values, end metrics, wall time
    bands.csv, metrics.csv, summary.json, figures/, report.html    the aggregate (murkit.sweep.aggregate)

The client builds each sample's scenario (:func:`murkit.sweep.plan.sample_scenario`) and submits
:func:`run_sample` with a picklable :class:`SampleJob`, keeping a few tasks per worker in flight; as each task
completes (``dask.distributed.as_completed``) the client writes that sample's two files atomically, the JSON
last, so a sample counts as finished exactly when its JSON exists. A crash or Ctrl-C therefore loses only the
samples in flight, and ``--resume`` runs what is missing. A sample that fails numerically (``SolverError``, a
non-finite state, a drawn value the loader refuses) is recorded as failed with its message; a task lost to
the cluster (a killed worker, a lost connection) is not written, so a resume runs it again.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from murkit import __version__
from murkit.assembly.controller import ControllerConfig
from murkit.assembly.thruster_faults import ThrusterFault
from murkit.errors import MurkitInputError
from murkit.interrupt import deferred_interrupts, exit_status
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.results import RunFolder, prepare_out_dir, read_csv, write_csv, write_json
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions
from murkit.sweep.cluster import sweep_client as sweep_client  # re-exported (murkit.sweep, the CLI)
from murkit.sweep.plan import SweepPlan, sample_scenario
from murkit.sweep.uncertainty import Metric, draw_values

MANIFEST = "sweep.json"
"""File in a sweep folder that records what the folder was started from."""
SAMPLES_DIR = "samples"
FORMAT_VERSION = 1
TASKS_PER_WORKER = 2
"""Tasks kept in flight per worker thread (one running, one queued, so a worker never waits for the client)."""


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
        sim.run_until(job.duration)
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


# --- the sweep folder ----------------------------------------------------------------------------------------


def sample_stem(k: int) -> str:
    """File stem of sample ``k`` (``sample-00042``)."""
    return f"sample-{k:05d}"


def sample_record_path(out: Path, k: int) -> Path:
    """Path of sample ``k``'s JSON record (its presence means the sample is finished)."""
    return out / SAMPLES_DIR / f"{sample_stem(k)}.json"


def write_sample(out: Path, plan: SweepPlan, outcome: SampleOutcome, values: Mapping[str, float]) -> None:
    """Write one sample's CSV (when it has rows) and then its JSON record, each atomically.

    Parameters
    ----------
    out : the sweep folder
    plan : SweepPlan
    outcome : SampleOutcome
    values : the sample's drawn values (label to value)
    """
    folder = out / SAMPLES_DIR
    stem = sample_stem(outcome.index)
    if outcome.data.shape[0]:
        write_csv(folder / f"{stem}.csv", list(outcome.columns), outcome.data)
    record: dict[str, Any] = {
        "sample": outcome.index,
        "status": outcome.status,
        "seed": {"entropy": plan.spec.seed, "spawn_key": [outcome.index]},
        "draws": dict(values),
        "metrics": outcome.metrics,
        "wall_time": outcome.wall_time,
        "steps": outcome.steps,
    }
    if outcome.message:
        record["message"] = outcome.message
    write_json(sample_record_path(out, outcome.index), record)


def read_sample_record(out: Path, k: int) -> dict[str, Any] | None:
    """Sample ``k``'s JSON record, or None when it is not finished (or its record is unreadable)."""
    path = sample_record_path(out, k)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("sample") != k or data.get("status") not in ("done", "failed"):
        return None
    return data


def finished_samples(out: Path, n_samples: int) -> dict[int, dict[str, Any]]:
    """Records of the finished samples ``k < n_samples`` of a sweep folder."""
    found: dict[int, dict[str, Any]] = {}
    folder = out / SAMPLES_DIR
    if not folder.is_dir():
        return found
    for path in folder.glob("sample-*.json"):
        try:
            k = int(path.stem.removeprefix("sample-"))
        except ValueError:
            continue
        if k < n_samples:
            record = read_sample_record(out, k)
            if record is not None:
                found[k] = record
    return found


def manifest(plan: SweepPlan, n_samples: int) -> dict[str, Any]:
    """The ``sweep.json`` document of a sweep folder."""
    return {
        "murkit_sweep": FORMAT_VERSION,
        "murkit_version": __version__,
        "name": plan.name,
        "scenario_file": str(Path(plan.file).resolve()) if plan.file else None,
        "scenario_sha256": plan.digest,
        "seed": plan.spec.seed,
        "samples": n_samples,
    }


def start_folder(
    out: Path, plan: SweepPlan, n_samples: int, *, force: bool = False, folder: RunFolder | None = None
) -> Path:
    """Start a new sweep folder: ``samples/``, ``sweep.json`` and a ``"running"`` summary.

    Parameters
    ----------
    out : the folder
    plan : SweepPlan
    n_samples : int
    force : bool
        Replace a murkit result folder (see :class:`murkit.results.RunFolder`).
    folder : RunFolder, optional
        The folder already made and held by the caller (``murkit sweep``); without it a marked folder is made
        here (refusing to clobber; :func:`murkit.results.prepare_out_dir`).
    """
    path = folder.path if folder is not None else prepare_out_dir(out, force=force, command="sweep")
    (path / SAMPLES_DIR).mkdir()
    write_json(path / MANIFEST, manifest(plan, n_samples))
    if folder is not None:
        folder.write_running(plan.name)
    else:
        write_json(path / "summary.json", {"kind": "sweep", "name": plan.name, "status": "running"})
    return path


def resume_folder(out: Path, plan: SweepPlan, n_samples: int | None) -> tuple[Path, int]:
    """Check that a sweep folder was started from this plan and return it with the sample count to reach.

    Parameters
    ----------
    out : the folder
    plan : SweepPlan
    n_samples : int or None
        Samples wanted; None keeps the folder's count.

    Raises
    ------
    MurkitInputError
        No sweep folder there, it was started from another scenario or seed, or ``n_samples`` is fewer than
        the folder's (a resume never drops samples: give no ``--samples`` or at least the folder's count).
    """
    path = Path(out) / MANIFEST
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MurkitInputError(
            f"nothing to resume: '{out}' is not a sweep folder (no {MANIFEST}); start it without --resume",
            file=str(path),
        ) from None
    except (OSError, ValueError) as err:
        raise MurkitInputError(f"cannot read the sweep folder's record: {err}", file=str(path)) from None
    if not isinstance(recorded, dict) or recorded.get("murkit_sweep") != FORMAT_VERSION:
        raise MurkitInputError(f"not a murkit sweep record (format {FORMAT_VERSION})", file=str(path))
    if recorded.get("seed") != plan.spec.seed:
        raise MurkitInputError(
            f"the folder was started with seed {recorded.get('seed')}, the scenario now says {plan.spec.seed}; "
            "resume with the same seed, or start a new folder",
            file=plan.file,
            key="uncertainties.seed",
        )
    if recorded.get("scenario_sha256") != plan.digest:
        raise MurkitInputError(
            f"the folder was started from a different scenario ({recorded.get('scenario_file')}, or its presets "
            "changed since); resume with the same scenario, or start a new folder",
            file=plan.file,
        )
    before = int(recorded.get("samples", 0))
    samples = before if n_samples is None else n_samples
    if samples < 1:
        raise MurkitInputError("the sweep record has no sample count; give --samples", file=str(path))
    if samples < before:
        raise MurkitInputError(
            f"the folder holds a sweep of {before} samples; resuming it with --samples {samples} would drop "
            f"{before - samples} of them: resume without --samples (to reach {before}) or with at least "
            f"{before}",
            key="--samples",
        )
    (Path(out) / SAMPLES_DIR).mkdir(exist_ok=True)
    write_json(path, manifest(plan, samples))
    return Path(out), samples


# --- the run ------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, slots=True)
class SweepRun:
    """What one invocation of :func:`run_sweep` did.

    Attributes
    ----------
    samples : int
        Samples the folder should hold (0..samples-1).
    finished_before : int
        Samples already finished when it started (a resume).
    done, failed, lost : int
        Samples that finished ok, failed numerically, or were lost to the cluster in this run.
    status : ``"completed"`` (every sample finished), ``"incomplete"`` (some lost) or ``"interrupted"``
    wall_time : float
        Seconds from the first submission to the last result.
    workers : int
        Worker threads of the cluster.
    lost_messages : tuple of str
        Why tasks were lost (first few).
    signal : int or None
        The signal that interrupted the run (SIGINT 2, SIGTERM 15; see :mod:`murkit.interrupt`), None when it
        was not interrupted.
    """

    samples: int
    finished_before: int
    done: int
    failed: int
    lost: int
    status: str
    wall_time: float
    workers: int
    lost_messages: tuple[str, ...] = ()
    signal: int | None = None

    @property
    def throughput_per_min(self) -> float | None:
        """Samples finished per minute of wall time in this run (None when none ran)."""
        n = self.done + self.failed
        return 60.0 * n / self.wall_time if n and self.wall_time > 0 else None


def _job(plan: SweepPlan, k: int) -> tuple[dict[str, float], SampleJob | SampleOutcome]:
    """Sample ``k``'s job, or its failed outcome when the loader refuses its drawn values."""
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
    return values, SampleJob(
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


def _distributed() -> Any:
    """The ``dask.distributed`` module, imported on first use (it is slow to import and untyped)."""
    return importlib.import_module("dask.distributed")


def _finished_result(future: Any, k: int) -> tuple[Any, str | None]:
    """What a finished task of sample ``k`` holds: its result, or None and why it could not be read.

    Parameters
    ----------
    future : dask.distributed.Future
        A future whose status is ``"finished"``.
    k : int
        Its sample.

    Returns
    -------
    result, message : object or None, str or None
        ``future.result()`` and None, or None and ``"sample k: <error>"``.
    """
    try:
        return future.result(), None
    except Exception as err:  # pragma: no cover - a finished future holds its result
        return None, f"sample {k}: {type(err).__name__}: {err}"


def _lost_reason(future: Any) -> str:
    """Why a task that did not finish was lost: its exception as ``"<type>: <message>"``.

    Parameters
    ----------
    future : dask.distributed.Future
        A completed future whose status is not ``"finished"``.

    Returns
    -------
    str
        The future's exception, or the error raised while asking for it.
    """
    try:
        exc = future.exception()
        return f"{type(exc).__name__}: {exc}"
    except Exception as err:
        return f"{type(err).__name__}: {err}"


def run_sweep(plan: SweepPlan, out: Path, n_samples: int, client: Any, *, progress: Any = None) -> SweepRun:
    """Run the samples of ``range(n_samples)`` that the folder does not hold yet, writing each as it finishes.

    Parameters
    ----------
    plan : SweepPlan
    out : Path
        A folder made by :func:`start_folder` or checked by :func:`resume_folder`.
    n_samples : int
    client : dask.distributed.Client
        Connected to the cluster that runs the samples.
    progress : tqdm-like, optional
        Updated by one per finished sample (including those finished before).

    Returns
    -------
    SweepRun
        Ctrl-C (KeyboardInterrupt) cancels the tasks in flight and returns with status ``"interrupted"``.
    """
    dd = _distributed()
    before = finished_samples(out, n_samples)
    if progress is not None and before:
        progress.update(len(before))
    todo = iter([k for k in range(n_samples) if k not in before])
    workers = int(sum(client.nthreads().values()))
    window = max(1, TASKS_PER_WORKER * max(workers, 1))
    token = uuid.uuid4().hex[:8]
    pending: dict[Any, tuple[int, dict[str, float]]] = {}
    done = failed = lost = 0
    lost_messages: list[str] = []
    status = "completed"
    signum: int | None = None
    start = time.perf_counter()
    completed = dd.as_completed()

    def finish(outcome: SampleOutcome, values: Mapping[str, float]) -> None:
        nonlocal done, failed
        with deferred_interrupts():  # a sample's record and trajectory are written together
            write_sample(out, plan, outcome, values)
        if outcome.status == "done":
            done += 1
        else:
            failed += 1
        if progress is not None:
            progress.update(1)

    def submit_more() -> None:
        while len(pending) < window:
            k = next(todo, None)
            if k is None:
                return
            values, job = _job(plan, k)
            if isinstance(job, SampleOutcome):
                finish(job, values)
                continue
            future = client.submit(run_sample, job, key=f"murkit-sweep-{token}-{k:05d}", pure=False)
            pending[future] = (k, values)
            completed.add(future)

    try:
        submit_more()
        for future in completed:
            k, values = pending.pop(future)
            if future.status == "finished":
                outcome, message = _finished_result(future, k)
                if message is not None:
                    lost_messages.append(message)
                if isinstance(outcome, SampleOutcome):
                    finish(outcome, values)
                else:
                    lost += 1
            else:
                lost += 1
                reason = _lost_reason(future)
                if len(lost_messages) < 5:
                    lost_messages.append(f"sample {k} lost ({future.status}): {reason}")
            future.release()
            submit_more()
    except KeyboardInterrupt as err:
        status = "interrupted"
        signum = exit_status(err) - 128
        with contextlib.suppress(Exception):
            client.cancel(list(pending))
    if status != "interrupted" and lost:
        status = "incomplete"
    return SweepRun(
        samples=n_samples,
        finished_before=len(before),
        done=done,
        failed=failed,
        lost=lost,
        status=status,
        wall_time=time.perf_counter() - start,
        workers=workers,
        lost_messages=tuple(lost_messages),
        signal=signum,
    )


def read_sample_table(out: Path, k: int) -> dict[str, np.ndarray] | None:
    """Sample ``k``'s trajectory subset (columns), or None when it has none."""
    path = out / SAMPLES_DIR / f"{sample_stem(k)}.csv"
    return read_csv(path) if path.exists() else None
