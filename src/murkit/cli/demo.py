"""``murkit demo [--out DIR]``: rendezvous, docking, and the docked pair flown as one morphology (spec 00)."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from murkit.cli.common import (
    add_live_arguments,
    add_mcap_arguments,
    add_out_arguments,
    closing_live,
    live_options,
    mcap_options,
    start_live,
)

if TYPE_CHECKING:
    from murkit.results import RunFolder

DESCRIPTION = (
    "The embedded demo: two BlueROVs rendezvous and dock under distributed MPC, the docked pair is flown as "
    "one vehicle, and they undock. Writes a result folder (a new murkit-demo folder unless --out is given) "
    "with the trajectories, figures and report.html. With --live the run is shown in Foxglove while it runs."
)
"""What ``murkit demo --help`` says."""


def register(sub: Any) -> None:
    """Add the ``demo`` subcommand."""
    parser = sub.add_parser("demo", help="the embedded demo: dock two BlueROVs, fly the pair, undock",
                            description=DESCRIPTION)  # fmt: skip
    add_out_arguments(parser, default=None)
    add_mcap_arguments(parser)
    add_live_arguments(parser)
    parser.add_argument(
        "--docking-samples", type=int, default=None, help="cap the docking phase at N samples (quick looks)"
    )
    parser.set_defaults(func=run)


def _default_out() -> Path:
    base = Path("murkit-demo")
    if not base.exists():
        return base
    k = 2
    while Path(f"murkit-demo-{k}").exists():
        k += 1
    return Path(f"murkit-demo-{k}")


def run(args: argparse.Namespace) -> int:
    """Run the demo and write the result folder (a new ``murkit-demo[-k]`` folder unless ``--out`` is given).

    Ctrl-C (SIGINT) or SIGTERM ends it early with the results reached so far written (``summary.json``
    ``"status": "interrupted"``), exit status 130 / 143; a numerical fault gives ``"failed"`` and exit status 1.
    """
    from murkit.interrupt import Interrupted, exit_status, signal_handlers

    try:
        with signal_handlers():
            return _run(args)
    except KeyboardInterrupt as err:
        name = err.args[0] if isinstance(err, Interrupted) and err.args else "SIGINT"
        sys.stderr.write(f"murkit demo: interrupted ({name}); the results reached so far are written\n")
        return exit_status(err)


def _run(args: argparse.Namespace) -> int:
    from murkit.results import RunFolder

    args.mcap_options = mcap_options(args)
    args.live_options = live_options(args)
    if args.live_options is not None:
        from murkit.demo import DOCKING_PORTS

        args.live_server = start_live(args.live_options, "demo", tuple(DOCKING_PORTS))
    else:
        args.live_server = None
    with (
        closing_live(args.live_server),
        RunFolder.create(args.out or _default_out(), command="demo", force=args.force) as folder,
    ):
        code = _demo(args, folder)
        folder.finish(None, code)
        return code


def _demo(args: argparse.Namespace, folder: RunFolder) -> int:
    from tqdm import tqdm

    from murkit.demo import run_demo
    from murkit.errors import SolverError
    from murkit.report.figures import write_figures
    from murkit.report.html import write_report

    out = folder.path
    bar = tqdm(total=100, desc="murkit demo", unit="%", disable=not sys.stderr.isatty(), leave=False)
    state = {"last": 0}

    def progress(phase: str, fraction: float) -> None:
        base = 0 if phase == "docking" else 50
        value = int(base + 50 * min(1.0, fraction))
        if value > state["last"]:
            bar.update(value - state["last"])
            state["last"] = value
        bar.set_postfix_str(phase)

    def log(msg: str) -> None:
        bar.write(msg) if not bar.disable else print(msg, flush=True)

    log("murkit demo: two BlueROVs rendezvous and dock, fly as one morphology, and undock")
    try:
        result = run_demo(
            out,
            progress=progress,
            log=log,
            docking_samples=args.docking_samples,
            folder=folder,
            live=args.live_server,
        )
    except SolverError as err:
        sys.stderr.write(textwrap.fill(f"murkit demo: failed: {err}", width=110) + "\n")
        print(f"  partial results in {out}/")
        return 1
    finally:
        bar.close()
    figures = write_figures(out)
    report = write_report(out)
    if args.mcap:
        from murkit.cli.common import write_mcap_file

        write_mcap_file(out, out / "run.mcap", args.mcap_options)
    print(
        f"murkit demo: done in {result.wall_time:.0f} s wall; docking {f'at t = {result.t_capture:.2f} s' if result.captured else 'not captured'}"
    )
    if result.tracking_max is not None:
        print(f"  docked pair under the assembly LQR: largest tracking error {result.tracking_max:.3f} m")
    print(
        f"  results:  {out}/ (trajectory.csv, summary.json, bearings.csv, docking/, {len(figures)} figures)"
    )
    print(f"  report:   {report}")
    return 0
