"""Pieces shared by the CLI commands: output-folder and MCAP options, progress bars.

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
        help="with --mcap: wall-clock time of t = 0, as ISO 8601 (2025-06-01T10:00:00Z; UTC when no zone "
        "is given) or Unix seconds (default: when the run started)",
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

    for option, value in (("--mcap-flavour", args.mcap_flavour), ("--start-time", args.start_time)):
        if value is not None and not args.mcap:
            raise MurkitInputError(f"{option} sets how run.mcap is written: give --mcap too", key=option)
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


def progress(total: float, desc: str, unit: str = "s") -> Any:
    """A tqdm progress bar on a terminal; disabled (quiet) when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not sys.stderr.isatty(), leave=False)
