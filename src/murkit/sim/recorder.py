"""The buffer and stream of a run's result rows (spec 00, "Result folder").

:class:`SampleBuffer` holds raw output samples (times, states, commands) of a
:class:`~murkit.sim.simulation.Simulation`; :class:`Recorder` turns a full block of them into result rows
(asking the engine for the derived quantities: thrusts, constraint wrenches, Euler angles, residuals, one
vectorised or compiled call per block; columns of :class:`~murkit.sim.rows.RowLayout`) and keeps them in
memory or streams them with :class:`StreamWriter`, which appends complete CSV lines formatted as
:func:`murkit.results.write_csv` formats them.
"""

from __future__ import annotations

import queue
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import ScenarioError
from murkit.results import format_block
from murkit.results.csv_text import prepare_writer
from murkit.results.decimate import DecimatedTable, Decimation
from murkit.results.parquet import ParquetRows
from murkit.sim.row_tables import RowTables
from murkit.sim.rows import RESULT_FILES, RowLayout
from murkit.sim.trajectory import Trajectory

Outputs = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]]
"""``outputs(X, W, U, mask) -> (thrusts, f_c, euler, residuals)`` at m sample states (the engine's)."""

SampleObserver = Callable[[np.ndarray, np.ndarray], None]
"""``observer(t, X)`` with the times (m,) in s and flat states (m, 13n) ``[p, q, v, w]`` per module of the
samples just recorded (the values of ``trajectory.csv``'s pose and velocity columns; views of the engine's
buffers: copy what is kept), e.g. a live view."""


class SampleBuffer:
    """Raw output samples (time, states, commands) waiting to become result rows (preallocated).

    Parameters
    ----------
    n : number of modules
    n_u : number of thrusters in all
    capacity : samples held
    """

    def __init__(self, n: int, n_u: int, capacity: int) -> None:
        self.t = np.zeros(capacity)
        self.X = np.zeros((capacity, 13 * n))
        self.W = np.zeros((capacity, 6 * n))
        self.U = np.zeros((capacity, n_u))
        self.mask = np.zeros((capacity, n), dtype=bool)
        self.count = 0

    @property
    def free(self) -> int:
        """Samples that still fit."""
        return self.t.shape[0] - self.count

    def add(self, t: Any, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray) -> None:
        """Append ``m <= free`` samples.

        Parameters
        ----------
        t : (m,) times, s (or one time)
        X : (m, 13n) states
        W : (6n,) or (m, 6n) wrenches
        U : (n_thr,) or (m, n_thr) PWM, us
        mask : (n,) or (m, n) whether each module's PWM/thrust columns are filled
        """
        c = self.count
        m = X.shape[0]
        e = c + m
        self.t[c:e] = t
        self.X[c:e] = X
        self.W[c:e] = W
        self.U[c:e] = U
        self.mask[c:e] = mask
        self.count = e

    def take(self) -> tuple[np.ndarray, ...]:
        """The buffered samples, emptying the buffer: views of it, valid until the next :meth:`add`."""
        c = self.count
        self.count = 0
        return self.t[:c], self.X[:c], self.W[:c], self.U[:c], self.mask[:c]


