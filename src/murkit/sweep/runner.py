"""Running a sweep on Dask: batches of whole samples per task, results written per sample as they finish.

Layout of a sweep folder::

    sweep.json                  what the folder was started from (scenario digest, seed); --resume checks it
    samples/sample-00042.csv    t + the sample's kept signals (band and metric signals)
    samples/sample-00042.json   status (done | failed), message, seed, drawn values, end metrics, wall time
    bands.csv, metrics.csv, summary.json, figures/, report.html    the aggregate (murkit.sweep.aggregate)

The client submits :func:`murkit.sweep.sample.run_draws` with the plan's bytes (the same object for every task,
unpickled once per worker process) and a batch of sample indices (:func:`batch_size` of them), keeping a few
tasks per worker in flight; each worker draws and builds its samples' scenarios
(:func:`murkit.sweep.plan.sample_scenario`) and simulates them. As each task completes (``dask.distributed.as_completed``) the client writes each of its
samples' two files atomically, the JSON last, so a sample counts as finished exactly when its JSON exists.
Samples of one morphology kind share the graphs built once per worker process and one compiled library (module
parameters are an input of the generated code, decision 021); a thread of the client compiles that library
when the whole sweep pays for it (:func:`start_library`, :func:`prepare_library`): ``murkit sweep`` starts it
before the cluster and, on a local cluster, submits the first batch once it is done, so every worker steps in C
from its first sample; called alone, :func:`run_sweep` starts it with the first batches. A crash or Ctrl-C
therefore loses only the samples in flight, and ``--resume`` runs what is missing. A sample that fails numerically (``SolverError``, a
non-finite state, a drawn value the loader refuses) is recorded as failed with its message; a task lost to
the cluster (a killed worker, a lost connection) is not written, so a resume runs it again.
"""

from __future__ import annotations

import contextlib
import importlib
import itertools
import json
import threading
import time
import uuid
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit import __version__
from murkit.errors import MurkitInputError
from murkit.interrupt import deferred_interrupts, exit_status
from murkit.results import RunFolder, prepare_out_dir, read_csv, write_csv, write_json
from murkit.sweep.cluster import sweep_client as sweep_client  # re-exported (murkit.sweep, the CLI)
from murkit.sweep.plan import SweepPlan
from murkit.sweep.sample import SampleJob, SampleOutcome, plan_payload, prepare_library, run_draws, sample_job
from murkit.sweep.sample import run_sample as run_sample  # re-exported (murkit.sweep, the tests)

MANIFEST = "sweep.json"
"""File in a sweep folder that records what the folder was started from."""
SAMPLES_DIR = "samples"
FORMAT_VERSION = 1
TASKS_PER_WORKER = 4
"""Tasks kept in flight per worker thread (one running, the others queued, so a worker never waits for the
client: with the parameterised library a sample of case B takes about as long as the client's draws and file
writes for it)."""
WRITER_THREADS = 8
"""Threads writing a finished batch's sample files (each file is synced to disk: the waits overlap)."""
BATCH_MAX = 16
"""Most samples per task (a task lost to the cluster loses its batch; a resume runs it again)."""
BATCHES_PER_WORKER = 4
"""Batches per worker thread at least, where there are samples enough (so the load stays balanced)."""


def run_token() -> str:
    """A random word of ten letters (none of them a hex digit) naming one sweep run's tasks.

    Dask groups tasks by the alphabetic words at the start of their keys and learns each group's task
    duration (its placement of the next tasks follows it): ``murkit-sweep-<token>-<sample>`` makes each run its
    own group, so a sweep's estimates are not those of another scenario's sweep on the same cluster.
    """
    return uuid.uuid4().hex[:10].translate(str.maketrans("0123456789abcdef", "ghijklmnopqrstuv"))


