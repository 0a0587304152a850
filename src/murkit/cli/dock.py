"""``murkit dock SCENARIO.yaml [--out DIR] [--agents inprocess|processes]``: run a docking scenario (spec 05).

A thin layer over :func:`murkit.scenario.docking.load_docking_scenario`, :func:`murkit.docking.run.
run_docking` and :func:`murkit.docking.results.write_docking_results`. With ``--agents processes``
every vehicle's agent runs in its own OS process and negotiates over Zenoh (issue 8;
:mod:`murkit.docking.agents`): ``--network FILE`` sets link faults, timeouts and the message encoding
(:mod:`murkit.docking.agents.network`), ``--router tcp/HOST:PORT`` joins a Zenoh router instead of the default
peer mesh on loopback. The result folder then also holds ``network.csv``, ``agents/<vehicle>.log`` and a
``"distributed"`` section and an ``"outcome"`` sentence in ``summary.json``.

Exit status: 0 when the run finished, 1 when an agent process failed (results still written; the message names
the agent), 2 for bad input, 128 + the signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP with
``--agents processes``): a sample in progress is finished (in-process) or abandoned (processes: the agents are
stopped), and the samples done so far are written with ``"status": "interrupted"`` and ``"t_reached"`` in
``summary.json`` (no figures); 74 when the results cannot be written (full disk, read-only file system; the
summary says ``"failed"`` where it can). While the run is under way ``summary.json`` says ``"running"`` and
the rows of ``trajectory.csv``, ``bearings.csv`` and ``inputs.csv`` are appended sample by sample, so a folder
of a run killed with SIGKILL is recognisable and keeps the samples done. The folder is a
:class:`murkit.results.RunFolder` (marked, locked for the run, ``--force`` clears only murkit's files).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from typing import Any

from murkit.cli.common import (
    add_live_arguments,
    add_mcap_arguments,
    add_out_arguments,
    closing_live,
    live_options,
    mcap_options,
    progress,
    start_live,
)

DESCRIPTION = """\
Run a rendezvous-and-docking scenario under distributed model predictive control and write a result folder
(trajectory.csv, bearings.csv, inputs.csv, multipliers.csv, solver.csv, summary.json, figures).

With --agents processes every vehicle's agent runs in its own process and negotiates over Zenoh; --network
sets link faults, timeouts and the message encoding, --router joins a Zenoh router instead of the default
peer mesh on this machine. With --live the run is shown in Foxglove while it runs (paced to real time or
--live-speed).

Exit status: 0 when the run finished, 1 when an agent process failed (the results are still written), 2 for
bad input (a router that does not answer included), 130 / 143 when interrupted (the samples done so far are
written), 74 when the results cannot be written.

