"""``murkit simulate SCENARIO.yaml``: simulate a morphology scenario.

The developer's notes on the command follow; ``murkit simulate --help`` shows :data:`DESCRIPTION`.

When the scenario has a ``controller:`` section (and optionally ``faults:``), the morphology is flown by
:class:`murkit.assembly.controller.AssemblyController` with the fault layer between its commands and the
thrusters; the result folder then also holds ``control.csv`` and the summary reports tracking errors,
rebuilds and fault detection times.

The rows are streamed to the result folder while the run goes on (memory stays flat however long it is), and
``summary.json`` says ``"status": "running"`` until the end. The summary also holds the run's energy balance
(thruster work, dissipation, change of stored energy; :mod:`murkit.sim.energy`).

Ending a run early keeps a consistent result folder (complete rows up to the time reached):

* Ctrl-C (SIGINT) or SIGTERM: ``"status": "interrupted"`` with ``"t_reached"``; exit status 130 / 143.
* A numerical fault (a non-finite state or command, a weld residual over its bound): ``"status": "failed"``
  with the diagnostic in ``"message"`` and ``"fault"``; exit status 1 and the diagnostic on stderr.
* Results that cannot be written (a full disk, a read-only file system): ``"status": "failed"`` where the
  summary can still be written, one paragraph naming the path and the cause, exit status 74.
* ``kill -9``: ``summary.json`` still says ``"running"``; a streamed file may end in a partial row, which
  :func:`murkit.results.read_csv` drops.

The folder is a :class:`murkit.results.RunFolder`: marked as murkit's, locked while the run goes on (a second
run on it is refused), and cleared by ``--force`` of murkit's own files only (the scenario file stays).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from murkit.cli.common import add_mcap_arguments, add_out_arguments, mcap_options, progress

if TYPE_CHECKING:
    from murkit.results import RunFolder

DESCRIPTION = """\
Simulate a morphology scenario (modules, their connections, inputs, events, and optionally a controller and
thruster faults) and write a result folder: trajectory.csv, residuals.csv, constraint_forces.csv,
summary.json and PNG figures (plus control.csv when the scenario has a controller).

The rows are written while the run goes on, and summary.json says "running" until the end. Ending early
keeps a consistent folder:
  Ctrl-C or SIGTERM     "interrupted" with the time reached; exit status 130 / 143
  a numerical fault     "failed" with the diagnostic; exit status 1
  a disk that is full   "failed" where the summary can still be written; exit status 74
Bad input (a wrong or unknown key, a file that cannot be read) exits with status 2 before anything is
written. An existing folder is refused unless --force, which clears murkit's own files only.

A docking scenario (with 'vehicles:') is run with 'murkit dock' instead."""
"""What ``murkit simulate --help`` says."""


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    parser = sub.add_parser("simulate", help="simulate a morphology scenario", description=DESCRIPTION,
                            formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("scenario", metavar="SCENARIO.yaml", help="morphology scenario file")
    add_out_arguments(parser)
    add_mcap_arguments(parser)
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command; returns the exit status (0 ok, 1 numerical failure, 2 bad input, 130/143 interrupted)."""
    from murkit.interrupt import Interrupted, exit_status, signal_handlers

    try:
        with signal_handlers():
            return _run(args)
    except Interrupted as err:  # outside the run (loading, building, figures): the folder is as it was
        sys.stderr.write(f"murkit simulate: interrupted ({signal_name(err)})\n")
        return exit_status(err)


def signal_name(err: BaseException) -> str:
    """``"SIGINT"`` / ``"SIGTERM"`` of an interruption."""
    from murkit.interrupt import Interrupted

    return str(err.args[0]) if isinstance(err, Interrupted) and err.args else "SIGINT"


def _run(args: argparse.Namespace) -> int:
    from murkit.cli.file_kind import load_morphology_scenario
    from murkit.results import RunFolder, align_rows
    from murkit.scenario.control_sections import control_from_scenario

    args.mcap_options = mcap_options(args)
    scenario = load_morphology_scenario(args.scenario)
    config, faults = control_from_scenario(scenario)
    out = args.out or Path("results") / scenario.name
    with RunFolder.create(out, command="simulate", force=args.force, inputs=[args.scenario]) as folder:
        folder.write_running(scenario.name, scenario_file=str(Path(args.scenario).resolve()))
        try:
            return _simulate(args, scenario, config, faults, folder)
        except OSError:  # a streamed file could not be written (full disk): cut the tables to the same row
            from murkit.sim.rows import RESULT_FILES

            align_rows([folder.path / name for name in RESULT_FILES])
            raise


