"""A one-argument, one-result CasADi function evaluated in place on NumPy buffers (issue 17)."""

from __future__ import annotations

from typing import Any

import numpy as np


class BufferedCall:
    """A one-argument, one-result CasADi function evaluated in place on NumPy buffers.

    ``Function.buffer`` binds the argument and the result to fixed float64 arrays, so a call converts nothing:
    on the docking agents' local problem (276 variables) this saves about 0.5 ms of the 2.5 ms of a
    real-time-iteration solve against ``f(z).full()`` (measured, issue 17), with bit-identical results.

    Parameters
    ----------
    function : casadi.Function
        Dense column-vector input and output.
    """

    def __init__(self, function: Any) -> None:
        self.function = function
        self._z = np.zeros(int(function.nnz_in(0)))
        self._out = np.zeros(int(function.nnz_out(0)))
        self._buffer, self._eval = function.buffer()
        self._buffer.set_arg(0, self._z.data)
        self._buffer.set_res(0, self._out.data)

    def fill(self, *parts: np.ndarray) -> None:
        """Write the argument as the concatenation of ``parts`` (1-D, their sizes summing to the input's)."""
        i = 0
        for part in parts:
            self._z[i : i + part.size] = part
            i += part.size

    def call(self) -> np.ndarray:
        """Evaluate on the current argument; a copy of the result."""
        self._eval()
        return self._out.copy()

    def stats(self) -> dict[str, Any]:
        """Statistics of the last evaluation (``Function.stats``)."""
        return dict(self._buffer.stats())
