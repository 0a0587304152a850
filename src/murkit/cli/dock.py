"""``murkit dock SCENARIO.yaml [--out DIR]``: run a rendezvous-and-docking scenario (spec 00; spec 05).

A thin layer over :func:`murkit.scenario.docking.load_docking_scenario`, :func:`murkit.control.docking_run.
run_docking` and :func:`murkit.control.docking_results.write_docking_results`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from murkit.cli.common import add_out_arguments, progress


def register(sub: Any) -> None:
    """Add the ``dock`` subcommand."""
    parser = sub.add_parser(
        "dock",
        help="run a rendezvous-and-docking scenario (distributed MPC)",
        description="Run a rendezvous-and-docking scenario under the distributed MPC of spec 05 and write a "
        "result folder (trajectory.csv, bearings.csv, multipliers.csv, solver.csv, summary.json, figures).",
    )
    parser.add_argument("scenario", metavar="SCENARIO.yaml", help="docking scenario file")
    add_out_arguments(parser)
    parser.add_argument("--samples", type=int, default=None, help="override simulation.samples")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key (dotted path, YAML value), e.g. --set controller.rounds=5; repeatable",
    )
    parser.add_argument(
        "--centralised", action="store_true", help="use the centralised MPC baseline instead of the DMPC"
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load, run and write; bad input raises :class:`murkit.errors.MurkitInputError` (exit status 2)."""
    from murkit.control.docking_results import write_docking_results
    from murkit.control.docking_run import run_docking
    from murkit.errors import MurkitInputError
    from murkit.results import prepare_out_dir
    from murkit.scenario.docking import load_docking_scenario

    overrides = list(args.overrides)
    if args.samples is not None:
        if args.samples < 1:
            raise MurkitInputError("--samples must be at least 1", key="--samples")
        overrides.append(f"simulation.samples={args.samples}")
    scenario = load_docking_scenario(args.scenario, overrides)
    out_path = Path(args.out) if args.out else Path("results") / f"{scenario.name}-dock"
    out = prepare_out_dir(out_path, force=args.force)

    controller = None
    if args.centralised:
        from murkit.control.centralised import CentralisedDockingController

        controller = CentralisedDockingController(scenario)
    with progress(scenario.samples, desc=f"dock {scenario.name}", unit="sample") as bar:
        result = run_docking(scenario, bar.update, controller=controller)
    write_docking_results(result, out, figures=not args.no_figures)
    status = f"docked at t = {result.docking_time:.2f} s" if result.docking_time is not None else "not docked"
    sys.stdout.write(
        f"{scenario.name}: {status}; {result.t.size - 1} samples; "
        f"bit rate {result.bit_rate() / 1e6:.2f} Mbit/s; "
        f"results in {out}\n"
    )
    return 0
