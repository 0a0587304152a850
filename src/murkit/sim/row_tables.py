"""The result tables of a run kept in memory, written in place as blocks of rows arrive.

A run that is not streamed keeps all of its rows (``trajectory.csv``, ``residuals.csv``,
``constraint_forces.csv``: spec 00, "Result folder") in memory. :class:`RowTables` holds each table as one
array with spare capacity and gives the recorder views of the next rows to fill, so a block of rows is written
once, where it stays: no block arrays joined when the trajectory is asked for, and no copy of the old rows
each time it is asked for again (the trajectory is a read-only view of the rows so far).

First touches of memory are the cost to avoid (decision 028): on the benchmark machine (a virtual machine) a
4 KiB page costs about 3.6 us when first written, a 2 MiB huge page about 0.3 us per 4 KiB, and a 64-module
row holds 1,415 values (11 KB). So each table lives in a private anonymous memory map asking for huge pages
(``MADV_HUGEPAGE``) where the platform has them, and grows by remapping (``mremap``: the rows written so far
are neither copied nor touched again). Where a remap is not possible (a trajectory handed out earlier still
views the table, or the platform cannot remap) the table grows by a copy into a new one, :data:`GROWTH` times
larger, and the old one lives on under the views that hold it. Tables under :data:`MAP_MIN_BYTES`, and all
tables without memory maps (Windows), are NumPy arrays grown by copies.
"""

from __future__ import annotations

import mmap
from collections.abc import Sequence

import numpy as np

#: Rows the tables hold before their first growth (their memory is committed only as rows are written).
INITIAL_ROWS = 1024

#: Factor of a growth: the capacity not yet written costs address space, not memory.
GROWTH = 4

#: Tables smaller than this are NumPy arrays (grown by copies): one memory map per small table would spend
#: the process's map count (``vm.max_map_count``) on runs whose rows cost little to copy. 4 MiB, the size from
#: which NumPy itself asks for huge pages.
MAP_MIN_BYTES = 4 << 20

_ITEM = np.dtype(np.float64).itemsize


def _mapping(nbytes: int) -> mmap.mmap | None:
    """A private anonymous memory map of ``nbytes`` asking for huge pages (None if small or unavailable).

    None below :data:`MAP_MIN_BYTES` and where the platform has no anonymous private maps.
    """
    if nbytes < MAP_MIN_BYTES:
        return None
    try:
        m = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except (AttributeError, OSError, TypeError, ValueError):  # no such flags (Windows), or no map
        return None
    if hasattr(mmap, "MADV_HUGEPAGE"):
        try:
            m.madvise(mmap.MADV_HUGEPAGE)
        except OSError:  # transparent huge pages switched off: 4 KiB pages
            pass
    return m


def _on(m: mmap.mmap, rows: int, width: int) -> np.ndarray:
    """The (rows, width) float64 table held by the map ``m``."""
    return np.frombuffer(m, dtype=np.float64, count=rows * width).reshape(rows, width)


class RowTables:
    """Tables of result rows (float64) that grow in place.

    Parameters
    ----------
    widths : sequence of int
        Columns of each table.
    capacity : int, optional
        Rows to reserve at first (default :data:`INITIAL_ROWS`).

    Attributes
    ----------
    count : int
        Rows written so far (the same in every table).
    """

    def __init__(self, widths: Sequence[int], capacity: int | None = None) -> None:
        self._widths = [int(w) for w in widths]
        self._maps: list[mmap.mmap | None] = []
        self._tables: list[np.ndarray] = []
        rows = max(1, INITIAL_ROWS if capacity is None else capacity)
        for w in self._widths:
            m = _mapping(rows * w * _ITEM)
            self._maps.append(m)
            self._tables.append(_on(m, rows, w) if m is not None else np.empty((rows, w)))
        self.count = 0

    @property
    def capacity(self) -> int:
        """Rows that fit before the next growth."""
        return int(self._tables[0].shape[0])

    def extend(self, m: int) -> tuple[np.ndarray, ...]:
        """Views of the next ``m`` rows of every table, for the caller to fill, then :meth:`commit`.

        Parameters
        ----------
        m : int
            Rows to add.

        Returns
        -------
        tuple of (m, width) arrays
            Writable views into the tables, one per table, in the order of ``widths``.

        Raises
        ------
        MemoryError
            If even room for exactly these rows cannot be had (a growth first asks for :data:`GROWTH` times the
            capacity, then for a quarter more than needed, then for what is needed).
        """
        c, need = self.count, self.count + m
        if need > self.capacity:
            sizes = dict.fromkeys((max(need, GROWTH * self.capacity), need + need // 4, need))
            for size in sizes:  # the reservation is checked whole: a 4x growth may not fit where the rows do
                try:
                    self._grow(size)
                    break
                except (MemoryError, OSError):
                    if size == need:
                        raise
        return tuple(a[c:need] for a in self._tables)

    def commit(self, m: int) -> None:
        """Count the rows of the last :meth:`extend` as written (after they are filled).

        Parameters
        ----------
        m : int
            Rows filled (the ``m`` given to :meth:`extend`).
        """
        self.count += m

    def _grow(self, size: int) -> None:
        """Tables of ``size`` rows holding the rows so far: remapped where possible, else copied."""
        cap = self.capacity
        for j, w in enumerate(self._widths):
            m = self._maps[j]
            if m is not None:
                del self._tables[j]  # the table's own export of the map, which would block the remap
                try:
                    m.resize(size * w * _ITEM)
                except (BufferError, OSError, SystemError, ValueError):  # still viewed, or no mremap
                    self._tables.insert(j, _on(m, cap, w))
                else:
                    self._tables.insert(j, _on(m, size, w))
                    continue
            new_map = _mapping(size * w * _ITEM)
            new = _on(new_map, size, w) if new_map is not None else np.empty((size, w))
            new[: self.count] = self._tables[j][: self.count]
            self._maps[j], self._tables[j] = new_map, new  # views handed out keep the old table alive

    def views(self) -> tuple[np.ndarray, ...]:
        """Read-only views of the rows written so far, one (count, width) array per table."""
        out = []
        for a in self._tables:
            v = a[: self.count]
            v.flags.writeable = False
            out.append(v)
        return tuple(out)