A morphology scenario (with 'modules:') is run with 'murkit simulate' instead."""
"""What ``murkit dock --help`` says."""


def register(sub: Any) -> None:
    """Add the ``dock`` subcommand."""
    parser = sub.add_parser(
        "dock",
        help="run a rendezvous-and-docking scenario (distributed MPC)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
        "--configuration",
        metavar="NAME",
        default=None,
        help="the controller's solver configuration by name: real-time (the default), ipopt (the former "
        "default) or source-faithful (the source's CasADi Opti with IPOPT defaults, for reproduction); "
        "applied before --set, which can change any of its keys",
    )
    parser.add_argument(
        "--centralised", action="store_true", help="use the centralised MPC baseline instead of the DMPC"
    )
    parser.add_argument(
        "--agents",
        choices=("inprocess", "processes"),
        default="inprocess",
        help="run the vehicles' agents in this process (default) or each in its own OS process over Zenoh",
    )
    parser.add_argument(
        "--network",
        metavar="NETWORK.yaml",
        default=None,
        help="with --agents processes: link faults (latency, jitter, loss, reordering, bandwidth), timeouts "
        "and message encoding",
    )
    parser.add_argument(
        "--router",
        metavar="ENDPOINT",
        default=None,
        help="with --agents processes: Zenoh router to join, e.g. tcp/192.168.1.10:7447 (default: a peer "
        "mesh on 127.0.0.1)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_mcap_arguments(parser)
    add_live_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load, run and write; bad input raises :class:`murkit.errors.MurkitInputError` (exit status 2)."""
    from murkit.cli.file_kind import load_docking
    from murkit.errors import MurkitInputError
    from murkit.results import RunFolder

    overrides = list(args.overrides)
    if args.configuration is not None:
        from murkit.scenario.docking import CONFIGURATIONS

        if args.configuration not in CONFIGURATIONS:
            raise MurkitInputError(
                f"unknown configuration {args.configuration!r}; choose one of {', '.join(CONFIGURATIONS)}",
                key="--configuration",
            )
        overrides = [*CONFIGURATIONS[args.configuration], *overrides]
    if args.samples is not None:
        if args.samples < 1:
            raise MurkitInputError("--samples must be at least 1", key="--samples")
        overrides.append(f"simulation.samples={args.samples}")
    processes = args.agents == "processes"
    if args.router is not None and not processes:
        raise MurkitInputError("--router needs --agents processes", key="--router")
    if args.network is not None and args.centralised:
        raise MurkitInputError(
            "--centralised runs one controller with no links; it takes no --network file", key="--network"
        )
    if processes and args.centralised:
        raise MurkitInputError(
            "--centralised runs one controller; it cannot use --agents processes", key="--agents"
        )
    args.mcap_options = mcap_options(args)
    args.live_options = live_options(args)
    from murkit.interrupt import phase, polled_interrupts, signal_handlers

    with signal_handlers(), polled_interrupts(), phase("load"):  # a signal: nothing written, exit 128 + N
        scenario = load_docking(args.scenario, overrides)
    if processes and scenario.target:
        raise MurkitInputError(
            "a target morphology runs with --agents inprocess (the default): the agents over Zenoh exchange one "
            "consensus pose per vehicle and do not weld captured pairs",
            key="--agents",
        )
    network = None
    if (
        args.network is not None and not processes
    ):  # the link model in this process (murkit.docking.link_transport)
        from murkit.docking.agents.network import load_network

        network = load_network(args.network, scenario)
    if processes:
        from murkit.docking.agents.network import default_network, load_network
        from murkit.docking.agents.zenoh_transport import check_endpoint

        if args.router is not None and not check_endpoint(args.router):
            raise MurkitInputError(
                f"{args.router!r} is not a Zenoh endpoint (expected e.g. tcp/192.168.1.10:7447)",
                key="--router",
            )
        network = load_network(args.network, scenario) if args.network else default_network(scenario)
        _refuse_link_options(network)
    out_path = Path(args.out) if args.out else Path("results") / f"{scenario.name}-dock"
    inputs = [p for p in (args.scenario, args.network) if p is not None]
    args.live_server = start_live(args.live_options, "dock", scenario.vehicle_names())
    with (
        closing_live(args.live_server),
        RunFolder.create(out_path, command="dock", force=args.force, inputs=inputs) as folder,
    ):
        folder.write_running(scenario.name)
        if processes:
            assert network is not None
            code = _run_processes(scenario, network, args, folder)
        else:
            with signal_handlers():
                code = _run_inprocess(scenario, args, folder, network)
        folder.finish(None, code)
        return code


def _write_interrupted_before_start(folder: Any) -> None:
    folder.write_status("interrupted", t_reached=0.0)
    sys.stderr.write("murkit dock: interrupted before the first sample; no samples to write\n")


def _refuse_link_options(network: Any) -> None:
    """The agents over Zenoh use ``message.precision`` and ``fields`` only: refuse the in-process link keys."""
    from dataclasses import fields

    from murkit.docking.message_policy import MessageOptions
    from murkit.errors import MurkitInputError

    default = MessageOptions()
    changed = [
        f.name for f in fields(MessageOptions) if getattr(network.message, f.name) != getattr(default, f.name)
    ]
    if changed:
        raise MurkitInputError(
            f"message keys {', '.join(changed)} (compact encoding, event-triggered sending, stale-data rules) are "
            "carried out by the in-process link model only: run without --agents processes",
            file=network.source,
            key="message",
        )


