"""Reading a long table for display: streamed, reduced to a few thousand rows that keep every peak.

A figure a thousand pixels wide cannot show more than a few thousand points per line, and an hour of a
sixteen-module run is 720,000 rows of 300 columns (1.7 GB of doubles). :func:`read_decimated` reads such a
table in blocks (:func:`murkit.results.iter_csv_blocks`) and keeps ``max_rows`` rows:

- ``t`` and the *exact* columns (poses: positions and quaternions, which must stay consistent for the replay)
  at ``max_rows`` real rows evenly spread over the file, first and last included (:func:`pick_rows`, the
  frames the HTML replay has always shown);
- for every other column, the minimum and maximum of each bucket of rows between every second pick, in the
  order they occur, in the bucket's two output rows (min/max decimation, as oscilloscopes and plotting
  libraries draw long signals), so a one-sample spike stays in the figure, drawn at most one bucket (two
  output steps) from its time.

A position changes between two picks by at most its speed times their spacing, about one pixel of the time
axis, so positions lose nothing visible by being sampled exactly. Memory is one block of rows plus the
reduced table, whatever the file's length; time is linear in the rows. A table of at most ``max_rows`` rows
is returned whole.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from murkit.results.files import CSV_BLOCK_ROWS, iter_csv_blocks

POSE_FIELDS: frozenset[str] = frozenset({"x", "y", "z", "qw", "qx", "qy", "qz"})
"""Module fields a decimated read of a result table keeps as real rows (positions and quaternions: the
replay's poses)."""

DISPLAY_MAX_ROWS: int = 2000
"""Most rows of a time table drawn per line by the figures and the HTML report: 1,000 min/max buckets, one per
pixel of an axis about 1,000 pixels wide (7 in at 150 dpi), read streamed and peak-preserving, so a figure of
an hour-long run costs what one of a minute costs."""


def is_pose_column(name: str) -> bool:
    """Position and quaternion columns (``<module>.x`` ... ``.qz``): kept as real rows when decimating."""
    return name.rsplit(".", 1)[-1] in POSE_FIELDS and "." in name


@dataclass(frozen=True, kw_only=True, slots=True)
class DecimatedTable:
    """A table reduced for display, with what was checked on every row of the file.

    Parameters
    ----------
    columns : dict of str to (M,) ndarray
        The kept rows, ``M <= max_rows`` (the whole table when it is that short).
    rows : int
        Rows in the file.
    nonfinite : dict of str to int
        For each column, the first row (0-based, in the file) holding an empty or non-finite value; columns
        without one are absent.
    time_decreases_at : int or None
        The first row whose ``t`` is smaller than the row before it (None: ``t`` never decreases, or no ``t``).
    """

    columns: dict[str, np.ndarray]
    rows: int
    nonfinite: dict[str, int]
    time_decreases_at: int | None


def pick_rows(n: int, max_rows: int) -> np.ndarray:
    """The rows a decimated read keeps as real rows: ``max_rows`` (made even) evenly spread, first and last.

    The same rows as :func:`murkit.report.geometry.downsample_indices` for an even cap.

    Parameters
    ----------
    n : int
        Rows in the table (more than ``max_rows``).
    max_rows : int
        Most rows kept (at least 2).

    Returns
    -------
    (M,) ndarray of int
        Strictly increasing row indices, ``M`` even.
    """
    cap = max(2, int(max_rows) - int(max_rows) % 2)
    picks = np.unique(np.round(np.linspace(0, n - 1, cap)).astype(np.int64))
    return picks if picks.size % 2 == 0 else picks[:-1]  # (n > cap: unique keeps every pick)


class _Buckets:
    """Streaming reduction: real rows at ``picks``, min/max of the other columns per pair of picks.

    Output rows ``2j`` and ``2j + 1`` sit at rows ``picks[2j]`` and ``picks[2j + 1]`` of the file; their
    min/max columns hold the extremes of the bucket of rows ``picks[2j] .. picks[2j + 2] - 1`` (the last
    bucket runs to the end), the one that occurs first in the first of the two rows. A block is folded in
    with one vectorised pass over all the buckets it touches (no Python loop per bucket), and only the
    columns that are not exact are reduced.
    """

    def __init__(self, width: int, picks: np.ndarray, n: int, exact: np.ndarray) -> None:
        self.picks = picks
        self.ends = np.append(picks[2::2], n)  # one past the last row of each bucket
        self.exact = exact  # (width,) bool: columns kept as real rows
        self.free = np.flatnonzero(~exact)  # the columns reduced to extremes
        self.real: list[np.ndarray] = []
        self.out: list[np.ndarray] = []  # (2m, free columns) blocks of closed buckets' rows
        self.closed = 0  # buckets closed so far
        self.width = width
        self._open(None)

    def _open(self, state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None) -> None:
        """Start the next bucket empty, or continue one from (min, its row, max, its row)."""
        k = self.free.size
        if state is None:
            state = (np.full(k, np.inf), np.zeros(k, np.int64), np.full(k, -np.inf), np.zeros(k, np.int64))
        self.lo, self.ilo, self.hi, self.ihi = state

    def add(self, block: np.ndarray, offset: int) -> None:
        """Fold rows ``offset .. offset + len(block) - 1`` of the file into the buckets."""
        k = block.shape[0]
        first, last = np.searchsorted(self.picks, [offset, offset + k])
        self.real.append(block[self.picks[first:last] - offset])
        if k == 0:
            return
        cuts = self.ends[self.closed : np.searchsorted(self.ends, offset + k, side="right")] - offset
        starts = np.concatenate([[0], cuts[cuts < k]]).astype(np.intp)
        v_lo, k_lo, v_hi, k_hi = _segment_extremes(block[:, self.free], starts, offset)
        # the first segment continues the open bucket: an earlier row wins a tie, as np.argmin's first one
        better_lo, better_hi = v_lo[0] < self.lo, v_hi[0] > self.hi
        v_lo[0] = np.where(better_lo, v_lo[0], self.lo)
        k_lo[0] = np.where(better_lo, k_lo[0], self.ilo)
        v_hi[0] = np.where(better_hi, v_hi[0], self.hi)
        k_hi[0] = np.where(better_hi, k_hi[0], self.ihi)
        done = cuts.size  # segments 0 .. done - 1 close a bucket; a segment after them stays open
        if done:
            self._close(v_lo[:done], k_lo[:done], v_hi[:done], k_hi[:done])
        self._open((v_lo[-1], k_lo[-1], v_hi[-1], k_hi[-1]) if starts.size > done else None)

    def _close(self, lo: np.ndarray, ilo: np.ndarray, hi: np.ndarray, ihi: np.ndarray) -> None:
        """Close ``m`` buckets from their (m, free columns) extremes: two rows each, in order of occurrence."""
        empty = ~np.isfinite(lo)  # every value of the column in the bucket was empty
        lo = np.where(empty, np.nan, lo)
        hi = np.where(empty, np.nan, hi)
        lo_first = ilo <= ihi
        rows = np.empty((2 * lo.shape[0], lo.shape[1]))
        rows[0::2] = np.where(lo_first, lo, hi)
        rows[1::2] = np.where(lo_first, hi, lo)
        self.out.append(rows)
        self.closed += lo.shape[0]

    def table(self) -> np.ndarray:
        """The reduced rows: real values in the exact columns, extremes in the others."""
        rows = np.vstack(self.real)
        rows[:, self.free] = np.vstack(self.out)
        return rows


def _segment_extremes(
    block: np.ndarray, starts: np.ndarray, offset: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Finite minimum and maximum of each column over the row segments beginning at ``starts``.

    The segments (buckets, about equal in length, and the parts of the two a block cuts) are laid out as an
    (s, longest, columns) array padded with the segment's first row, masked, so one ``argmin`` and one
    ``argmax`` along the rows serve them all.

    Returns
    -------
    tuple of four (s, columns) ndarrays
        The minima, the file row of each minimum's first occurrence, the maxima and theirs (``inf`` /
        ``-inf`` and the segment's first row where a column has no finite value in the segment).
    """
    some = np.isfinite(block).any(axis=0)
    if not some.all():  # columns empty in the whole block (a wrench-driven module's thrusters): no search
        s, k = starts.size, block.shape[1]
        lo, hi = np.full((s, k), np.inf), np.full((s, k), -np.inf)
        ilo = np.broadcast_to(starts[:, None] + offset, (s, k)).copy()
        ihi = ilo.copy()
        if some.any():
            found = _segment_extremes(block[:, some], starts, offset)
            lo[:, some], ilo[:, some], hi[:, some], ihi[:, some] = found
        return lo, ilo, hi, ihi
    ends = np.append(starts[1:], block.shape[0])
    steps = np.arange(int((ends - starts).max()))
    rows = starts[:, None] + steps
    inside = rows < ends[:, None]
    segments = block[np.where(inside, rows, starts[:, None])]
    usable = np.isfinite(segments) & inside[:, :, None]
    out = []
    for fill, pick in ((np.inf, np.argmin), (-np.inf, np.argmax)):
        values = np.where(usable, segments, fill)
        at = pick(values, axis=1)
        out += [np.take_along_axis(values, at[:, None, :], axis=1)[:, 0, :], starts[:, None] + at + offset]
    return out[0], out[1], out[2], out[3]


def count_rows(path: str | os.PathLike[str]) -> int:
    """Complete data rows of a CSV (newline-terminated lines after the header), counted in 1 MB blocks."""
    from murkit.results.parquet import is_parquet, parquet_rows, table_file

    path = table_file(path)
    if is_parquet(path):
        return parquet_rows(path)
    lines = 0
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            lines += block.count(b"\n")
    return max(lines - 1, 0)


class Decimation:
    """The reduction of :func:`read_decimated`, fed a table's rows block by block as they are made.

    A run that streams its rows to disk hands each block to one of these as well (the writer thread of
    :class:`murkit.sim.recorder.StreamWriter`), so its figures can be drawn without reading the file back
    (decision 020, session 8): the values given are the ones the file holds (the writers' shortest
    round-trip decimals; a non-finite value is stored, and so taken here, as NaN), so the table equals what
    :func:`read_decimated` reads from the file, value for value.

    Parameters
    ----------
    header : sequence of str
        The column names.
    rows : int
        The rows the table will have (the picks depend on it; a table given other rows is not
        :attr:`complete`).
    max_rows : int
        Most rows kept (at least 2); a table this short is kept whole.
    exact : callable or collection of str
        Columns kept as real rows (at :func:`pick_rows`) instead of min/max; ``t`` always is.
    """

    def __init__(
        self,
        header: Sequence[str],
        rows: int,
        max_rows: int,
        exact: Callable[[str], bool] | Collection[str] = (),
    ) -> None:
        self.header = list(header)
        self.total = int(rows)
        keep_exact = exact if callable(exact) else set(exact).__contains__
        is_exact = np.array([name == "t" or keep_exact(name) for name in self.header], dtype=bool)
        cap = max(int(max_rows), 2)
        self._buckets = (
            None
            if self.total <= cap
            else _Buckets(len(self.header), pick_rows(self.total, cap), self.total, is_exact)
        )
        self._kept: list[np.ndarray] = []
        self._nonfinite: dict[str, int] = {}
        self._t_col = self.header.index("t") if "t" in self.header else None
        self._decreases: int | None = None
        self._t_prev = -np.inf
        self.offset = 0  # rows added so far
        self.dropped = 0  # rows given past the announced count (ignored)

    @property
    def complete(self) -> bool:
        """Whether the rows added are the ``rows`` announced (a reduced table is only whole then)."""
        return self.offset == self.total

    def add(self, block: np.ndarray, *, nonfinite_as_nan: bool = False) -> None:
        """Fold the next rows (k, columns) in (rows past the announced count are ignored).

        Parameters
        ----------
        block : (k, columns) array
            The rows, in table order (not kept: reduced at once, or copied when the table is short).
        nonfinite_as_nan : bool
            Take +-inf as NaN, as the result files store them (a run's own rows; a file read gives NaN).
        """
        block = np.asarray(block, dtype=float)
        if block.shape[1] != len(self.header):
            raise ValueError(f"rows have {block.shape[1]} fields but the header has {len(self.header)}")
        if self.offset + block.shape[0] > self.total:  # the file grew since it was counted
            self.dropped += self.offset + block.shape[0] - self.total
            block = block[: self.total - self.offset]
        bad = ~np.isfinite(block)
        columns = np.flatnonzero(bad.any(axis=0))
        if columns.size and nonfinite_as_nan and np.isinf(block[:, columns]).any():
            block = np.where(bad, np.nan, block)
        for c in columns:
            if self.header[c] not in self._nonfinite:  # the first row only
                self._nonfinite[self.header[c]] = self.offset + int(np.argmax(bad[:, c]))
        if self._t_col is not None and self._decreases is None and block.shape[0]:
            down = np.flatnonzero(np.diff(np.concatenate([[self._t_prev], block[:, self._t_col]])) < 0.0)
            self._decreases = self.offset + int(down[0]) if down.size else None
            self._t_prev = float(block[-1, self._t_col])
        if self._buckets is None:
            self._kept.append(np.array(block))
        else:
            self._buckets.add(block, self.offset)
        self.offset += block.shape[0]

    def table(self) -> DecimatedTable | None:
        """The reduced table; None for one that had to be reduced and did not get its announced rows."""
        if self._buckets is None:
            data = np.vstack(self._kept) if self._kept else np.zeros((0, len(self.header)))
        elif self.complete:
            data = self._buckets.table()
        else:
            return None
        return DecimatedTable(
            columns={name: data[:, i] for i, name in enumerate(self.header)},
            rows=self.offset,
            nonfinite=dict(self._nonfinite),
            time_decreases_at=self._decreases,
        )


def read_decimated(
    path: str | os.PathLike[str],
    max_rows: int,
    *,
    exact: Callable[[str], bool] | Collection[str] = (),
    block_rows: int = CSV_BLOCK_ROWS,
    rows: int | None = None,
) -> DecimatedTable:
    """Read a numeric CSV reduced to at most ``max_rows`` rows by peak-preserving min/max buckets.

    Parameters
    ----------
    path : path-like
        The table (header row, then numbers; :func:`murkit.results.write_csv` layout).
    max_rows : int
        Most rows returned (at least 2); a table this short is returned whole.
    exact : callable or collection of str
        Columns kept as real rows (at :func:`pick_rows`) instead of min/max; ``t`` always is.
    block_rows : int
        Most rows parsed at a time (bounds the memory).
    rows : int, optional
        The table's row count when known (default: counted first, :func:`count_rows`).

    Returns
    -------
    DecimatedTable

    Raises
    ------
    OSError
        If the file cannot be read.
    ValueError
        If a row has another number of fields than the header.
    """
    total = count_rows(path) if rows is None else int(rows)
    header, blocks = iter_csv_blocks(path, block_rows)
    reduction = Decimation(header, total, max_rows, exact)
    for block in blocks:
        reduction.add(block)
    table = reduction.table()
    if table is None:  # blank lines were counted but are no rows: read again with the true count
        return read_decimated(path, max_rows, exact=exact, block_rows=block_rows, rows=reduction.offset)
    return table


def decimate_columns(
    columns: Mapping[str, np.ndarray], max_rows: int, *, exact: Collection[str] = ("t",)
) -> dict[str, np.ndarray]:
    """The reduction of :func:`read_decimated` applied to columns already in memory (e.g. a comparison).

    Parameters
    ----------
    columns : mapping of str to (N,) ndarray
        Equal-length columns, in time order.
    max_rows : int
        Most rows kept (at least 2); columns this short are returned as they are.
    exact : collection of str
        Columns kept at the evenly spread real rows (:func:`pick_rows`); the others become min/max pairs.

    Returns
    -------
    dict of str to (M,) ndarray
        The same columns, ``M <= max_rows``.
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    n = data.shape[0]
    if n <= max(int(max_rows), 2):
        return {c: np.asarray(columns[c], dtype=float) for c in names}
    keep = set(exact)
    buckets = _Buckets(len(names), pick_rows(n, max_rows), n, np.array([c in keep for c in names]))
    buckets.add(data, 0)
    table = buckets.table()
    return {c: table[:, i] for i, c in enumerate(names)}
