"""``murkit identify``: not built yet (see the open issues); exits with status 2 and says so."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def register(sub: Any) -> None:
    """Add the ``identify`` subcommand."""
    parser = sub.add_parser("identify", help="(not built yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Report that the command is not built yet."""
    sys.stderr.write("murkit identify: this command is not built yet in this version of murkit\n")
    return 2