def _simulate(args: argparse.Namespace, scenario: Any, config: Any, faults: Any, folder: RunFolder) -> int:
    """The run in its folder: simulate, write the results, record the status."""
    import numpy as np

    from murkit.errors import SolverError
    from murkit.interrupt import deferred_interrupts, exit_status
    from murkit.sim.output import write_run
    from murkit.sim.simulation import Simulation

    out = folder.path
    options = dataclasses.replace(scenario.options, energy=True)
    sim = Simulation(
        scenario.morphology,
        scenario.X0,
        env=scenario.env,
        inputs=scenario.inputs,
        options=options,
        stream_to=out,
    )
    for ev in scenario.events:
        sim.schedule(ev)
    controller = None
    if config is not None:
        from murkit.assembly.controller import AssemblyController
        from murkit.assembly.thruster_faults import FaultInjector

        injector = FaultInjector(faults, scenario.morphology, rho=scenario.env.rho) if faults else None
        controller = AssemblyController(config, faults=injector)
        sim.set_controller(controller, config.period)
    status, message, code = "completed", None, 0
    bar = progress(scenario.duration, f"simulate {scenario.name}")
    try:
        sim.run_until(scenario.duration, progress=bar)
    except KeyboardInterrupt as err:
        status, code = "interrupted", exit_status(err)
        message = f"interrupted by {signal_name(err)} at t = {sim.t:.6g} s; the rows up to there are kept"
    except (SolverError, ArithmeticError, np.linalg.LinAlgError) as err:  # numerical failures of the run
        text = (
            str(err) if isinstance(err, SolverError) else f"{type(err).__name__} at t = {sim.t:.6g} s: {err}"
        )
        status, message, code = "failed", text, 1
    finally:
        bar.close()
    extra: dict[str, Any] = {"scenario_file": str(Path(args.scenario).resolve()), "t_reached": sim.t}
    with deferred_interrupts():  # a second signal does not cut the result files
        traj = sim.trajectory(scenario.name)
        sim.close()
        extra["energy"] = sim.energy().to_dict()
        extra["pwm_saturated_commands"] = sim.pwm_saturations
        if sim.fault is not None:
            extra["fault"] = sim.fault.to_dict()
        if sim.water_warnings:
            extra["water_warnings"] = sim.water_warnings
        if controller is not None:
            from murkit.assembly.summary import control_summary, fault_events, write_control_csv

            extra.update(control_summary(controller, sim.t))
            extra["events"] = traj.summary()["events"] + fault_events(controller)
            write_control_csv(out / "control.csv", controller)
        write_run(out, traj, scenario.morphology, status=status, message=message, extra=extra)
    if status != "interrupted":  # after Ctrl-C, leave quickly: the data are on disk
        _extras(out, args)
    folder.finish(status, code, message)
    print(
        f"murkit simulate: {scenario.name}: {status} at t = {sim.t:.6g} s; {traj.steps} steps of {traj.dt:g} s "
        f"in {traj.wall_time:.2f} s wall"
    )
    print(f"  max constraint residuals: {traj.max_residuals[0]:.2e} m, {traj.max_residuals[1]:.2e} rad")
    e = extra["energy"]
    print(
        f"  energy: thrusters {e['thruster_work_J']:.4g} J, dissipated {e['dissipated_J']:.4g} J, stored "
        f"{e['final_J'] - e['initial_J']:+.4g} J; balance error {e['error_J']:.2e} J"
    )
    if controller is not None:
        _print_control(extra)
    _print_water(sim.event_log + sim.water_warnings)
    print(f"  results in {out}/")
    if message:
        lead = "murkit simulate: " + ("" if status == "interrupted" else f"{status}: ")
        sys.stderr.write(textwrap.fill(lead + message, width=110) + "\n")
    return code


def _extras(out: Path, args: argparse.Namespace) -> None:
    """Figures and MCAP; a failure here is reported, the result folder stays valid."""
    try:
        if not args.no_figures:
            from murkit.report.figures import write_figures

            write_figures(out)
        if args.mcap:
            from murkit.cli.common import write_mcap_file

            write_mcap_file(out, out / "run.mcap", args.mcap_options)
    except (OSError, ValueError, RuntimeError) as err:
        sys.stderr.write(f"murkit simulate: figures/MCAP not written ({type(err).__name__}: {err})\n")


def _print_water(events: list[dict[str, Any]], most: int = 5) -> None:
    """One line per breach or grounding of a hull (the first ``most``; all are in summary.json)."""
    water = [e for e in events if e.get("type") in ("breach", "ground")]
    for e in water[:most]:
        if e["type"] == "ground":
            print(
                f"  water: '{e['module']}' reached the sea floor at t = {e['t']:.4g} s (z = {e['z']:.3g} m)"
            )
        elif "note" in e:
            print(
                f"  warning: '{e['module']}' rose wholly above z = {e['surface_z']:g} m at t = {e['t']:.4g} s, but the "
                "scenario sets no water surface (environment.surface_z): its buoyancy is still fully immersed"
            )
        else:
            print(
                f"  water: '{e['module']}' breached the surface at t = {e['t']:.4g} s (top at z = {e['z']:.3g} m)"
            )
    if len(water) > most:
        print(f"  water: {len(water) - most} more breach/ground events in summary.json")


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
