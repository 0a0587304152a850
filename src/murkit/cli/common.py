"""Pieces shared by the CLI commands: output-folder options and progress bars."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from tqdm import tqdm


def add_out_arguments(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """Add ``--out DIR`` and ``--force`` to a subcommand."""
    parser.add_argument("--out", default=default, help="result folder (refused if it exists, unless --force)")
    parser.add_argument("--force", action="store_true", help="replace an existing murkit result folder")


def progress(total: float, desc: str, unit: str = "s") -> Any:
    """A tqdm progress bar on a terminal; disabled (quiet) when stderr is not a terminal."""
    return tqdm(total=total, desc=desc, unit=unit, disable=not sys.stderr.isatty(), leave=False)
