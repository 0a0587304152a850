"""Result tables as Parquet (decision 020): the optional columnar output of ``murkit simulate``.

``simulation.output_format: parquet`` streams the run's rows as ``trajectory.parquet``, ``residuals.parquet``
and ``constraint_forces.parquet`` (the same columns as the CSV files, float64, NaN where a cell is empty), one
row group per block the writer hands over, so no number is ever turned into text. pyarrow is an optional
dependency (``pip install 'murkit[parquet]'``), imported only here.

A Parquet file is readable once its footer is written (when the run's files are closed): a run killed with
``kill -9`` leaves files that cannot be read, where the CSV keeps every complete row. CSV stays the default.

Every murkit reader reads these files through :func:`murkit.results.iter_csv_blocks`, which takes a
``.parquet`` path, and a ``.csv`` path whose file is absent but whose ``.parquet`` sibling exists
(:func:`table_file`), so a folder of either format is read the same way.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import DataError, ScenarioError

OUTPUT_FORMATS: tuple[str, ...] = ("csv", "parquet")
"""The formats of a run's row files (``simulation.output_format``)."""

PARQUET_SUFFIX = ".parquet"


def _pyarrow(purpose: str, *, file: str | None = None, key: str | None = None) -> tuple[Any, Any]:
    """``(pyarrow, pyarrow.parquet)``, or the error that says how to install them."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        message = f"{purpose} needs pyarrow, an optional dependency: pip install 'murkit[parquet]'"
        if file is not None:
            raise DataError(message, file=file) from None
        raise ScenarioError(message, key=key) from None
    return pyarrow, pyarrow.parquet


def check_output_format(output_format: str) -> None:
    """Refuse an unknown format, and Parquet without pyarrow (``simulation.output_format``).

    Parameters
    ----------
    output_format : str
        One of :data:`OUTPUT_FORMATS`.

    Raises
    ------
    ScenarioError
        Naming the key ``simulation.output_format``.
    """
    if output_format not in OUTPUT_FORMATS:
        raise ScenarioError(
            f"'output_format' must be one of {OUTPUT_FORMATS}, got {output_format!r}",
            key="simulation.output_format",
        )
    if output_format == "parquet":
        _pyarrow("output_format: parquet", key="simulation.output_format")


def table_file(path: str | os.PathLike[str]) -> Path:
    """The file of a result table: ``path`` itself, or for an absent ``X.csv`` its ``X.parquet`` when present.

    Parameters
    ----------
    path : path-like
        The table as readers name it (``folder / "trajectory.csv"``).
    """
    p = Path(path)
    if p.suffix == ".csv" and not p.exists():
        other = p.with_suffix(PARQUET_SUFFIX)
        if other.exists():
            return other
    return p


def is_parquet(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a Parquet table (by its suffix)."""
    return Path(path).suffix == PARQUET_SUFFIX


class ParquetRows:
    """A Parquet table written a block of rows (one row group) at a time; readable once closed.

    Parameters
    ----------
    path : Path
        The file (must not exist).
    columns : sequence of str
        Column names (all float64).
    """

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        pa, pq = _pyarrow("output_format: parquet", key="simulation.output_format")
        self._pa = pa
        with open(path, "xb"):  # refuse an existing file, as the CSV stream does
            pass
        self.columns = list(columns)
        self._schema = pa.schema([(name, pa.float64()) for name in self.columns])
        # no dictionary pages or statistics: simulated doubles rarely repeat, and both tripled the write time
        self._writer = pq.ParquetWriter(
            str(path), self._schema, compression="snappy", use_dictionary=False, write_statistics=False
        )

    def append(self, rows: np.ndarray) -> None:
        """Write ``rows`` (k, columns) as one row group (non-finite values as NaN)."""
        rows = np.asarray(rows, dtype=float)
        rows = np.where(np.isfinite(rows), rows, np.nan)
        arrays = [self._pa.array(np.ascontiguousarray(rows[:, j])) for j in range(rows.shape[1])]
        self._writer.write_table(self._pa.Table.from_arrays(arrays, schema=self._schema))

    def close(self) -> None:
        """Write the footer and close the file."""
        self._writer.close()


def parquet_rows(path: str | os.PathLike[str]) -> int:
    """Rows of a Parquet table (from its footer)."""
    _, pq = _pyarrow("reading a Parquet table", file=str(path))
    return int(pq.ParquetFile(str(path)).metadata.num_rows)


def iter_parquet_blocks(
    path: str | os.PathLike[str], rows_per_block: Callable[[int], int]
) -> tuple[list[str], Iterator[np.ndarray]]:
    """The header of a Parquet table and its rows as float arrays, ``rows_per_block`` at a time.

    Parameters
    ----------
    path : path-like
        The table.
    rows_per_block : callable
        Most rows per block, given the number of columns.

    Returns
    -------
    header : list of str
    blocks : iterator of (k, columns) float arrays (nulls as NaN)
    """
    _, pq = _pyarrow("reading a Parquet table", file=str(path))
    try:
        handle = pq.ParquetFile(str(path))
    except Exception as err:  # pyarrow's own error types: an unreadable or cut file
        raise ValueError(f"not a readable Parquet file ({err})") from err
    header = [str(name) for name in handle.schema_arrow.names]

    def blocks() -> Iterator[np.ndarray]:
        for batch in handle.iter_batches(batch_size=max(1, int(rows_per_block(len(header))))):
            columns = [
                np.asarray(batch.column(j).to_numpy(zero_copy_only=False), dtype=float)
                for j in range(batch.num_columns)
            ]
            if columns and columns[0].size:
                yield np.column_stack(columns)

    return header, blocks()
