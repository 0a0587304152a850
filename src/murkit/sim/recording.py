"""Recording of a running simulation (spec 00, "Result folder").

Command tables evaluated in blocks, the row layout of ``trajectory.csv`` and the buffer of raw samples waiting
to become rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from murkit.sim.inputs import ModuleInput


def table_rows(inp: ModuleInput, times: np.ndarray) -> np.ndarray:
    """PWM of a command table at many times (len(times), n_pwm), us: :meth:`ModuleInput.pwm_at` vectorised.

    Parameters
    ----------
    inp : ModuleInput with a PWM table
    times : (m,) times, s
    """
    vals = inp.pwm_values
    assert vals is not None
    times = np.asarray(times, dtype=float)
    if inp.pwm_times is None or vals.shape[0] == 1:
        return np.tile(vals[0], (times.shape[0], 1))
    ts = inp.pwm_times
    if inp.interpolation == "linear":
        return np.stack([np.interp(times, ts, vals[:, j]) for j in range(vals.shape[1])], axis=1)
    idx = np.searchsorted(ts, times, side="right") - 1
    out = vals[np.maximum(idx, 0)].copy()
    out[idx < 0] = 1500.0
    return out


def row_layout(n_thr: Sequence[int]) -> dict[str, Any]:
    """Column indices of ``trajectory.csv`` rows (see :func:`~murkit.sim.trajectory.trajectory_columns`).

    Parameters
    ----------
    n_thr : thrusters per module, in state order
    """
    n = len(n_thr)
    base = 1 + 16 * np.arange(n)[:, None]
    pwm: list[int] = []
    thrust: list[int] = []
    thr_module: list[int] = []
    col = 1 + 16 * n
    for i, k in enumerate(n_thr):
        pwm.extend(range(col, col + k))
        thrust.extend(range(col + k, col + 2 * k))
        thr_module.extend([i] * k)
        col += 2 * k
    return {
        "ncols": col,
        "pose": (base + np.arange(7)).reshape(-1),
        "euler": (base + 7 + np.arange(3)).reshape(-1),
        "vel": (base + 10 + np.arange(6)).reshape(-1),
        "pwm": np.array(pwm, dtype=int),
        "thrust": np.array(thrust, dtype=int),
        "thr_module": np.array(thr_module, dtype=int),
    }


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
        """The buffered samples (copies), emptying the buffer."""
        c = self.count
        self.count = 0
        return tuple(a[:c].copy() for a in (self.t, self.X, self.W, self.U, self.mask))