class Recorder:
    """The result rows of a run (module docstring).

    Parameters
    ----------
    n_modules : int
    n_thrusters : tuple of int
        Thrusters per module, in state order.
    block : int
        Samples buffered before they become rows.
    writer : StreamWriter or None
        Streams the rows to disk when given (the run then keeps only its last rows in memory).
    observer : SampleObserver or None
        Called with every batch of samples as it is recorded (before the rows are built).
    n_voltages : int
        Supply voltages that follow the PWM in each command row (:meth:`murkit.sim.inputs.HeldInputs.command_rows`);
        they reach the engine's outputs, not the PWM columns.

    Attributes
    ----------
    max_res : (4,) array
        Worst residuals recorded so far (position m, angle rad, their rates).
    writer : StreamWriter or None
    store : RowTables or None
        The rows of a run kept in memory (None when streamed).
    """

    def __init__(
        self,
        n_modules: int,
        n_thrusters: tuple[int, ...],
        block: int,
        writer: StreamWriter | None,
        observer: SampleObserver | None = None,
        n_voltages: int = 0,
    ) -> None:
        self.samples = SampleBuffer(n_modules, int(sum(n_thrusters)) + n_voltages, block)
        self.n_pwm = int(sum(n_thrusters))
        self.layout = RowLayout.of(n_thrusters)
        self.store = RowTables((self.layout.ncols, 5, 1 + 6 * n_modules)) if writer is None else None
        self.max_res = np.zeros(4)
        self.writer = writer
        self.n = n_modules
        self.n_thrusters = tuple(n_thrusters)
        self.observer = observer

    def add(
        self, t: Any, Xs: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray, outputs: Outputs
    ) -> None:
        """Buffer samples: times (m,) in s (or one time), flat states (m, 13n), wrenches (6n,), PWM, mask.

        Parameters
        ----------
        t : float or (m,) array
        Xs : (m, 13n) array
        W : (6n,) array
        U : (n_thr,) or (m, n_thr) array, us
        mask : (n,) bool array
            Modules whose PWM is commanded.
        outputs : callable
            The engine's :data:`Outputs` (called when a block is full).
        """
        m = Xs.shape[0]
        if self.observer is not None:
            self.observer(np.broadcast_to(np.asarray(t, dtype=float), (m,)), Xs)
        samples = self.samples
        if m < samples.t.shape[0] - samples.count:  # the usual case: fits, and room is left
            samples.add(t, Xs, W, U, mask)
            return
        j = 0
        while j < m:
            take = min(m - j, samples.free)
            tj = t if np.ndim(t) == 0 else t[j : j + take]
            Uj = U if U.ndim == 1 else U[j : j + take]
            samples.add(tj, Xs[j : j + take], W, Uj, mask)
            j += take
            if samples.free == 0:
                self.flush(outputs)

    def flush(self, outputs: Outputs) -> None:
        """Turn the buffered samples into result rows (vectorised) and store or stream them.

        Parameters
        ----------
        outputs : callable
            The engine's :data:`Outputs`.
        """
        if self.samples.count == 0:
            return
        t, X, W, U, mask = self.samples.take()
        m, n = t.shape[0], self.n
        TH, FC, EUL, res = outputs(X, W, U, mask)
        blocks: tuple[np.ndarray, ...]
        if self.store is None:  # streamed: the writer thread owns the blocks it is given, new arrays
            blocks = (np.empty((m, self.layout.ncols)), np.empty((m, 5)), np.empty((m, 1 + 6 * n)))
        else:  # in memory: written in place in the run's tables (no join of blocks later)
            blocks = self.store.extend(m)
        data, residuals, forces = blocks
        self.layout.rows(t, X.reshape(m, n, 13), EUL.reshape(m, n, 3), out=data)
        if TH.shape[1]:
            self.layout.fill_thrusters(data, mask, U[:, : self.n_pwm], TH)
        residuals[:, 0] = t
        residuals[:, 1:] = res
        forces[:, 0] = t
        forces[:, 1:] = FC
        self.max_res = np.maximum(self.max_res, res.max(axis=0))
        if self.store is not None:
            self.store.commit(m)  # counted once filled: a failure above leaves no unset row in the trajectory
        if self.writer is not None:
            self.writer.append(blocks)

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, Path | None]:
        """The rows so far (flush first): trajectory, residuals, forces, the row count and the streamed folder.

        Streamed runs give their last rows only (the files hold the rest); in memory, read-only views of the
        run's tables (:class:`~murkit.sim.row_tables.RowTables`: later rows do not change them).
        """
        if self.store is None:
            if self.writer is None:
                raise ValueError("a recorder without a writer keeps its rows in memory")
            self.writer.flush()
            data, residuals, forces = self.writer.last
            return data, residuals, forces, self.writer.rows, self.writer.folder
        data, residuals, forces = self.store.views()
        return data, residuals, forces, data.shape[0], None

    def trajectory(
        self,
        name: str,
        module_names: tuple[str, ...],
        *,
        events: tuple[dict[str, Any], ...],
        wall_time: float,
        steps: int,
        dt: float,
        integrator: str,
    ) -> Trajectory:
        """The rows so far as an immutable :class:`~murkit.sim.trajectory.Trajectory` (flush first).

        Parameters
        ----------
        name : str
            Run name.
        module_names : tuple of str
            Module names in state order.
        events : tuple of dict
            The connect/disconnect events as they happened.
        wall_time : float
            Seconds spent stepping.
        steps : int
            Steps done.
        dt : float
            Step, s.
        integrator : str
        """
        data, residuals, forces, rows, streamed = self.tables()
        mr = self.max_res
        return Trajectory(
            name=name,
            module_names=module_names,
            thruster_counts=self.n_thrusters,
            data=data,
            residuals=residuals,
            constraint_forces=forces,
            events=events,
            max_residuals=(float(mr[0]), float(mr[1]), float(mr[2]), float(mr[3])),
            wall_time=wall_time,
            steps=steps,
            dt=dt,
            integrator=integrator,
            streamed_to=streamed,
            rows=rows,
        )

    def keep_display_rows(self, samples_to_come: int, max_rows: int, exact: Callable[[str], bool]) -> bool:
        """Have the writer reduce the trajectory rows for display (:meth:`StreamWriter.keep_display_rows`).

        Parameters
        ----------
        samples_to_come : int
            Samples the run will still record; with the ones buffered now, the rows the file will hold.
        max_rows, exact
            As :func:`murkit.results.decimate.read_decimated`'s.

        Returns
        -------
        bool
            False (nothing asked) for rows kept in memory.
        """
        if self.writer is None:
            return False
        self.writer.keep_display_rows(self.samples.count + samples_to_come, max_rows, exact)
        return True

    def display_rows(self) -> DecimatedTable | None:
        """The writer's reduced trajectory rows (flush first); None in memory or where it has none."""
        return None if self.writer is None else self.writer.display_rows()

    def close(self) -> None:
        """Close the streamed files (no-op in memory)."""
        if self.writer is not None:
            self.writer.close()


