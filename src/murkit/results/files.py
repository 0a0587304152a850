"""The files of a result folder (spec 00, "Result folder"): atomic writes, CSV and JSON files.

Every writer writes to a temporary file in the same folder and renames it into place, so an interrupted run
never leaves a half-written file behind. Files streamed while a run goes on (``trajectory.csv`` of a long
simulation) are appended whole lines at a time instead; :func:`read_csv` drops a partial last line, which only
a process killed in the middle of a write (``kill -9``) can leave, and :func:`trim_partial_line` removes it.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import os
import tempfile
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

MODULE_FIELDS: tuple[str, ...] = (
    "x", "y", "z", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r",
)  # fmt: skip
"""Per-module trajectory columns, in file order (SI units, rad)."""


def printable(text: str) -> str:
    r"""Text safe to show on a terminal: control characters (and other non-printable ones) escaped.

    A cell or column name read from a file may hold raw control bytes (an escape sequence that moves the
    cursor or retitles the terminal); messages show them as ``\x1b``, ``\n``, ... instead.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        ``text`` with every non-printable character replaced by its Python escape (printable text unchanged).
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write bytes to ``path`` via a temporary file and a rename (atomic on POSIX)."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """Write a JSON document atomically (NumPy types converted; NaN/Inf written as null)."""
    atomic_write_text(path, json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def module_columns(name: str) -> list[str]:
    """Trajectory column names of one module, ``<name>.<field>``."""
    return [f"{name}.{f}" for f in MODULE_FIELDS]


def write_csv(path: str | os.PathLike[str], columns: Sequence[str], rows: np.ndarray) -> None:
    """Write a numeric table with a header row atomically (``%.10g``; NaN as empty)."""
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.size and rows.shape[1] != len(columns):
        raise ValueError(f"{len(columns)} columns but rows have {rows.shape[1]} entries")
    atomic_write_text(path, ",".join(columns) + "\n" + format_rows(rows))


FORMAT_BLOCK_ROWS: int = 4096
"""Rows formatted by one ``%`` operation in :func:`format_rows` (bounds the temporary format string)."""


def format_rows(rows: np.ndarray) -> str:
    """CSV lines of a numeric block as :func:`write_csv` writes them (``%.10g``, NaN and inf as empty).

    Each line ends in a newline. The block is formatted by one C-level ``%`` operation per
    :data:`FORMAT_BLOCK_ROWS` rows (a line template repeated for every row) instead of one Python
    formatting call per value; non-finite values are then blanked, which is exact because a finite number
    formatted with ``%g`` never contains ``nan`` or ``inf``. A column with no finite value in the block (the
    PWM and thrust columns of a module driven by a wrench) is an empty cell in the template itself, not
    formatted and blanked: the same text at about half the cost for such tables.

    Parameters
    ----------
    rows : (k, columns) array
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    m, k = int(rows.shape[0]), int(rows.shape[1])
    if m == 0 or k == 0:
        return "\n" * m
    finite = np.isfinite(rows)
    live = finite.any(axis=0)
    line = ",".join(["%.10g" if c else "" for c in live.tolist()]) + "\n"
    values = rows if live.all() else rows[:, live]
    parts = []
    for start in range(0, m, FORMAT_BLOCK_ROWS):
        block = values[start : start + FORMAT_BLOCK_ROWS]
        parts.append((line * block.shape[0]) % tuple(block.ravel().tolist()))
    text = "".join(parts)
    if not finite[:, live].all():
        text = text.replace("-inf", "").replace("inf", "").replace("nan", "")
    return text


