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

* Ctrl-C (SIGINT) or SIGTERM: ``"status": "interrupted"`` with ``"t_reached"`` and ``"interrupted_phase"``
  (``build``, ``graphs``, ``codegen``, ``compile``, ``stepping``, ``results``); exit status 130 / 143. The signal
  is handled promptly in every phase (issue 15, item 8): while the scenario loads nothing is written yet;
  CasADi's build and C generation poll for it after each step; the compiler child is killed at once; while
  the results are written it takes effect when they are complete. A signal while the figures are drawn after
  a completed run leaves ``"status": "completed"`` (the results are whole) with ``"figures": "interrupted"``
  and the exit status 130 / 143 in ``"exit_status"``; ``murkit report DIR`` draws them later. A signal after
  the summary is final changes nothing.
* A numerical fault (a non-finite state or command, a weld residual over its bound): ``"status": "failed"``
  with the diagnostic in ``"message"`` and ``"fault"``; exit status 1 and the diagnostic on stderr.
* Results that cannot be written (a full disk, a read-only file system): ``"status": "failed"`` where the
  summary can still be written, one paragraph naming the path and the cause, exit status 74.
* ``kill -9``: ``summary.json`` still says ``"running"``; a streamed file may end in a partial row, which
  :func:`murkit.results.read_csv` drops.

The summary says which engine ran (``"engine"``: ``"c"``, ``"vm"``, ``"vm+c"``, ``"numpy"``), the seconds
spent compiling (``"compile_time_s"``) and whether the compiled library came from the cache
(``"compile_cache_hit"``); ``--verbose`` prints each phase on stderr.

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

from murkit.cli.common import (
    add_live_arguments,
    add_mcap_arguments,
    add_out_arguments,
    closing_live,
    live_options,
    live_progress,
    mcap_options,
    progress,
    start_live,
)

if TYPE_CHECKING:
    from murkit.results import RunFolder

