"""Pieces shared by the CLI commands: output-folder, MCAP and live-view options, progress bars.

Nothing numerical is imported here at module level: every command module imports this one while the parser is
built, which happens for ``murkit --version`` too.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

MCAP_FLAVOURS: tuple[str, ...] = ("ros2", "json")
"""Choices of ``--mcap-flavour`` (the first is the default)."""


def add_out_arguments(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """Add ``--out DIR`` and ``--force`` to a subcommand."""
    parser.add_argument("--out", default=default, help="result folder (refused if it exists, unless --force)")
    parser.add_argument("--force", action="store_true", help="replace an existing murkit result folder")


def add_mcap_arguments(parser: argparse.ArgumentParser, where: str = "run.mcap") -> None:
    """Add ``--mcap``, ``--mcap-flavour`` and ``--start-time`` to a subcommand.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    where : str
        The file ``--mcap`` writes, as the help names it.
    """
    parser.add_argument("--mcap", action="store_true", help=f"also write {where} (ROS 2 bag tools, Foxglove)")
    parser.add_argument(
        "--mcap-flavour",
        choices=MCAP_FLAVOURS,
        default=None,
        help="with --mcap: ros2 (ROS 2 message schemas, readable by ros2 bag; the default) or json "
        "(murkit's JSON schemas)",
    )
    parser.add_argument(
        "--start-time",
        metavar="TIME",
        default=None,
        help="with --mcap or --live: wall-clock time of t = 0, as ISO 8601 (2025-06-01T10:00:00Z; UTC when "
        "no zone is given) or Unix seconds (default: when the run started)",
    )


def mcap_options(args: argparse.Namespace) -> dict[str, Any]:
    """Check the MCAP options before any work and return the keywords of ``write_mcap``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``mcap``, ``mcap_flavour`` and ``start_time`` (see :func:`add_mcap_arguments`).

    Returns
    -------
    dict
        ``flavour`` and ``start_time`` (Unix seconds, or None for the run's own start).

    Raises
    ------
    MurkitInputError
        An MCAP option without ``--mcap``, or a start time that is neither form.
    """
    from murkit.errors import MurkitInputError

    if args.mcap_flavour is not None and not args.mcap:
        raise MurkitInputError(
            "--mcap-flavour sets how run.mcap is written: give --mcap too", key="--mcap-flavour"
        )
    if args.start_time is not None and not (args.mcap or getattr(args, "live", False)):
        raise MurkitInputError(
            "--start-time sets the clock of run.mcap and of the live view: give --mcap or --live too",
            key="--start-time",
        )
    start = None
    if args.start_time is not None:
        from murkit.report.mcap_export import parse_start_time

        try:
            start = parse_start_time(args.start_time)
        except MurkitInputError as err:
            raise MurkitInputError(err.message, key="--start-time") from None
    return {"flavour": args.mcap_flavour or MCAP_FLAVOURS[0], "start_time": start}


def write_mcap_file(folder: str | Path, path: str | Path | None, options: dict[str, Any]) -> Path:
    """Write a result folder's MCAP file with the options of :func:`mcap_options`.

    Parameters
    ----------
    folder : str or Path
        The result folder.
    path : str or Path or None
        The MCAP file (None: ``folder/run.mcap``).
    options : dict
        From :func:`mcap_options`.

    Returns
    -------
    Path
        The file written.
    """
    from murkit.report.mcap_export import write_mcap

    return write_mcap(folder, path, flavour=options["flavour"], start_time=options["start_time"])


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--live``, ``--live-speed``, ``--live-port`` and ``--live-host`` to a subcommand."""
    parser.add_argument(
        "--live",
        action="store_true",
        help="show the run in Foxglove while it runs (WebSocket server, paced to real time; needs "
        "pip install 'murkit[live]')",
    )
    parser.add_argument(
        "--live-speed",
        type=float,
        metavar="X",
        default=None,
        help="with --live: simulated seconds per wall second (default 1, real time)",
    )
    parser.add_argument(
        "--live-port",
        type=int,
        metavar="PORT",
        default=None,
        help="with --live: TCP port (default 8765; 0 picks one)",
    )
    parser.add_argument(
        "--live-host",
        metavar="ADDRESS",
        default=None,
        help="with --live: address to listen on (default 127.0.0.1, this machine only; the stream has no "
        "password: anyone who reaches another address can watch)",
    )


def live_options(args: argparse.Namespace) -> Any:
    """Check the live-view options before any work; returns a ``LiveOptions``, or None without ``--live``.

    Parameters
    ----------
    args : argparse.Namespace
        With the options of :func:`add_live_arguments`, and ``mcap_options`` (its ``start_time`` is the clock
        of the live stamps too).

    Raises
    ------
    MurkitInputError
        A live option without ``--live``, or a value out of range.
    """
    from murkit.errors import MurkitInputError

    given = {"--live-speed": args.live_speed, "--live-port": args.live_port, "--live-host": args.live_host}
    if not args.live:
        for option, value in given.items():
            if value is not None:
                raise MurkitInputError(
                    f"{option} sets how the run is shown live: give --live too", key=option
                )
        return None
    from murkit.report.live import DEFAULT_HOST, DEFAULT_PORT, LiveOptions
    from murkit.report.mcap_export import seconds_to_ns

    start = getattr(args, "mcap_options", {}).get("start_time")
    return LiveOptions(
        host=args.live_host if args.live_host is not None else DEFAULT_HOST,
        port=args.live_port if args.live_port is not None else DEFAULT_PORT,
        speed=args.live_speed if args.live_speed is not None else 1.0,
        start_ns=None if start is None else seconds_to_ns(start),
    )


def start_live(options: Any, command: str, names: Any = ()) -> Any:
    """Start the live server of ``options`` (:func:`live_options`; None: no server) and say where it is.

    Parameters
    ----------
    options : LiveOptions or None
    command : str
        The command, for the message (``murkit <command>: live on ws://...``).
    names : sequence of str
        The modules the run will show (their channels are advertised from the first connection).

    Returns
    -------
    LiveServer or None
    """
    if options is None:
        return None
    from murkit.report.live import LiveServer

    live = LiveServer(options)
    url = live.start(names)
    print(f"murkit {command}: live on {url} (Foxglove: Open connection, Foxglove WebSocket)", flush=True)
    if not options.loopback:
        sys.stderr.write(
            f"murkit {command}: the live stream on {options.host} is open to anyone who can reach it "
            "(no password, no encryption); it is read-only\n"
        )
    return live


def closing_live(live: Any) -> Any:
    """A context that stops the live server ``live`` (None: nothing to stop) when the run ends."""
    import contextlib

    return contextlib.closing(live) if live is not None else contextlib.nullcontext()


def live_progress(live: Any, sim: Any, bar: Any, t_offset: float = 0.0) -> Any:
    """What a simulation shown live reports its progress to: ``bar`` itself without a server.

    Parameters
    ----------
    live : LiveServer or None
    sim : Simulation
        Built with ``observer=live.observer(...)``; its morphology's boxes and welds become the scene.
    bar : object with ``update(seconds)`` or None
    t_offset : float
        Added to the simulator's times, s.
    """
    if live is None:
        return bar
    from murkit.report.live import SimulationFeed, morphology_scene

    live.show(morphology_scene(sim.system.morphology))
    return SimulationFeed(live, sim, bar, t_offset)


def progress(total: float, desc: str, unit: str = "s") -> Any:
    """A tqdm progress bar on a terminal; disabled (quiet) when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not sys.stderr.isatty(), leave=False)
