"""``murkit simulate SCENARIO.yaml [--out DIR]``: simulate a morphology scenario (spec 00)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from murkit.cli.common import add_out_arguments, progress
from murkit.errors import SolverError
from murkit.results import prepare_out_dir
from murkit.scenario.morphology import load_scenario
from murkit.sim.output import write_run
from murkit.sim.simulation import Simulation


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    parser = sub.add_parser("simulate", help="simulate a morphology scenario", description=__doc__)
    parser.add_argument("scenario", help="scenario file (YAML, spec 00)")
    add_out_arguments(parser)
    parser.add_argument("--mcap", action="store_true", help="also write run.mcap (Foxglove / ROS 2 tools)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command; returns the exit status (0 ok, 1 numerical failure, 2 bad input, 130 interrupted)."""
    scenario = load_scenario(args.scenario)
    out = prepare_out_dir(args.out or Path("results") / scenario.name, force=args.force)
    sim = Simulation(
        scenario.morphology, scenario.X0, env=scenario.env, inputs=scenario.inputs, options=scenario.options
    )
    for ev in scenario.events:
        sim.schedule(ev)
    status, message, code = "completed", None, 0
    bar = progress(scenario.duration, f"simulate {scenario.name}")
    try:
        sim.run_until(scenario.duration, progress=bar)
    except KeyboardInterrupt:
        status, message, code = "interrupted", f"interrupted at t = {sim.t:.3f} s", 130
    except SolverError as err:
        status, message, code = "failed", str(err), 1
    finally:
        bar.close()
    extra = {"scenario_file": str(Path(args.scenario).resolve())}
    write_run(
        out, sim.trajectory(scenario.name), scenario.morphology, status=status, message=message, extra=extra
    )
    if not args.no_figures:
        from murkit.report.figures import write_figures

        write_figures(out)
    if args.mcap:
        from murkit.report.mcap_export import export_mcap

        export_mcap(out, out / "run.mcap")
    t = sim.trajectory(scenario.name)
    print(
        f"murkit simulate: {scenario.name}: {status}; {t.steps} steps of {t.dt:g} s in {t.wall_time:.2f} s wall"
    )
    print(f"  max constraint residuals: {t.max_residuals[0]:.2e} m, {t.max_residuals[1]:.2e} rad")
    print(f"  results in {out}/")
    if message:
        sys.stderr.write(f"murkit simulate: {message}\n")
    return code