DESCRIPTION = """\
Simulate a morphology scenario (modules, their connections, inputs, events, and optionally a controller and
thruster faults) and write a result folder: trajectory.csv, residuals.csv, constraint_forces.csv,
summary.json and PNG figures (plus control.csv when the scenario has a controller).

The rows are written while the run goes on, and summary.json says "running" until the end. Ending early
keeps a consistent folder:
  Ctrl-C or SIGTERM     "interrupted" with the time reached; exit status 130 / 143 (during the
                        figures of a completed run: "completed" with "figures": "interrupted")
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
    add_live_arguments(parser)
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--verbose", action="store_true", help="print each phase of the run on stderr")
    parser.set_defaults(func=run)


PHASE_WORDS = {
    "load": "loading the scenario",
    "build": "building the model",
    "graphs": "building the model",
    "codegen": "generating C",
    "compile": "compiling",
    "stepping": "stepping",
    "results": "writing the results",
    "figures": "drawing the figures",
}
"""What each phase of :mod:`murkit.interrupt` is called in messages."""


def _phase_words(name: str) -> str:
    return PHASE_WORDS.get(name, name or "starting")


def run(args: argparse.Namespace) -> int:
    """Run the command; returns the exit status (0 ok, 1 numerical failure, 2 bad input, 130/143 interrupted)."""
    from murkit.interrupt import Interrupted, exit_status, set_phase_listener, signal_handlers, signal_phase
    from murkit.report.figure_worker import figure_worker

    if getattr(args, "verbose", False):
        set_phase_listener(_say_phase)
    try:  # the figure process imports matplotlib while this one loads, builds and steps (decision 020)
        with signal_handlers(), figure_worker(not args.no_figures) as args.figure_worker:
            return _run(args)
    except Interrupted as err:  # before the folder was made (loading): nothing was written
        where = _phase_words(signal_phase())
        sys.stderr.write(f"murkit simulate: interrupted ({signal_name(err)}) while {where}\n")
        return exit_status(err)
    finally:
        set_phase_listener(None)


def _say_phase(name: str) -> None:
    sys.stderr.write(f"murkit simulate: phase {name}\n")
    sys.stderr.flush()


def signal_name(err: BaseException) -> str:
    """``"SIGINT"`` / ``"SIGTERM"`` of an interruption."""
    from murkit.interrupt import Interrupted

    return str(err.args[0]) if isinstance(err, Interrupted) and err.args else "SIGINT"


def _run(args: argparse.Namespace) -> int:
    from murkit.cli.file_kind import load_morphology_scenario
    from murkit.interrupt import phase, polled_interrupts
    from murkit.results import RunFolder, align_rows
    from murkit.scenario.control_sections import control_from_scenario

    args.mcap_options = mcap_options(args)
    args.live_options = live_options(args)
    with polled_interrupts(), phase("load"):
        scenario = load_morphology_scenario(args.scenario)
        config, faults = control_from_scenario(scenario)
    out = args.out or Path("results") / scenario.name
    args.live_server = start_live(args.live_options, "simulate", scenario.morphology.names)
    with (
        closing_live(args.live_server),
        RunFolder.create(out, command="simulate", force=args.force, inputs=[args.scenario]) as folder,
    ):
        folder.write_running(scenario.name, scenario_file=str(Path(args.scenario).resolve()))
        try:
            return _simulate(args, scenario, config, faults, folder)
        except OSError:  # a streamed file could not be written (full disk): cut the tables to the same row
            from murkit.sim.rows import RESULT_FILES

            align_rows([folder.path / name for name in RESULT_FILES])
            raise


def _prepare(scenario: Any, config: Any, faults: Any, out: Path, live: Any) -> tuple[Any, Any]:
    """The simulation (model built, compiled library loaded where cached) and its controller, or None."""
    from murkit.sim.simulation import Simulation

    options = dataclasses.replace(scenario.options, energy=True)
    sim = Simulation(
        scenario.morphology,
        scenario.X0,
        env=scenario.env,
        inputs=scenario.inputs,
        options=options,
        stream_to=out,
        observer=live.observer(scenario.morphology.names) if live is not None else None,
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
    return sim, controller


def _interrupted_before_run(folder: RunFolder, err: BaseException, scenario_file: str) -> int:
    """A signal while the model was built: the summary says so (no step was taken), exit 128 + N."""
    from murkit.interrupt import exit_status, signal_phase

    code, where = exit_status(err), signal_phase() or "build"
    message = f"interrupted by {signal_name(err)} while {_phase_words(where)}; no step was taken"
    folder.write_status("interrupted", t_reached=0.0, interrupted_phase=where, scenario_file=scenario_file)
    folder.finish("interrupted", code, message)
    sys.stderr.write(f"murkit simulate: {message}\n")
    return code


def _simulate(args: argparse.Namespace, scenario: Any, config: Any, faults: Any, folder: RunFolder) -> int:
    """The run in its folder: build, simulate, write the results and figures, record the status."""
    import numpy as np

    from murkit.errors import ScenarioError, SolverError
    from murkit.interrupt import exit_status, phase, signal_phase

    out = folder.path
    try:
        with phase("build"):
            sim, controller = _prepare(scenario, config, faults, out, args.live_server)
            if (
                not args.no_figures
            ):  # the figures get the rows reduced while written: no read-back (decision 020)
                from murkit.results.decimate import DISPLAY_MAX_ROWS, is_pose_column

                sim.keep_display_rows(scenario.duration, DISPLAY_MAX_ROWS, is_pose_column)
    except KeyboardInterrupt as err:
        return _interrupted_before_run(folder, err, str(Path(args.scenario).resolve()))
    status, message, code = "completed", None, 0
    extra: dict[str, Any] = {"scenario_file": str(Path(args.scenario).resolve())}
    if scenario.notes:  # supply voltages ignored or clamped (murkit.scenario.battery), said once
        extra["notes"] = list(scenario.notes)
    bar = progress(scenario.duration, f"simulate {scenario.name}")
    feed = live_progress(args.live_server, sim, bar)
    try:
        with phase("stepping"):
            sim.run_until(scenario.duration, progress=feed)
            feed.update(0.0)  # the events of the end time, and the last samples to the live view
    except KeyboardInterrupt as err:
        status, code = "interrupted", exit_status(err)
        extra["interrupted_phase"] = signal_phase() or "stepping"
        message = (
            f"interrupted by {signal_name(err)} at t = {sim.t:.6g} s while "
            f"{_phase_words(extra['interrupted_phase'])}; the rows up to there are kept"
        )
    except ScenarioError as err:  # a scenario event that cannot be carried out (a weld out of reach)
        status, message, code = "failed", str(err), 2
    except (SolverError, ArithmeticError, np.linalg.LinAlgError) as err:  # numerical failures of the run
        text = (
            str(err) if isinstance(err, SolverError) else f"{type(err).__name__} at t = {sim.t:.6g} s: {err}"
        )
        status, message, code = "failed", text, 1
    finally:
        bar.close()
    traj, code = _write_results(args, scenario, sim, controller, folder, status, message, extra, code)
    return _finish(folder, scenario, traj, status, message, code, extra, controller is not None)


def _write_results(
    args: argparse.Namespace,
    scenario: Any,
    sim: Any,
    controller: Any,
    folder: RunFolder,
    status: str,
    message: str | None,
    extra: dict[str, Any],
    code: int,
) -> tuple[Any, int]:
    """The result files (never cut by a signal), then the figures of a run that was not interrupted.

    Returns the trajectory and the exit status (130 / 143 when a signal cut the figures).
    """
    from murkit.interrupt import deferred_interrupts, exit_status, phase
    from murkit.sim.output import write_run

    out = folder.path
    traj = display = None
    figures = "skipped"
    try:
        with deferred_interrupts(), phase("results"):  # a signal here is raised when the files are complete
            extra["t_reached"] = sim.t
            extra.update(sim.engine_summary())
            extra.update(sim.constraint_summary())
            traj = sim.trajectory(scenario.name)
            sim.close()
            display = sim.display_rows()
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
            with phase("figures"):
                figures = _extras(out, args, display)
    except KeyboardInterrupt as err:
        if traj is None or status == "interrupted":
            raise
        figures, code = "interrupted", exit_status(err)
        note = (
            f"figures interrupted by {signal_name(err)}; the results are complete (murkit report "
            f"{out} draws the figures)"
        )
        extra["figures_message"] = note
        sys.stderr.write(f"murkit simulate: {note}\n")
    extra["figures"] = figures
    with deferred_interrupts():
        _note_summary(out, {k: extra[k] for k in ("figures", "figures_message") if k in extra})
    return traj, code


def _note_summary(out: Path, keys: dict[str, Any]) -> None:
    """Add keys to the run's ``summary.json`` (an atomic rewrite)."""
    import json

    from murkit.results import write_json

    path = out / "summary.json"
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc.update(keys)
    write_json(path, doc)


