"""The ``murkit`` command line: a thin layer over the API (spec 00, "Command line").

Each command lives in its own module of this package and exposes ``register(subparsers)``, which only declares
arguments: the numerical stack (NumPy, CasADi, matplotlib, Dask, Zenoh, :mod:`murkit.sim`) is imported by the
function that runs the command, so ``murkit --version`` and ``murkit --help`` start fast. The global options
(``--debug``, ``--version``) are accepted before or after the subcommand. Bad input
(:class:`murkit.errors.MurkitInputError`) exits with status 2 and a one-paragraph message; results that cannot
be written (a full disk, a read-only file system, a parent that is a file) exit with status 74
(:data:`murkit.results.WRITE_FAILURE_STATUS`) and a paragraph naming the path and the cause; ``--debug`` shows
the traceback. Messages are printed as plain text: control characters read from a user's file are shown
escaped, never sent to the terminal, and NumPy scalars as plain numbers.
"""

from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from murkit import __version__

COMMANDS: tuple[str, ...] = (
    "demo",
    "simulate",
    "dock",
    "identify",
    "compare",
    "sweep",
    "report",
    "presets",
    "export",
)
"""Subcommands, each implemented in ``murkit.cli.<name>``."""

DESCRIPTION = (
    "Toolkit for modular underwater robots: simulate morphologies of docked vehicles, run docking under "
    "distributed MPC, identify drag and thruster maps from tank data, compare runs, sweep uncertainties, "
    "and export reports, MCAP recordings and URDF/SDF models. 'murkit COMMAND --help' describes a command."
)
"""What ``murkit --help`` says first."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"murkit: error: {message}\n")
        raise SystemExit(2)


def add_global_options(parser: argparse.ArgumentParser, *, top: bool) -> None:
    """Add ``--version`` and ``--debug`` to the top-level parser or to a (sub)command's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    top : bool
        The top-level parser: ``--debug`` defaults to False there. A subcommand's ``--debug`` leaves the
        attribute unset unless given, so ``murkit --debug simulate x.yaml`` keeps it set.
    """
    parser.add_argument("--version", action="version", version=f"murkit {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        default=False if top else argparse.SUPPRESS,
        help="show tracebacks for errors",
    )


class _SubParser(_Parser):
    """A subcommand's parser (and a kind's below it): the global options are accepted there too."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        add_global_options(self, top=False)


_NUMPY_SCALAR = re.compile(r"\bnp\.(?:float|int|uint|bool_?)\d*\(([^()]*)\)")
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def plain_message(text: str) -> str:
    """A message as it may reach the terminal: NumPy scalar reprs as plain numbers, control bytes escaped.

    Parameters
    ----------
    text : the message (it may quote a cell of a user's file)
    """
    text = _NUMPY_SCALAR.sub(r"\1", text)
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


def _error(command: str, message: str) -> None:
    sys.stderr.write(f"murkit {command}: error: {plain_message(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every subcommand."""
    parser = _Parser(prog="murkit", description=DESCRIPTION)
    add_global_options(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_SubParser)
    for name in COMMANDS:
        module = importlib.import_module(f"murkit.cli.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``murkit`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    from murkit.errors import MurkitInputError
    from murkit.results import WRITE_FAILURE_STATUS, ResultWriteError

    try:
        status: int = args.func(args)
    except MurkitInputError as err:
        if args.debug:
            traceback.print_exc()
        _error(args.command, str(err))
        return 2
    except ResultWriteError as err:
        if args.debug:
            traceback.print_exc()
        _error(args.command, err.message)
        return WRITE_FAILURE_STATUS
    except KeyboardInterrupt as err:  # outside the commands' own handling (loading, building, cluster start)
        from murkit.interrupt import exit_status

        code = exit_status(err)
        sys.stderr.write(f"murkit {args.command}: interrupted ({signal.Signals(code - 128).name})\n")
        return code
    except BrokenPipeError:
        # the reader of our output went away (e.g. `| head`): not an error of the run
        sys.stderr.close()
        return 0
    except OSError as err:  # a write outside a result folder's own handling (e.g. a figure after the run)
        if args.debug:
            traceback.print_exc()
        from murkit.results import write_error

        _error(args.command, write_error(err, Path("."), doing="read or write a file").message)
        return WRITE_FAILURE_STATUS
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
