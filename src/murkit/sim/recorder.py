"""Recording a run: output samples buffered as raw states, turned into result rows in blocks (spec 00).

:class:`Recorder` holds the samples of a :class:`~murkit.sim.simulation.Simulation` until a block is full,
then asks the engine for the derived quantities (thrusts, constraint wrenches, Euler angles, residuals; one
vectorised or compiled call per block), assembles the rows of ``trajectory.csv``, ``residuals.csv`` and
``constraint_forces.csv`` and keeps them in memory or streams them (:class:`~murkit.sim.trajectory.StreamWriter`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from murkit.sim.recording import SampleBuffer, row_layout
from murkit.sim.trajectory import StreamWriter

Outputs = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]]
"""``outputs(X, W, U, mask) -> (thrusts, f_c, euler, residuals)`` at m sample states (the engine's)."""

Tables = tuple[np.ndarray, np.ndarray, np.ndarray]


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

    Attributes
    ----------
    max_res : (4,) array
        Worst residuals recorded so far (position m, angle rad, their rates).
    writer : StreamWriter or None
    """

    def __init__(
        self, n_modules: int, n_thrusters: tuple[int, ...], block: int, writer: StreamWriter | None
    ) -> None:
        self.samples = SampleBuffer(n_modules, int(sum(n_thrusters)), block)
        self.layout = row_layout(n_thrusters)
        self.blocks: list[Tables] = []
        self.max_res = np.zeros(4)
        self.writer = writer
        self.n = n_modules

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
        layout = self.layout
        data = np.empty((m, layout["ncols"]))
        data[:, 0] = t
        data[:, layout["pose"]] = X.reshape(m, n, 13)[..., 0:7].reshape(m, -1)
        data[:, layout["euler"]] = EUL
        data[:, layout["vel"]] = X.reshape(m, n, 13)[..., 7:13].reshape(m, -1)
        if TH.shape[1]:
            on = mask[:, layout["thr_module"]]
            data[:, layout["pwm"]] = np.where(on, U, np.nan)
            data[:, layout["thrust"]] = np.where(on, TH, np.nan)
        self.max_res = np.maximum(self.max_res, res.max(axis=0))
        blocks = (data, np.concatenate([t[:, None], res], axis=1), np.concatenate([t[:, None], FC], axis=1))
        if self.writer is not None:
            self.writer.append(blocks)
        else:
            self.blocks.append(blocks)

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, Path | None]:
        """The rows so far (flush first): trajectory, residuals, forces, the row count and the streamed folder.

        Streamed runs give their last rows only (the files hold the rest).
        """
        if self.writer is not None:
            self.writer.flush()
            data, residuals, forces = self.writer.last
            return data, residuals, forces, self.writer.rows, self.writer.folder
        data, residuals, forces = (np.vstack([b[j] for b in self.blocks]) for j in range(3))
        self.blocks = [(data, residuals, forces)]
        return data, residuals, forces, data.shape[0], None

    def close(self) -> None:
        """Close the streamed files (no-op in memory)."""
        if self.writer is not None:
            self.writer.close()