def _finish(
    folder: RunFolder,
    scenario: Any,
    traj: Any,
    status: str,
    message: str | None,
    code: int,
    extra: dict[str, Any],
    control: bool,
) -> int:
    """Record the end in the folder and print the run's lines; a signal from here on changes nothing."""
    from murkit.interrupt import deferred_interrupts

    try:
        with deferred_interrupts():
            folder.finish(status, code, message)
            _print_run(folder.path, scenario, traj, status, message, extra, control)
    except KeyboardInterrupt:
        pass  # the outcome is recorded: the exit status stays the one the summary names
    return code


def _print_run(
    out: Path,
    scenario: Any,
    traj: Any,
    status: str,
    message: str | None,
    extra: dict[str, Any],
    control: bool,
) -> None:
    """The run's lines on stdout, its message on stderr."""
    import numpy as np

    from murkit.cli.energy_line import energy_line

    print(
        f"murkit simulate: {scenario.name}: {status} at t = {extra['t_reached']:.6g} s; {traj.steps} steps of "
        f"{traj.dt:g} s in {traj.wall_time:.2f} s wall ({extra['engine']} engine)"
    )
    print(f"  max constraint residuals: {traj.max_residuals[0]:.2e} m, {traj.max_residuals[1]:.2e} rad")
    print(energy_line(extra["energy"], in_current=bool(np.any(scenario.env.current_n))))
    if control:
        _print_control(extra)
    _print_water(list(traj.events) + extra.get("water_warnings", []))
    for note in extra.get("notes", ()):
        print(f"  note: {note}")
    print(f"  results in {out}/")
    if message:
        lead = "murkit simulate: " + ("" if status == "interrupted" else f"{status}: ")
        sys.stderr.write(textwrap.fill(lead + message, width=110) + "\n")


def _extras(out: Path, args: argparse.Namespace, display: Any = None) -> str:
    """Figures and MCAP; a failure here is reported, the result folder stays valid.

    ``display``: the trajectory rows reduced for the figures while the run wrote them (or None: read back).

    Returns
    -------
    str
        What became of the figures: ``"written"``, ``"skipped"`` (``--no-figures``) or ``"failed"``.
    """
    figures = "skipped"
    try:
        if not args.no_figures:
            from murkit.report.figure_worker import draw_figures

            figures = "failed"
            draw_figures(out, getattr(args, "figure_worker", None), display)
            figures = "written"
        if args.mcap:
            from murkit.cli.common import write_mcap_file

            write_mcap_file(out, out / "run.mcap", args.mcap_options)
    except (OSError, ValueError, RuntimeError) as err:
        sys.stderr.write(f"murkit simulate: figures/MCAP not written ({type(err).__name__}: {err})\n")
    return figures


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