def _run_inprocess(scenario: Any, args: argparse.Namespace, folder: Any, network: Any = None) -> int:
    """Agents in this process: each sample runs whole (a signal is acted on between samples).

    With a network file the agents' messages go through its link model (latency, loss, bandwidth, the message
    encoding and sending rules: :class:`murkit.docking.link_transport.LinkTransport`).
    """
    from murkit.docking.results import DockingStream, write_docking_results
    from murkit.docking.run import DockingRun
    from murkit.interrupt import deferred_interrupts, exit_status, phase, polled_interrupts

    out = folder.path
    run: DockingRun | None = None
    stopped: BaseException | None = None
    stream = DockingStream(out, scenario)
    try:
        with polled_interrupts(), phase("build"):  # CasADi's callbacks could swallow a raising handler
            controller: Any = None
            if args.centralised:
                from murkit.docking.centralised import CentralisedDockingController

                controller = CentralisedDockingController(scenario)
            elif network is not None:
                from murkit.docking.link_transport import LinkTransport
                from murkit.docking.transport import DistributedDockingController

                controller = DistributedDockingController(scenario, LinkTransport(scenario, network))
            run = DockingRun(scenario, controller=controller)
        feed = _feed(args, scenario)
        sys.stdout.write(
            f"{scenario.name}: running {scenario.samples} samples of {scenario.controller.dt:g} s "
            f"({run.controller.label} MPC, {len(scenario.vehicles)} vehicles)\n"
        )
        sys.stdout.flush()
        with (
            phase("stepping"),
            progress(scenario.samples, desc=f"dock {scenario.name}", unit="sample") as bar,
        ):
            while not run.done:
                with deferred_interrupts():
                    sample = run.step()
                    stream.append(run, sample)
                bar.update(1)
                if feed is not None:  # outside the deferred block: Ctrl-C stops the pacing at once
                    feed.update(run, sample)
    except KeyboardInterrupt as err:
        stopped = err
    finally:
        stream.close()
    if run is None or run.index == 0:
        assert stopped is not None
        _write_interrupted_before_start(folder)
        return exit_status(stopped)
    with deferred_interrupts(), phase("results"):  # a second signal does not cut the result files
        result = run.result()
        write_docking_results(
            result, out, figures=False, status="completed" if stopped is None else "interrupted"
        )
    code = 0 if stopped is None else exit_status(stopped)
    if stopped is None:
        code = _figures(result, args, out)
    status = f"docked at t = {result.docking_time:.2f} s" if result.docking_time is not None else "not docked"
    for pair in sorted(scenario.target, key=lambda p: result.docked_at.get(p.between, math.inf)):
        t_cap = result.docked_at.get(pair.between)
        sys.stdout.write(
            f"  {pair.label}: " + (f"captured at t = {t_cap:.2f} s\n" if t_cap is not None else "open\n")
        )
    sys.stdout.write(
        f"{scenario.name}: {status}; {result.t.size - 1} samples; "
        f"bit rate {result.bit_rate() / 1e6:.2f} Mbit/s; "
        f"results in {out}\n"
    )
    if stopped is not None:
        sys.stderr.write(
            f"murkit dock: interrupted at t = {result.t[-1]:.6g} s; the samples up to there are in {out}\n"
        )
    return code


def _figures(result: Any, args: argparse.Namespace, out: Path) -> int:
    """Figures and MCAP of a completed run; returns the exit status.

    A signal here leaves the run "completed" with ``"figures": "interrupted"`` in the summary and returns
    128 + N, as ``murkit simulate`` does.
    """
    import json

    from murkit.interrupt import deferred_interrupts, exit_status, phase
    from murkit.results import write_json

    figures, code, note = "skipped", 0, None
    try:
        with phase("figures"):
            if not args.no_figures:
                from murkit.docking.results import write_docking_figures

                write_docking_figures(result, out)
                figures = "written"
            _maybe_mcap(args, out)
    except KeyboardInterrupt as err:
        figures, code = "interrupted", exit_status(err)
        note = f"figures interrupted by {signal.Signals(code - 128).name}; the results are complete"
        sys.stderr.write(f"murkit dock: {note}\n")
    with deferred_interrupts():
        path = out / "summary.json"
        doc = json.loads(path.read_text(encoding="utf-8"))
        doc["figures"] = figures
        if note:
            doc["figures_message"] = note
        write_json(path, doc)
    return code


def _feed(args: argparse.Namespace, scenario: Any) -> Any:
    """The live view's feed of the run (None without ``--live``)."""
    if getattr(args, "live_server", None) is None:
        return None
    from murkit.report.live import DockingFeed

    return DockingFeed(args.live_server, scenario)


def _maybe_mcap(args: argparse.Namespace, out: Path) -> None:
    if getattr(args, "mcap", False):
        from murkit.cli.common import write_mcap_file

        write_mcap_file(out, out / "run.mcap", args.mcap_options)


def _startup_status(err: BaseException, router: str | None) -> int:
    """Exit status of agents that did not start: 2 when the router the user named does not answer, else 1.

    The coordinator raises its start-up error from the transport's (``raise ... from None`` keeps it as the
    context): with ``--router`` given, that is the address the user wrote, i.e. bad input.
    """
    from murkit.docking.agents.zenoh_transport import TransportError

    return 2 if router is not None and isinstance(err.__context__, TransportError) else 1


