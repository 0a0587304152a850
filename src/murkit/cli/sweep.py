"""``murkit sweep SCENARIO.yaml --samples N [--scheduler ADDRESS]``: Monte-Carlo over declared uncertainties on Dask.

The scenario's ``uncertainties:`` section declares what varies and the seed (see
:mod:`murkit.sweep.uncertainty`). Samples run one per task on a Dask ``LocalCluster`` bound to 127.0.0.1 (one
worker process per core, or ``--workers K``) or on the scheduler at ``--scheduler ADDRESS``. Each sample is
written to ``samples/`` as it finishes; ``--resume`` continues a folder (same scenario and seed), running only
the samples it lacks. Then ``bands.csv``, ``metrics.csv``, ``summary.json``, figures and ``report.html``.
The local cluster speaks TLS with credentials made for the run (no other local process can connect) and
serves no dashboard unless ``--dashboard`` is given. ``--resume`` never drops samples: ``--samples`` below the
folder's count is refused.

Exit status: 0 when every sample finished (some may have failed numerically; the summary lists them), 1 when
samples were lost to the cluster or none finished ok, 2 on bad input, 128 + the signal when interrupted (130
Ctrl-C, 143 SIGTERM; the samples finished so far are kept and ``summary.json`` says ``"interrupted"``), 74 when
the results cannot be written.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from murkit.cli.common import add_out_arguments, progress
from murkit.errors import MurkitInputError

MAX_SAMPLES = 1_000_000
"""Largest ``--samples`` accepted."""
DESCRIPTION = """\
Monte-Carlo over the uncertainties a morphology scenario declares in its 'uncertainties:' section (what
varies, how, and the seed). The samples run one per task on a local Dask cluster bound to 127.0.0.1 (one
worker process per core, or --workers K) or on the scheduler at --scheduler ADDRESS. Each sample is written
to samples/ as it finishes; --resume continues a folder (same scenario and seed), running only the samples it
lacks, and never drops samples (--samples below the folder's count is refused). Then bands.csv, metrics.csv,
summary.json, figures and report.html. The local cluster speaks TLS with credentials made for the run (no
other local process can connect) and serves no dashboard unless --dashboard is given.

Exit status: 0 when every sample finished (numerical failures are listed in the summary), 1 when samples were
lost to the cluster or none finished, 2 on bad input, 130 / 143 when interrupted (the samples finished so far
are kept), 74 when the results cannot be written."""
"""What ``murkit sweep --help`` says."""


def register(sub: Any) -> None:
    """Add the ``sweep`` subcommand."""
    parser = sub.add_parser(
        "sweep",
        help="Monte-Carlo over the scenario's declared uncertainties on Dask",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "scenario", metavar="SCENARIO.yaml", help="morphology scenario file with an 'uncertainties:' section"
    )
    parser.add_argument("--samples", type=int, help="number of samples (with --resume: default the folder's)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    parser.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    add_out_arguments(parser)
    parser.add_argument("--resume", action="store_true", help="continue the sweep folder given by --out")
    parser.add_argument("--no-report", action="store_true", help="skip the figures and report.html")
    parser.add_argument(
        "--dashboard", action="store_true", help="serve the local cluster's Dask dashboard on 127.0.0.1"
    )
    parser.set_defaults(func=run)


def _check_arguments(args: argparse.Namespace) -> None:
    if args.samples is None and not args.resume:
        raise MurkitInputError("give the number of samples: --samples N", key="--samples")
    if args.samples is not None and not 1 <= args.samples <= MAX_SAMPLES:
        raise MurkitInputError(
            f"--samples must be between 1 and {MAX_SAMPLES}, got {args.samples}", key="--samples"
        )
    if args.resume and args.force:
        raise MurkitInputError("--resume continues a folder and --force replaces it: give one of them")
    if args.scheduler is not None and args.workers is not None:
        raise MurkitInputError(
            "--workers sets the size of the local cluster; the cluster at --scheduler has its own workers",
            key="--workers",
        )
    if args.workers is not None and args.workers < 1:
        raise MurkitInputError(f"--workers must be at least 1, got {args.workers}", key="--workers")


FORK_PRELOAD: tuple[str, ...] = ("distributed", "murkit.sweep.sample")
"""What the local cluster's fork server imports before it forks the workers: the same modules as
:data:`murkit.sweep.cluster.WORKER_PRELOAD` (a test keeps the two equal; named here so that starting the server
imports nothing of murkit.sweep)."""


def _start_fork_server() -> None:
    """Start the local cluster's fork server before this process imports the sweep stack and plans.

    The server imports :data:`FORK_PRELOAD` (Dask and the simulator stack) in its own process, on another core,
    while the client imports, validates the scenario and starts the scheduler; the workers are then forked
    from a server that is ready (:mod:`murkit.sweep.cluster`). It is only a process (no cluster, no port) and
    exits with the client, so a scenario the client refuses costs only its imports. Nothing is done where the
    platform has no fork server (the cluster then starts its workers as Dask does by default).
    """
    import multiprocessing
    import multiprocessing.forkserver

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(FORK_PRELOAD))
    multiprocessing.forkserver.ensure_running()


def _load_plan(path: str) -> Any:
    """:func:`murkit.sweep.plan.load_sweep`, naming the right command for a file of another kind.

    A docking scenario would otherwise get the morphology schema's first problem (``modules`` missing).
    """
    from murkit.cli.file_kind import wrong_kind_error
    from murkit.errors import ScenarioError
    from murkit.sweep.plan import load_sweep

    try:
        return load_sweep(path)
    except ScenarioError as err:
        raise wrong_kind_error(path, "morphology", err) from None


def run(args: argparse.Namespace) -> int:
    """Run the command; returns the exit status (see the module docstring)."""
    _check_arguments(args)
    if args.scheduler is None:  # the local workers' imports run while this process imports and plans
        _start_fork_server()
    from murkit.results import RunFolder, check_out_dir
    from murkit.sweep.runner import resume_folder

    plan = _load_plan(args.scenario)
    out = Path(args.out) if args.out else Path("results") / f"{plan.name}-sweep"
    folder: RunFolder | None = None
    if args.resume:  # hold the folder, then check it: a refused resume leaves it as it was
        folder = RunFolder.resume(out, command="sweep")
        try:
            out, n_samples = resume_folder(out, plan, args.samples)
        except BaseException:
            folder.close()
            raise
    else:
        n_samples = int(args.samples)
        check_out_dir(out, force=args.force)  # refuses (nothing touched) before any cluster starts
    with contextlib.ExitStack() as stack:
        if folder is not None:
            stack.enter_context(folder)
        folder, result, where = _run_on_cluster(args, plan, out, n_samples, folder, stack)
        code = _aggregate_and_report(args, plan, folder.path, n_samples, result, where)
        folder.finish(None, code)
        return code


def _run_on_cluster(
    args: argparse.Namespace, plan: Any, out: Path, n_samples: int, folder: Any, stack: contextlib.ExitStack
) -> tuple[Any, Any, str]:
    """Start (or resume) the folder once the cluster is up and run the samples it lacks.

    A new sweep's library is compiled (where the sweep pays for it) in a thread started before the cluster,
    so the compiler runs while the cluster starts (:func:`murkit.sweep.runner.start_library`).
    """
    from murkit.interrupt import signal_handlers
    from murkit.results import RunFolder
    from murkit.sweep.runner import run_sweep, start_folder, start_library, sweep_client

    client_args = (args.scheduler, args.workers)
    with signal_handlers():
        library = start_library(plan, list(range(n_samples))) if folder is None else None
        try:
            with sweep_client(*client_args, dashboard=args.dashboard) as (client, where):
                if folder is None:
                    inputs = [args.scenario]
                    folder = stack.enter_context(
                        RunFolder.create(out, command="sweep", force=args.force, inputs=inputs)
                    )
                    start_folder(out, plan, n_samples, folder=folder)
                else:
                    folder.write_running(plan.name)
                if library is not None and args.scheduler is None:
                    # the local workers would step in the virtual machine, each sample ~20x its compiled cost,
                    # on the cores the compiler needs: they start once the library is there
                    library.join()
                bar = progress(n_samples, f"sweep {plan.name}", unit="sample")
                try:
                    result = run_sweep(plan, folder.path, n_samples, client, progress=bar, library=library)
                finally:
                    bar.close()
        finally:
            if library is not None:
                library.join()
    return folder, result, where


def _aggregate_and_report(
    args: argparse.Namespace, plan: Any, out: Path, n_samples: int, result: Any, where: str
) -> int:
    """Aggregate, draw, print; returns the exit status."""
    from murkit.interrupt import deferred_interrupts
    from murkit.sweep.aggregate import aggregate

    with deferred_interrupts():  # the aggregate files are not cut by a second signal
        summary = aggregate(out, plan, n_samples, run=result, extra={"scheduler": where})
    if summary["samples_done"] and not args.no_report and result.status != "interrupted":
        from murkit.report.figures import write_figures
        from murkit.report.html import write_report

        write_figures(out)
        write_report(out)
    rate = result.throughput_per_min
    print(
        f"murkit sweep: {plan.name}: {summary['samples_done']} of {n_samples} samples done, "
        f"{summary['samples_failed']} failed, {summary['samples_missing']} missing ({where}; this run "
        f"{result.done + result.failed} in {result.wall_time:.1f} s"
        + (f", {rate:.1f} samples/min)" if rate else ")")
    )
    print(f"  results in {out}/")
    if plan.scenario.options.output_format != "csv":  # a sweep's samples are small tables, read back as CSV
        print(f"  note: simulation.output_format: {plan.scenario.options.output_format} applies to murkit "
              "simulate; a sweep writes its samples and tables as CSV")  # fmt: skip
    if result.status == "interrupted":
        sys.stderr.write(
            f"murkit sweep: interrupted; finished samples are kept: rerun with --resume --out {out}\n"
        )
        return 128 + (result.signal or 2)
    if result.lost:
        sys.stderr.write(
            f"murkit sweep: {result.lost} sample(s) lost to the cluster ({'; '.join(result.lost_messages[:2])}); "
            f"rerun with --resume --out {out}\n"
        )
        return 1
    if summary["samples_failed"]:
        first = summary["failures"][0]
        sys.stderr.write(
            f"murkit sweep: {summary['samples_failed']} sample(s) failed (sample {first['sample']}: "
            f"{first['message']}); see summary.json\n"
        )
    return 0 if summary["samples_done"] else 1
