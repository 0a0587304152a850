"""The ``murkit`` command line: a thin layer over the API (spec 00, "Command line").

Each command lives in its own module of this package and exposes ``register(subparsers)``. Bad input
(:class:`murkit.errors.MurkitInputError`) exits with status 2 and a one-paragraph message; ``--debug`` shows the
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import traceback
from collections.abc import Sequence

from murkit import __version__
from murkit.errors import MurkitInputError

COMMANDS: tuple[str, ...] = ("demo", "simulate", "dock", "identify", "compare", "sweep", "report", "presets")
"""Subcommands, each implemented in ``murkit.cli.<name>``."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"murkit: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every subcommand."""
    parser = _Parser(prog="murkit", description="Toolkit for modular underwater robots.")
    parser.add_argument("--version", action="version", version=f"murkit {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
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
    try:
        status: int = args.func(args)
    except MurkitInputError as err:
        if args.debug:
            traceback.print_exc()
        sys.stderr.write(f"murkit {args.command}: error: {err}\n")
        return 2
    except KeyboardInterrupt as err:  # outside the commands' own handling (loading, building, cluster start)
        from murkit.interrupt import exit_status

        code = exit_status(err)
        sys.stderr.write(f"murkit {args.command}: interrupted ({signal.Signals(code - 128).name})\n")
        return code
    except BrokenPipeError:
        # the reader of our output went away (e.g. `| head`): not an error of the run
        sys.stderr.close()
        return 0
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