QUEUED_BLOCKS: int = 4
"""Blocks of rows the writer thread may have waiting (bounds the memory of a run whose disk is slow)."""

WRITE_ROWS: int = 4096
"""Rows handed to the writer thread at a time: one formatting call per file costs about 0.5 ms whatever its
length, and blocks of a few thousand rows halve the formatting time against blocks of 1024 (decision 020).
Parquet files get one row group per such block; CSV blocks are half of it (:data:`CSV_SHARE`)."""

CSV_SHARE: int = 2
"""CSV rows are handed over at ``WRITE_ROWS // CSV_SHARE`` rows: polars formats blocks of 2048 rows as fast as
blocks of 4096 (38 ms for 8192 rows of the three files either way, 43 ms at 1024; decision 025), and what the
end of a run waits for (the rows the writer has not formatted yet) halves. A CSV file's bytes do not depend on
where the blocks end; a Parquet file's row groups do, so Parquet keeps :data:`WRITE_ROWS`."""


class StreamWriter:
    """Appends complete rows to the result files of a running simulation (long runs in bounded memory).

    Rows are gathered into blocks of :data:`WRITE_ROWS` (half of it for CSV, :data:`CSV_SHARE`) and formatted and written by a thread of their own (:func:`murkit.results.format_block`, C-level
    formatting with the GIL released), so the next chunk steps while a block is written. Each file gets a
    block in one unbuffered ``write`` (repeated until every byte is written), so the files on disk end with a
    complete row at all times, except after a ``kill -9`` in the middle of a write:
    :func:`murkit.results.read_csv` drops such a partial last line. :meth:`flush` waits until every block
    appended so far is on disk (the simulation calls it about every ``flush_every`` seconds and at the end,
    inside :func:`murkit.interrupt.deferred_interrupts`, so a handled SIGINT / SIGTERM never cuts a block: the
    three files then hold the same rows). A write that fails (a full disk) is raised in the caller's thread by
    the next :meth:`append`, :meth:`flush` or :meth:`close`.

    Parameters
    ----------
    folder : Path
        Result folder (created if missing); the files must not exist yet.
    headers : three lists of column names (trajectory, residuals, constraint forces)
    flush_every : float
        Seconds of wall time between two waits for the writer (:meth:`due`).
    file_format : ``"csv"`` (default) or ``"parquet"``
        ``"parquet"`` writes ``trajectory.parquet``, ... instead (one row group per block handed over,
        :class:`murkit.results.parquet.ParquetRows`; readable once :meth:`close` has run).
    """

    def __init__(
        self,
        folder: Path,
        headers: Sequence[Sequence[str]],
        flush_every: float = 1.0,
        *,
        file_format: str = "csv",
    ) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.flush_every = flush_every
        self.rows = 0
        self._handles: list[Any] = []
        self._thread: threading.Thread | None = None
        self._parquet = file_format != "csv"
        sink = ParquetRows if self._parquet else _CsvRows
        for name, cols in zip(RESULT_FILES, headers, strict=True):
            path = (
                self.folder / name if file_format == "csv" else (self.folder / name).with_suffix(".parquet")
            )
            try:
                self._handles.append(sink(path, cols))
            except FileExistsError:
                self.close()
                raise ScenarioError(f"'{path}' exists: refusing to stream over it") from None
        self._queue: queue.Queue[list[Sequence[np.ndarray]] | None] = queue.Queue(maxsize=QUEUED_BLOCKS)
        self._failure: list[BaseException] = []  # the writer thread's failed write, raised here once
        self._raised = False
        self._held: list[Sequence[np.ndarray]] = []
        self._held_rows = 0
        self._last_flush = time.perf_counter()
        self.last: list[np.ndarray] = [np.zeros((0, len(h))) for h in headers]
        self._headers = [list(h) for h in headers]
        self._display: list[Decimation] = []  # fed by the writer thread, once asked for (keep_display_rows)
        self._thread = threading.Thread(
            target=_write_blocks,
            args=(self._queue, self._handles, self._failure, self._display),
            name="murkit-rows",
            daemon=True,
        )
        self._thread.start()
        # a writer dropped without close() (a run that raised) still stops its thread and closes its files
        self._stop = weakref.finalize(self, _stop_writer, self._queue, self._thread, self._handles)

    def _raise_error(self) -> None:
        if self._failure and not self._raised:  # raised once; the thread writes nothing more
            self._raised = True
            raise self._failure[0]

    def append(self, blocks: Sequence[np.ndarray]) -> None:
        """Add one block of rows per file (equal row counts), written by the writer thread.

        Parameters
        ----------
        blocks : sequence of three (k, columns) arrays
            Rows for ``trajectory.csv``, ``residuals.csv`` and ``constraint_forces.csv`` (in
            :data:`RESULT_FILES` order), each with the columns of its header; the writer owns them from now on.
        """
        self._raise_error()
        if blocks[0].shape[0] == 0:
            return
        self.last = [np.array(b[-1:]) for b in blocks]
        self.rows += blocks[0].shape[0]
        self._held.append(blocks)
        self._held_rows += blocks[0].shape[0]
        if self._held_rows >= (WRITE_ROWS if self._parquet else WRITE_ROWS // CSV_SHARE):
            self._hand_over()

    def _hand_over(self) -> None:
        """Queue the held blocks for the writer thread, which joins them (a full queue waits for it)."""
        if not self._held:
            return
        if self._thread is None or not self._thread.is_alive():  # closed: nobody would write them
            raise ValueError(f"the result files in '{self.folder}' are closed")
        held, self._held, self._held_rows = self._held, [], 0
        while True:  # the thread cannot stop while blocks are queued: only a failed write ends the wait
            try:
                self._queue.put(held, timeout=0.05)
                return
            except queue.Full:
                self._raise_error()

    def keep_display_rows(self, rows: int, max_rows: int, exact: Callable[[str], bool]) -> None:
        """Also reduce the trajectory rows for display as they are written (figures without a read-back).

        The writer thread folds every block of ``trajectory.csv`` into a :class:`murkit.results.decimate.Decimation`
        after writing it, so :meth:`display_rows` equals what :func:`murkit.results.decimate.read_decimated`
        reads from the finished file (about 2 ms of the writer's CPU per 2048 rows of the two-module pair).

        Parameters
        ----------
        rows : int
            The rows the file will hold (the run's samples); a run that ends with others gives no table.
        max_rows : int
            Most rows kept (:data:`murkit.report.figures.FIGURE_MAX_ROWS` for the figures).
        exact : callable
            Columns kept as real rows (the poses), as the reader's.

        Raises
        ------
        ValueError
            If rows were appended already (the reduction must see them all).
        """
        if self.rows or self._held or self._display:
            raise ValueError("keep_display_rows must be asked for before the first row is appended")
        self._display.append(Decimation(self._headers[0], rows, max_rows, exact))

    def display_rows(self) -> DecimatedTable | None:
        """The reduced trajectory rows (:meth:`keep_display_rows`) once every row is written, else None.

        None as well when not asked for, after a failed write, or when the file got other rows than announced.
        """
        self.flush()
        if not self._display or self._failure or self._display[0].dropped:
            return None
        return self._display[0].table() if self._display[0].complete else None

    def due(self) -> bool:
        """Whether ``flush_every`` seconds have passed since the last :meth:`flush`."""
        return time.perf_counter() - self._last_flush >= self.flush_every

    def flush(self) -> None:
        """Wait until every block appended so far is written (whole lines); raise a failed write here."""
        self._hand_over()
        self._queue.join()
        self._last_flush = time.perf_counter()
        self._raise_error()

    def close(self) -> None:
        """Write the pending rows, stop the writer thread and close the files."""
        try:
            if self._thread is not None and self._thread.is_alive():
                self.flush()
        finally:
            if self._thread is not None:
                self._stop()
            else:  # failed while opening the files: no thread yet
                for sink in self._handles:
                    sink.close()


def _write_blocks(
    blocks_queue: queue.Queue[Any], sinks: list[Any], failure: list[Any], display: list[Decimation]
) -> None:
    """The writer thread: write each queued batch to its sinks until the closing ``None``.

    A batch is a list of blocks (one array per file each), joined here into one block per file (off the
    stepping thread) and written in one call per file; the trajectory block is then folded into ``display``'s
    reduction, when there is one (after all three files: :func:`_fold_for_display`). After a failed write (kept in ``failure`` for the caller's thread) the batches
    still queued are dropped, so the files end where the failure left them.
    """
    while True:
        held = blocks_queue.get()
        try:
            if held is None:
                return
            if not failure:
                blocks = [
                    np.concatenate([b[j] for b in held]) if len(held) > 1 else held[0][j]
                    for j in range(len(sinks))
                ]
                for sink, block in zip(sinks, blocks, strict=True):
                    sink.append(block)
                _fold_for_display(display, blocks[0])
        except BaseException as err:  # raised in the caller's thread (append / flush / close)
            failure.append(err)
        finally:
            blocks_queue.task_done()


def _fold_for_display(display: list[Decimation], rows: np.ndarray) -> None:
    """Fold written trajectory rows into the display reduction; one that fails is dropped, never the files.

    The reduction is an extra (the figures then read the file back): an error in it (e.g. MemoryError on a
    wide table) empties ``display`` instead of stopping the writes like a failed write would.
    """
    if not display:
        return
    try:
        display[0].add(rows, nonfinite_as_nan=True)
    except Exception:
        display.clear()


def _stop_writer(blocks_queue: queue.Queue[Any], thread: threading.Thread, sinks: list[Any]) -> None:
    """End the writer thread (after the blocks queued so far) and close the files."""
    if thread.is_alive():
        blocks_queue.put(None)
        thread.join()
    for sink in sinks:
        sink.close()


class _CsvRows:
    """A CSV table appended in whole lines (:func:`murkit.results.format_block`), unbuffered.

    Parameters
    ----------
    path : Path
        The file (must not exist: FileExistsError).
    columns : sequence of str
        Header.
    """

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        prepare_writer()  # the formatter's import belongs to the start-up, not to the first block's stepping
        self._fh = open(path, "xb", buffering=0)
        _write_all(self._fh, (",".join(columns) + "\n").encode())

    def append(self, rows: np.ndarray) -> None:
        """Format and write rows (k, columns) as complete lines."""
        _write_all(self._fh, format_block(rows))

    def close(self) -> None:
        """Close the file."""
        self._fh.close()


def _write_all(fh: Any, data: bytes) -> None:
    """Write all of ``data`` to an unbuffered file (an unbuffered write may be partial: finish the lines)."""
    view = memoryview(data)
    while view:
        view = view[fh.write(view) :]