class RowStream:
    """A CSV file of a running command, appended whole rows at a time (so ``kill -9`` keeps the rows done).

    Each :meth:`append` is one unbuffered ``write`` of complete lines (repeated until every byte is out), so
    the file ends with a complete row except after a kill in the middle of a write (:func:`read_csv` drops
    such a row). The final, atomic :func:`write_csv` of the same file replaces it.

    Parameters
    ----------
    path : the file (must not exist)
    columns : header
    """

    def __init__(self, path: str | os.PathLike[str], columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.width = len(columns)
        self._fh = open(self.path, "xb", buffering=0)
        self._write(",".join(columns) + "\n")

    def _write(self, text: str) -> None:
        data = memoryview(text.encode())
        while data:
            data = data[self._fh.write(data) or 0 :]

    def append(self, rows: np.ndarray) -> None:
        """Append rows (each of ``len(columns)`` values)."""
        rows = np.atleast_2d(np.asarray(rows, dtype=float))
        if rows.size and rows.shape[1] != self.width:
            raise ValueError(f"{self.width} columns but rows have {rows.shape[1]} entries")
        self._write(format_rows(rows))

    def close(self) -> None:
        """Close the file."""
        self._fh.close()


CSV_BLOCK_ROWS: int = 16384
"""Most rows parsed at a time by :func:`iter_csv_blocks`."""

CSV_BLOCK_VALUES: int = 1 << 20
"""Most values parsed at a time by :func:`iter_csv_blocks` (8 MB of doubles; 3,500 rows of 300 columns)."""


def _parse_lines(lines: list[str]) -> np.ndarray:
    """Parse complete CSV lines of numbers into a (k, columns) array; empty cells become NaN.

    Empty cells are spelled ``nan`` first so that NumPy's C parser (``loadtxt``) reads the block; anything it
    refuses (a word in a cell, a ragged row) is read by ``genfromtxt`` as before, which gives NaN for a cell
    that is not a number.
    """
    text = "\n" + "".join(lines)
    empty_cells = ",," in text or ",\n" in text or "\n," in text
    try:
        if not empty_cells:
            return np.loadtxt(lines, delimiter=",", dtype=float, ndmin=2, comments=None)
        text = text.replace(",,", ",nan,").replace(",,", ",nan,").replace("\n,", "\nnan,")
        text = text.replace(",\n", ",nan\n")
        return np.loadtxt(io.StringIO(text), delimiter=",", dtype=float, ndmin=2, comments=None)
    except ValueError:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*Empty input file", category=UserWarning)
            return np.genfromtxt(lines, delimiter=",", dtype=float, ndmin=2)


def _parse_block(lines: list[str], width: int) -> np.ndarray:
    """Parse complete CSV lines of ``width`` numbers each (blank lines skipped); empty cells become NaN.

    A block whose every row has ``width`` cells (counted by its commas) is parsed by polars' CSV reader
    (C-level, decision 020: about ten times NumPy's ``loadtxt`` after the text replacements it needs); a
    block it refuses (a word in a cell), a ragged block, one with blank lines and one-column tables go to
    :func:`_parse_lines` without their blank lines, which reads them as before.
    """
    text = "".join(lines)
    rows = len(lines)
    if width > 1 and "\n\n" not in text and text[:1] != "\n" and text.count(",") == rows * (width - 1):
        from murkit.results.csv_text import parse_block

        parsed = parse_block(text, width)
        if parsed is not None:
            return parsed
    lines = [line for line in lines if line.strip()]
    return _parse_lines(lines) if lines else np.zeros((0, width))


def iter_csv_blocks(
    path: str | os.PathLike[str], block_rows: int = CSV_BLOCK_ROWS, block_values: int = CSV_BLOCK_VALUES
) -> tuple[list[str], Iterator[np.ndarray]]:
    """The header of a numeric CSV and its complete rows, parsed ``block_rows`` at a time (bounded memory).

    Parameters
    ----------
    path : path-like
        The file (the layout :func:`write_csv` writes), or a Parquet table (``.parquet``; a ``.csv`` path
        whose file is absent reads its ``.parquet`` sibling: :func:`murkit.results.parquet.table_file`).
    block_rows : int
        Most rows per block.
    block_values : int
        Most values per block (rows times columns), so that wide tables are read in shorter blocks.

    Returns
    -------
    header : list of str
        Column names.
    blocks : iterator of (k, columns) arrays
        Consecutive rows, ``k <= block_rows``; empty cells are NaN. A last line without its newline (a row
        cut by ``kill -9``) is dropped, as :func:`read_csv` drops it.
    """
    from murkit.results.parquet import is_parquet, iter_parquet_blocks, table_file

    def rows_per_block(width: int) -> int:
        return max(1, min(int(block_rows), int(block_values) // max(width, 1)))

    path = table_file(path)
    if is_parquet(path):
        return iter_parquet_blocks(path, rows_per_block)
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    block_size = rows_per_block(len(header))

    def blocks() -> Iterator[np.ndarray]:
        with open(path, encoding="utf-8") as fh:
            fh.readline()
            while lines := list(itertools.islice(fh, block_size)):
                if not lines[-1].endswith("\n"):  # only the file's last line can lack it: a cut row
                    lines.pop()
                block = _parse_block(lines, len(header))
                if block.shape[0]:
                    yield block

    return header, blocks()


def read_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header into columns (empty cells become NaN).

    Every row murkit writes ends with a newline, and streamed files are appended whole lines at a time; a last
    line without its newline can only be the part of a row written when the process was killed (``kill -9``,
    power loss) and is dropped: the table read is the complete rows. The rows are parsed in blocks
    (:func:`iter_csv_blocks`), so the memory needed is the table's doubles plus one block.
    """
    header, blocks = iter_csv_blocks(path)
    parts = [b for b in blocks if b.size]
    for b in parts:
        if b.shape[1] != len(header):
            raise ValueError(f"rows have {b.shape[1]} fields but the header has {len(header)}")
    data = np.vstack(parts) if parts else np.zeros((0, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}


def trim_partial_line(path: str | os.PathLike[str]) -> int:
    """Cut a partial last row (no newline at the end) off a streamed CSV in place; returns the bytes removed.

    For repairing the files of a run that was killed while appending (see :func:`read_csv`, which skips such a
    row when reading). A file that ends with a newline is left untouched.
    """
    target = Path(path)
    size = target.stat().st_size
    if size == 0:
        return 0
    with open(target, "rb+") as fh:
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return 0
        pos, block = size, 1 << 16
        while pos > 0:
            start = max(0, pos - block)
            fh.seek(start)
            chunk = fh.read(pos - start)
            k = chunk.rfind(b"\n")
            if k >= 0:
                keep = start + k + 1
                fh.truncate(keep)
                return size - keep
            pos = start
        fh.truncate(0)
        return size


def _line_ends(path: Path) -> list[int]:
    """Byte offsets just past every newline of a file (read in blocks)."""
    ends: list[int] = []
    offset = 0
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            start = 0
            while (k := block.find(b"\n", start)) >= 0:
                ends.append(offset + k + 1)
                start = k + 1
            offset += len(block)
    return ends


def align_rows(paths: Sequence[str | os.PathLike[str]]) -> int:
    """Cut streamed tables to the same number of complete rows (after a write failed part-way).

    A full disk can stop the streamed files of one run at different rows, one of them in the middle of a row.
    Every file is cut (``truncate``, which needs no space) after its header and the first ``k`` complete rows,
    ``k`` being the fewest complete rows of any of them, so the tables end at the same sample again.

    Parameters
    ----------
    paths : the streamed files of one run (missing files are skipped)

    Returns
    -------
    int
        The rows kept in each file.
    """
    files = [Path(p) for p in paths if Path(p).is_file()]
    ends = {p: _line_ends(p) for p in files}
    rows = min((max(len(e) - 1, 0) for e in ends.values()), default=0)
    for path, e in ends.items():
        keep = e[rows] if len(e) > rows else (e[-1] if e else 0)
        if path.stat().st_size != keep:
            os.truncate(path, keep)
    return rows
