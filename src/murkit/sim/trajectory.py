"""Immutable simulation results and their files (spec 00, "Result folder")."""

from __future__ import annotations

import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import ScenarioError
from murkit.results import MODULE_FIELDS, write_csv

RESIDUAL_COLUMNS = ("t", "position_m", "angle_rad", "position_rate_m_s", "angle_rate_rad_s")
RESULT_FILES = ("trajectory.csv", "residuals.csv", "constraint_forces.csv")
"""The files :meth:`Trajectory.write` writes (and a streaming simulation writes while it runs)."""


def trajectory_columns(module_names: Sequence[str], thruster_counts: Sequence[int]) -> list[str]:
    """Columns of ``trajectory.csv`` (spec 00): ``t``, the module fields, then PWM and thrust per thruster.

    Parameters
    ----------
    module_names : sequence of str
        Module names in state order; each gives ``<name>.<field>`` for the fields of
        :data:`murkit.results.MODULE_FIELDS` (``x y z qw qx qy qz roll pitch yaw u v w p q r``).
    thruster_counts : sequence of int
        Thrusters per module (same order and length); each thruster ``k`` (from 1) adds ``<name>.pwm<k>``
        (us) and, after the module's PWM columns, ``<name>.thrust<k>`` (N).

    Returns
    -------
    list of str
    """
    cols = ["t"]
    for name in module_names:
        cols.extend(f"{name}.{f}" for f in MODULE_FIELDS)
    for name, k in zip(module_names, thruster_counts, strict=True):
        cols.extend(f"{name}.pwm{j + 1}" for j in range(k))
        cols.extend(f"{name}.thrust{j + 1}" for j in range(k))
    return cols


def constraint_force_columns(module_names: Sequence[str]) -> list[str]:
    """Columns of ``constraint_forces.csv``: ``t`` and the constraint wrench on each module in {b}.

    Parameters
    ----------
    module_names : sequence of str
        Module names in state order; each gives ``<name>.fc_X`` ... ``<name>.fc_N`` (N, N m, in the module's
        {b}).

    Returns
    -------
    list of str
    """
    return ["t"] + [f"{n}.fc_{c}" for n in module_names for c in ("X", "Y", "Z", "K", "M", "N")]


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """Recorded run of a morphology.

    Attributes
    ----------
    name : str
    module_names : tuple of str
    thruster_counts : tuple of int
        Thrusters per module (0 for passive bodies).
    data : (k, columns) array
        One row per output sample, in :meth:`columns` order.
    residuals : (k, 5) array
        ``t``, worst position residual (m), angle (rad) and their rates over all connections.
    constraint_forces : (k, 1 + 6n) array
        ``t`` and the stacked constraint wrenches ``f_c`` on each module (N, N m, in {b}).
    events : tuple of dict
        Connect/disconnect events as they happened.
    max_residuals : (position m, angle rad, position rate m/s, angle rate rad/s) over the run
    wall_time : float
        Seconds spent stepping.
    steps : int
    dt : float
    integrator : str
    streamed_to : Path or None
        Folder the rows were streamed to while running (``Simulation(stream_to=...)``); then :attr:`data`,
        :attr:`residuals` and :attr:`constraint_forces` hold only the last row, and :attr:`rows` counts the rows
        in the files.
    rows : int
        Rows recorded (in memory or in the streamed files).
    """

    name: str
    module_names: tuple[str, ...]
    thruster_counts: tuple[int, ...]
    data: np.ndarray
    residuals: np.ndarray
    constraint_forces: np.ndarray
    events: tuple[dict[str, Any], ...]
    max_residuals: tuple[float, float, float, float]
    wall_time: float
    steps: int
    dt: float
    integrator: str
    streamed_to: Path | None = None
    rows: int = -1

    def columns(self) -> list[str]:
        """Column names of :attr:`data` (spec 00)."""
        return trajectory_columns(self.module_names, self.thruster_counts)

    @property
    def t(self) -> np.ndarray:
        """Output times, s."""
        return np.asarray(self.data[:, 0])

    def column(self, name: str) -> np.ndarray:
        """One column by name (e.g. ``"A.roll"``).

        Parameters
        ----------
        name : str
            A column of :meth:`columns` (``"t"``, ``"<module>.<field>"``, ``"<module>.pwm<k>"``,
            ``"<module>.thrust<k>"``).

        Returns
        -------
        (k,) array
            The column over the output samples (SI units, rad; PWM in us; NaN where a module had no command).

        Raises
        ------
        ValueError
            For an unknown column.
        """
        return np.asarray(self.data[:, self.columns().index(name)])

    def states(self, module: str) -> np.ndarray:
        """(k, 13) states ``[p, q, v, w]`` of one module over time.

        Parameters
        ----------
        module : str
            Module name.

        Returns
        -------
        (k, 13) array
            ``[p_n (3) m, q (4, scalar first, body->NED), v_b (3) m/s, w_b (3) rad/s]`` per output sample.

        Raises
        ------
        ValueError
            For an unknown module.
        """
        cols = self.columns()
        i0 = cols.index(f"{module}.x")
        pose = self.data[:, i0 : i0 + 7]
        vel = self.data[:, i0 + 10 : i0 + 16]
        return np.hstack([pose, vel])

    def write(self, out_dir: Path) -> list[Path]:
        """Write ``trajectory.csv``, ``residuals.csv`` and ``constraint_forces.csv`` into a folder.

        A streamed trajectory's files are already complete: in their own folder nothing is written, elsewhere
        they are copied.

        Parameters
        ----------
        out_dir : Path
            Existing result folder (see :func:`murkit.results.prepare_out_dir`).

        Returns
        -------
        list of Path
            The three files, in the order of :data:`RESULT_FILES`.
        """
        paths = [out_dir / name for name in RESULT_FILES]
        if self.streamed_to is not None:
            src = Path(self.streamed_to)
            if src.resolve() != Path(out_dir).resolve():
                for name, dst in zip(RESULT_FILES, paths, strict=True):
                    shutil.copyfile(src / name, dst)
            return paths
        write_csv(paths[0], self.columns(), self.data)
        write_csv(paths[1], list(RESIDUAL_COLUMNS), self.residuals)
        write_csv(paths[2], constraint_force_columns(self.module_names), self.constraint_forces)
        return paths

    def summary(self) -> dict[str, Any]:
        """The simulation part of ``summary.json``."""
        duration = float(self.t[-1]) if self.data.shape[0] else 0.0
        return {
            "name": self.name,
            "duration": duration,
            "wall_time": self.wall_time,
            "real_time_factor": duration / self.wall_time if self.wall_time > 0 else None,
            "integrator": self.integrator,
            "dt": self.dt,
            "steps": self.steps,
            "max_constraint_residuals": {
                "position_m": self.max_residuals[0],
                "angle_rad": self.max_residuals[1],
                "position_rate_m_s": self.max_residuals[2],
                "angle_rate_rad_s": self.max_residuals[3],
            },
            "events": [{"t": e["t"], "type": e["type"], "between": list(e["between"])} for e in self.events],
        }