def batch_size(n_todo: int, workers: int) -> int:
    """Samples per task: up to :data:`BATCH_MAX`, at least :data:`BATCHES_PER_WORKER` batches per worker.

    Parameters
    ----------
    n_todo : int
        Samples to run.
    workers : int
        Worker threads of the cluster.
    """
    return max(1, min(BATCH_MAX, n_todo // max(1, BATCHES_PER_WORKER * max(workers, 1))))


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


def start_library(plan: SweepPlan, todo: list[int]) -> threading.Thread | None:
    """Start compiling the sweep's library in a thread of the client, when the sweep pays for it.

    The job of the first of ``todo[:BATCH_MAX]`` whose drawn values the loader takes is built here (once) and
    :func:`murkit.sweep.sample.prepare_library` runs in a daemon thread; ``murkit sweep`` starts it before the
    cluster, so that the C compiler runs while the cluster starts, and :func:`run_sweep` otherwise starts it
    with the first batches.

    Parameters
    ----------
    plan : SweepPlan
    todo : list of int
        The samples the sweep will run, in order.

    Returns
    -------
    threading.Thread or None
        The started thread (join it before the process ends), or None when no sample of the first batch can
        be built.
    """
    for k in todo[:BATCH_MAX]:
        job = sample_job(plan, k)[1]
        if isinstance(job, SampleJob):
            thread = threading.Thread(target=prepare_library, args=(job, len(todo)), daemon=True)
            thread.start()
            return thread
    return None


def run_sweep(
    plan: SweepPlan,
    out: Path,
    n_samples: int,
    client: Any,
    *,
    progress: Any = None,
    library: threading.Thread | None = None,
) -> SweepRun:
    """Run the samples of ``range(n_samples)`` that the folder does not hold yet, writing each as it finishes.

    The samples go to the cluster in batches of :func:`batch_size` (one task each,
    :func:`murkit.sweep.sample.run_batch`); while the first batches run, a thread of the client compiles the
    sweep's library when the sweep pays for it (:func:`murkit.sweep.sample.prepare_library`), and the batches that
    start after it step in C.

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
    library : threading.Thread, optional
        The compile of the sweep's library, started by the caller (:func:`start_library` with the samples this
        call runs); joined before returning. Without it :func:`run_sweep` starts it with the first batches.

    Returns
    -------
    SweepRun
        Ctrl-C (KeyboardInterrupt) cancels the tasks in flight and returns with status ``"interrupted"``.
    """
    dd = _distributed()
    before = finished_samples(out, n_samples)
    if progress is not None and before:
        progress.update(len(before))
    todo = [k for k in range(n_samples) if k not in before]
    workers = int(sum(client.nthreads().values()))
    start = time.perf_counter()
    with ThreadPoolExecutor(WRITER_THREADS) as writer:
        batches = _Batches(plan, out, todo, (client, dd.as_completed(), writer), workers, progress)
        status, signum = batches.run(library)
    if status != "interrupted" and batches.lost:
        status = "incomplete"
    return SweepRun(
        samples=n_samples,
        finished_before=len(before),
        done=batches.done,
        failed=batches.failed,
        lost=batches.lost,
        status=status,
        wall_time=time.perf_counter() - start,
        workers=workers,
        lost_messages=tuple(batches.lost_messages),
        signal=signum,
    )


class _Batches:
    """The client's loop of :func:`run_sweep`: submit batches, write each finished batch's samples."""

    def __init__(
        self,
        plan: SweepPlan,
        out: Path,
        todo: list[int],
        tools: tuple[Any, Any, ThreadPoolExecutor],
        workers: int,
        progress: Any,
    ) -> None:
        self.plan, self.out, self.progress = plan, out, progress
        self.client, self.completed, self.writer = tools
        self.todo = iter(todo)
        self.size = batch_size(len(todo), workers)
        self.todo_list = todo
        self.payload = plan_payload(plan)
        self.window = max(1, TASKS_PER_WORKER * max(workers, 1))
        self.token = run_token()
        self.pending: dict[Any, list[int]] = {}
        self.done = self.failed = self.lost = 0
        self.lost_messages: list[str] = []
        self.addresses = sorted(self.client.nthreads())
        self.turn = -1

    def finish(self, pairs: list[tuple[SampleOutcome, Mapping[str, float]]]) -> None:
        """Write the samples' files (in threads: each file is synced) and count them."""
        with deferred_interrupts():  # a sample's record and trajectory are written together
            list(self.writer.map(lambda p: write_sample(self.out, self.plan, p[0], p[1]), pairs))
        for outcome, _ in pairs:
            if outcome.status == "done":
                self.done += 1
            else:
                self.failed += 1
            if self.progress is not None:
                self.progress.update(1)

    def placement(self) -> dict[str, Any]:
        """The first batch of each worker goes to it (a loose restriction); later batches where Dask places them.

        Dask alone places a task by the durations it has learned: a sweep whose batches are shorter than a task
        already running on a worker would go to the other workers only, so the first round starts every worker
        at once (Dask may still run such a batch elsewhere, or steal it).
        """
        self.turn += 1
        if self.turn >= len(self.addresses):
            return {}
        return {"workers": [self.addresses[self.turn]], "allow_other_workers": True}

    def submit_more(self) -> None:
        """Submit batches of sample indices until :attr:`window` are in flight or no sample is left.

        A task carries the plan's bytes and its indices (:func:`murkit.sweep.sample.run_draws`): the worker
        draws and builds its samples' scenarios.
        """
        while len(self.pending) < self.window:
            batch = list(itertools.islice(self.todo, self.size))
            if not batch:
                return
            key = f"murkit-sweep-{self.token}-{batch[0]:05d}"
            future = self.client.submit(
                run_draws, self.payload, tuple(batch), key=key, pure=False, **self.placement()
            )
            self.pending[future] = batch
            self.completed.add(future)

    def collect(self, future: Any) -> None:
        """Write a finished batch's samples, or count them lost (with the first few reasons)."""
        items = self.pending.pop(future)
        first = items[0]
        if future.status == "finished":
            # The fetch of a finished batch is a Dask sync() call: a signal raised inside it leaves the loop's
            # callback to log a traceback (seen once under load), so the signal waits the moment the fetch takes.
            with deferred_interrupts():
                result, message = _finished_result(future, first)
            if message is not None:
                self.lost_messages.append(message)
            if isinstance(result, tuple) and [o.index for o, _ in result] == items:
                self.finish(list(result))
            else:
                self.lost += len(items)
        else:
            self.lost += len(items)
            reason = _lost_reason(future)
            if len(self.lost_messages) < 5:
                which = f"sample {first}" if len(items) == 1 else f"samples {first}..{items[-1]}"
                self.lost_messages.append(f"{which} lost ({future.status}): {reason}")
        future.release()

    def run(self, compiler: threading.Thread | None) -> tuple[str, int | None]:
        """Submit, collect and write until every sample is done; the status and the interrupting signal.

        ``compiler`` is the compile of the library started by the caller; without it the compile starts in a
        thread while the first batches run and their files are written (:func:`start_library`).
        """
        try:
            self.submit_more()
            if compiler is None:
                compiler = start_library(self.plan, self.todo_list)
            for future in self.completed:
                self.collect(future)
                self.submit_more()
        except KeyboardInterrupt as err:
            with contextlib.suppress(Exception):
                self.client.cancel(list(self.pending))
            return "interrupted", exit_status(err) - 128
        finally:
            if compiler is not None:
                compiler.join()
        return "completed", None


def read_sample_table(out: Path, k: int) -> dict[str, np.ndarray] | None:
    """Sample ``k``'s trajectory subset (columns), or None when it has none."""
    path = out / SAMPLES_DIR / f"{sample_stem(k)}.csv"
    return read_csv(path) if path.exists() else None
