"""Result folders (spec 00, "Result folder"): their life and their files.

:mod:`murkit.results.folder` holds the life of a folder, :mod:`murkit.results.files` the files.

Every command that writes results makes a :class:`RunFolder`: a folder marked as murkit's, locked for the life
of the run, with its status in ``summary.json``; its files are written atomically or streamed in whole rows.
"""

from __future__ import annotations

from murkit.results.csv_text import format_block, write_table
from murkit.results.files import (
    CSV_BLOCK_ROWS,
    MODULE_FIELDS,
    RowStream,
    align_rows,
    atomic_write_bytes,
    atomic_write_text,
    format_rows,
    iter_csv_blocks,
    module_columns,
    printable,
    read_csv,
    trim_partial_line,
    write_csv,
    write_json,
)
from murkit.results.folder import (
    LOCK_NAME,
    MARKER_NAME,
    WRITE_FAILURE_STATUS,
    ResultWriteError,
    RunFolder,
    check_out_dir,
    prepare_out_dir,
    read_marker,
    write_error,
)

__all__ = [
    "CSV_BLOCK_ROWS",
    "LOCK_NAME",
    "MARKER_NAME",
    "MODULE_FIELDS",
    "WRITE_FAILURE_STATUS",
    "ResultWriteError",
    "RowStream",
    "RunFolder",
    "align_rows",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_out_dir",
    "format_block",
    "format_rows",
    "iter_csv_blocks",
    "module_columns",
    "prepare_out_dir",
    "printable",
    "read_csv",
    "read_marker",
    "trim_partial_line",
    "write_csv",
    "write_error",
    "write_json",
    "write_table",
]
