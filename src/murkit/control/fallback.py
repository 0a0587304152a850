"""Inputs of a receding-horizon controller after failed solves (issue 5, "Robustness")."""

from __future__ import annotations

import enum

import numpy as np


class Fallback(enum.Enum):
    """Which input a controller applied."""

    NONE = "none"
    """The input of a successful solve."""
    SHIFTED = "shifted"
    """The next input of the last successful plan (the plan shifted by the samples since)."""
    ZERO = "zero"
    """Zero input: no successful plan left."""


class PlanFallback:
    """Inputs after failed solves: the last successful plan shifted, then zero (issue 5, "Robustness").

    Parameters
    ----------
    nu : int
        Input size.
    """

    def __init__(self, nu: int) -> None:
        self._nu = nu
        self._plan: np.ndarray | None = None
        self._age = 0

    def accept(self, u_plan: np.ndarray) -> np.ndarray:
        """Store a successful plan ``(N, nu)`` made at this sample and return its first input."""
        self._plan = np.array(u_plan, dtype=float)
        self._age = 0
        return np.array(self._plan[0])

    def next(self) -> tuple[np.ndarray, Fallback]:
        """Input for a sample without a successful solve, and which fallback it is."""
        self._age += 1
        if self._plan is not None and self._age < self._plan.shape[0]:
            return np.array(self._plan[self._age]), Fallback.SHIFTED
        return np.zeros(self._nu), Fallback.ZERO
