"""``murkit simulate SCENARIO.yaml [--out DIR]``: simulate a morphology scenario (spec 00).

When the scenario has a ``controller:`` section (and optionally ``faults:``), the morphology is flown by
:class:`murkit.assembly.controller.AssemblyController` with the fault layer between its commands and the
thrusters; the result folder then also holds ``control.csv`` and the summary reports tracking errors,
rebuilds and fault detection times.
"""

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
    from murkit.assembly.scenario import control_from_scenario

    scenario = load_scenario(args.scenario)
    config, faults = control_from_scenario(scenario)
    out = prepare_out_dir(args.out or Path("results") / scenario.name, force=args.force)
    sim = Simulation(
        scenario.morphology, scenario.X0, env=scenario.env, inputs=scenario.inputs, options=scenario.options
    )
    for ev in scenario.events:
        sim.schedule(ev)
    controller = None
    if config is not None:
        from murkit.assembly.controller import AssemblyController
        from murkit.assembly.faults import FaultInjector

        injector = FaultInjector(faults, scenario.morphology, rho=scenario.env.rho) if faults else None
        controller = AssemblyController(config, faults=injector)
        sim.set_controller(controller, config.period)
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
    extra: dict[str, Any] = {"scenario_file": str(Path(args.scenario).resolve())}
    traj = sim.trajectory(scenario.name)
    if controller is not None:
        from murkit.assembly.summary import control_summary, fault_events, write_control_csv

        extra.update(control_summary(controller, sim.t))
        extra["events"] = traj.summary()["events"] + fault_events(controller)
        write_control_csv(out / "control.csv", controller)
    write_run(out, traj, scenario.morphology, status=status, message=message, extra=extra)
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
    if controller is not None:
        _print_control(extra)
    print(f"  results in {out}/")
    if message:
        sys.stderr.write(f"murkit simulate: {message}\n")
    return code


def _print_control(extra: dict[str, Any]) -> None:
    """One line on tracking and one per scheduled fault."""
    track = extra["control"]["tracking"]
    if track["max"] is not None:
        print(f"  tracking error: max {track['max']:.3f} m, rms {track['rms']:.3f} m")
    for det in extra.get("fault_detection", []):
        when = f"detected after {det['detection_time']:.2f} s" if det["detected"] else "NOT detected"
        print(f"  fault {det['kind']} {det['module']}.t{det['thruster']} at {det['at']:g} s: {when}")
    te = extra.get("tracking_error")
    if te and te["before_fault"]["max"] is not None and te["after_fault"]["max"] is not None:
        print(
            f"  tracking error before / after the fault: {te['before_fault']['max']:.3f} / "
            f"{te['after_fault']['max']:.3f} m (max)"
        )
