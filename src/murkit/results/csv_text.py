"""CSV text of numeric blocks formatted in C (decision 020): the writer of a run's result rows.

Python's float formatter (:func:`murkit.results.format_rows`, ``%.10g``) costs about 0.3 us a value, which is
two thirds of the stepping of a compiled run that records a row every step. :func:`format_block` hands the
block to polars' CSV writer instead (Rust, the GIL released while it formats), which writes each number as
the shortest decimal that reads back as the same double (full round-trip precision, e.g. ``0.005``,
``1.0``, ``-3.2373814009029056e-05`` spelled positionally or with an exponent as polars chooses) and a
non-finite value as an empty cell, as the ``%.10g`` files do. Every reader of murkit parses both spellings
(:func:`murkit.results.iter_csv_blocks`).

:func:`write_table` is the atomic writer of such a table, so an in-memory run's files and the streamed ones
(:class:`murkit.sim.recorder.StreamWriter`) are byte for byte the same.
"""

from __future__ import annotations

import io
import os
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from murkit.results.files import atomic_write_bytes

POLARS_INTERRUPT_RETRIES: int = 3
"""Times a writer thread formats a block again after polars raised KeyboardInterrupt for a SIGINT
(:func:`format_block`): one per signal received while it formats."""


def _polars() -> Any:
    """The polars module, imported on first use (``murkit --version`` and short commands never pay it)."""
    import polars

    return polars


def prepare_writer() -> None:
    """Import the formatter's library now (about 0.2 s), not in the middle of the first block a run writes.

    A streamed run opens its CSV files while the model is built (:class:`murkit.sim.recorder.StreamWriter`), as
    the Parquet writer imports pyarrow there, so the import is start-up and not the first block's stepping time.
    """
    _polars()


def format_block(rows: np.ndarray) -> bytes:
    """CSV lines of a numeric block: shortest round-trip decimals, non-finite values as empty cells.

    Parameters
    ----------
    rows : (k, columns) array
        Values (any unit; written as they are).

    Returns
    -------
    bytes
        ``k`` lines, comma-separated, each ending with a newline (no header); a row of one empty cell is an empty
        line, as :func:`murkit.results.format_rows` writes it.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    m, k = int(rows.shape[0]), int(rows.shape[1])
    if m == 0 or k == 0:
        return b"\n" * m
    if not np.isfinite(rows).all():
        infinite = np.isinf(rows)
        if infinite.any():  # +-inf are written as empty cells too: as NaN, which the frame makes null
            rows = np.where(infinite, np.nan, rows)
    pl = _polars()
    # NaN -> null while the columns are built (one pass; fill_nan afterwards copies every column again)
    frame = pl.DataFrame(rows, schema=[f"c{j}" for j in range(k)], orient="row", nan_to_null=True)
    for attempt in range(POLARS_INTERRUPT_RETRIES + 1):
        buffer = io.BytesIO()  # polars writes bytes: no str to encode (a copy of every byte) afterwards
        try:
            frame.write_csv(buffer, include_header=False, line_terminator="\n", null_value="")
            break
        except KeyboardInterrupt:
            # polars' own SIGINT hook makes a call in progress raise KeyboardInterrupt in whatever thread runs
            # it; on the main thread that is the user's Ctrl-C, on a writer thread a copy of the signal that
            # murkit's handler already raises in the main thread: the block is formatted again, not lost
            if threading.current_thread() is threading.main_thread() or attempt == POLARS_INTERRUPT_RETRIES:
                raise
    return buffer.getvalue()


def write_table(path: str | os.PathLike[str], columns: Sequence[str], rows: np.ndarray) -> None:
    """Write a numeric table with a header row atomically, its rows by :func:`format_block`.

    Parameters
    ----------
    path : path-like
        The file (replaced atomically).
    columns : sequence of str
        Header.
    rows : (k, len(columns)) array
        Values.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.size and rows.shape[1] != len(columns):
        raise ValueError(f"{len(columns)} columns but rows have {rows.shape[1]} entries")
    body = format_block(rows) if rows.size else b""
    atomic_write_bytes(path, (",".join(columns) + "\n").encode() + body)


def parse_block(text: str, width: int) -> np.ndarray | None:
    """Parse CSV lines of ``width`` numeric cells each with polars' reader; None where it refuses a cell.

    Parameters
    ----------
    text : str
        Complete lines (each ending with a newline), no header, no blank line.
    width : int
        Cells per line.

    Returns
    -------
    (rows, width) array or None
        Empty cells as NaN; None for a cell that is not a number (the caller's fallback reads such a block).
    """
    pl = _polars()
    try:
        frame = pl.read_csv(
            text.encode(),
            has_header=False,
            schema={f"c{j}": pl.Float64 for j in range(width)},
            quote_char=None,
        )
    except (pl.exceptions.PolarsError, ValueError):
        return None
    values: np.ndarray = frame.to_numpy().astype(float, copy=False)
    return values.reshape(-1, width)