def _print_ready(scenario: Any, controller: Any, ping_bytes: int) -> None:
    """One line on stderr: the agent processes and the measured Zenoh round trip."""
    rtt = controller.round_trip_summary()
    pids = ", ".join(f"{n} pid {controller.pid(n)}" for n in scenario.vehicle_names())
    med = max((r["median_s"] for r in rtt.values()), default=float("nan"))
    sys.stderr.write(
        f"murkit dock: {len(scenario.vehicles)} agent processes ready ({pids}); Zenoh round trip "
        f"{med * 1e3:.2f} ms (median, {ping_bytes} bytes)\n"
    )
    sys.stderr.flush()


def _step_agents(scenario: Any, run: Any, controller: Any, out: Path, args: argparse.Namespace) -> bool:
    """Run the samples with the agents, streaming each one's rows; returns whether the run was interrupted."""
    from murkit.docking.results import DockingStream

    stream = DockingStream(out, scenario)
    feed = _feed(args, scenario)
    try:
        with progress(scenario.samples, desc=f"dock {scenario.name}", unit="sample") as bar:
            while not run.done and not controller.interrupted:
                sample = run.step()
                stream.append(run, sample)
                bar.update(1)
                if feed is not None:
                    feed.update(run, sample)
        return bool(controller.interrupted)
    except KeyboardInterrupt:
        return True
    finally:
        stream.close()


def _run_processes(scenario: Any, network: Any, args: argparse.Namespace, folder: Any) -> int:
    """``--agents processes``: agents as OS processes over Zenoh, stopped cleanly whatever happens."""
    from murkit.docking.agents.coordinator import PING_BYTES, AgentStartupError, ProcessDockingController
    from murkit.docking.agents.processes import install_shutdown_signals, restore_signals
    from murkit.docking.agents.results import write_distributed_results
    from murkit.docking.results import write_docking_results
    from murkit.docking.run import DockingRun

    out = folder.path
    controller: ProcessDockingController | None = None
    received: list[int] = []

    def interrupted_status() -> int:
        return 128 + (received[0] if received else 2)  # 130 when the stop came as a KeyboardInterrupt

    def on_signal(signum: int, frame: Any) -> None:
        # during the run: let the controller abandon the sample in progress, so the records stay whole
        received.append(signum)
        if controller is None:
            raise KeyboardInterrupt
        controller.interrupt()

    previous = install_shutdown_signals(on_signal, interrupt=True)
    interrupted = False
    try:
        try:
            controller = ProcessDockingController(
                scenario, network, router=args.router, log_dir=out / "agents"
            )
        except AgentStartupError as err:
            folder.write_status("failed", message=str(err))
            sys.stderr.write(f"murkit dock: error: {err}\n")
            return _startup_status(err, args.router)
        _print_ready(scenario, controller, PING_BYTES)
        run = DockingRun(scenario, controller=controller)
        interrupted = _step_agents(scenario, run, controller, out, args)
        if run.index == 0:
            _write_interrupted_before_start(folder)
            return interrupted_status()
        result = run.result()
        write_docking_results(
            result,
            out,
            figures=not args.no_figures and not interrupted,
            status="interrupted" if interrupted else "completed",
        )
        section = write_distributed_results(result, controller, out, interrupted=interrupted)
        _maybe_mcap(args, out)
    finally:
        if controller is not None:
            controller.close()
        restore_signals(previous)

    from murkit.docking.agents.results import outcome

    rates = section["bit_rate_per_link"]
    rate_text = ", ".join(f"{k} {v / 1e6:.2f} Mbit/s" for k, v in rates.items())
    sys.stdout.write(
        f"{scenario.name}: {outcome(result, controller, interrupted=interrupted)}; {result.t.size - 1} samples; "
        f"agents as processes over Zenoh; bit rate per link {rate_text}; results in {out}\n"
    )
    if interrupted:
        sys.stderr.write(f"murkit dock: interrupted; agents stopped; partial results in {out}\n")
        return interrupted_status()
    if controller.failures:
        for f in controller.failures:
            sys.stderr.write(
                f"murkit dock: agent {f['agent']} (pid {f['pid']}) {f['kind']} at sample {f['sample']}: "
                f"{f['reason']}; log {f['log']}\n"
            )
        return 1
    return 0