def format_csv_block(rows: np.ndarray) -> str:
    """CSV lines of a block of rows, formatted as :func:`murkit.results.write_csv` formats them.

    Parameters
    ----------
    rows : (k, columns) array
        Values; written with ``%.10g``, non-finite values as empty cells.
    """
    if rows.shape[0] == 0:
        return ""
    line = ",".join(["%.10g"] * rows.shape[1])
    text = "\n".join(line % tuple(r) for r in rows.tolist()) + "\n"
    return text.replace("-inf", "").replace("inf", "").replace("nan", "")


class StreamWriter:
    """Appends complete rows to the result files of a running simulation (long runs in bounded memory).

    Rows are formatted as :func:`murkit.results.write_csv` formats them and kept until ``flush_every`` seconds
    have passed (or ``max_pending`` bytes are waiting); then each file gets them in one unbuffered ``write``
    (repeated until every byte is written), so the files on disk end with a complete row at all times, except
    after a ``kill -9`` in the middle of a write: :func:`murkit.results.read_csv` drops such a partial last
    line. The simulation writes inside :func:`murkit.interrupt.deferred_interrupts`, so a handled SIGINT /
    SIGTERM never cuts a block: the three files then hold the same rows.

    Parameters
    ----------
    folder : Path
        Result folder (created if missing); the files must not exist yet.
    headers : three lists of column names (trajectory, residuals, constraint forces)
    flush_every : float
        Seconds of wall time between writes.
    max_pending : int
        Bytes of formatted rows held before a write regardless of time.
    """

    def __init__(
        self,
        folder: Path,
        headers: Sequence[Sequence[str]],
        flush_every: float = 1.0,
        max_pending: int = 4 << 20,
    ) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.flush_every = flush_every
        self.max_pending = max_pending
        self.rows = 0
        self._handles: list[Any] = []
        for name, cols in zip(RESULT_FILES, headers, strict=True):
            try:
                fh = open(self.folder / name, "xb", buffering=0)
            except FileExistsError:
                self.close()
                raise ScenarioError(f"'{self.folder / name}' exists: refusing to stream over it") from None
            fh.write((",".join(cols) + "\n").encode())
            self._handles.append(fh)
        self._pending: list[list[str]] = [[] for _ in RESULT_FILES]
        self._pending_bytes = 0
        self._last_flush = time.perf_counter()
        self.last: list[np.ndarray] = [np.zeros((0, len(h))) for h in headers]

    def append(self, blocks: Sequence[np.ndarray]) -> None:
        """Add one block of rows per file (equal row counts).

        Parameters
        ----------
        blocks : sequence of three (k, columns) arrays
            Rows for ``trajectory.csv``, ``residuals.csv`` and ``constraint_forces.csv`` (in
            :data:`RESULT_FILES` order), each with the columns of its header; written when a flush is due.
        """
        if blocks[0].shape[0] == 0:
            return
        for pending, block in zip(self._pending, blocks, strict=True):
            text = format_csv_block(block)
            pending.append(text)
            self._pending_bytes += len(text)
        self.last = [np.array(b[-1:]) for b in blocks]
        self.rows += blocks[0].shape[0]
        if self._pending_bytes >= self.max_pending or self.due():
            self.flush()

    def due(self) -> bool:
        """Whether ``flush_every`` seconds have passed since the last write."""
        return time.perf_counter() - self._last_flush >= self.flush_every

    def flush(self) -> None:
        """Write the pending rows (whole lines, one write per file)."""
        for fh, pending in zip(self._handles, self._pending, strict=True):
            if pending and not fh.closed:
                data = memoryview("".join(pending).encode())
                while data:  # an unbuffered write may be partial: finish the lines
                    data = data[fh.write(data) :]
            pending.clear()
        self._pending_bytes = 0
        self._last_flush = time.perf_counter()

    def close(self) -> None:
        """Write the pending rows and close the files."""
        if hasattr(self, "_pending"):
            self.flush()
        for fh in self._handles:
            fh.close()
