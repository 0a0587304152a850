"""Immutable simulation results and their files (spec 00, "Result folder")."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.results import MODULE_FIELDS, write_csv

RESIDUAL_COLUMNS = ("t", "position_m", "angle_rad", "position_rate_m_s", "angle_rate_rad_s")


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

    def columns(self) -> list[str]:
        """Column names of :attr:`data` (spec 00)."""
        cols = ["t"]
        for name in self.module_names:
            cols.extend(f"{name}.{f}" for f in MODULE_FIELDS)
        for name, k in zip(self.module_names, self.thruster_counts, strict=True):
            cols.extend(f"{name}.pwm{j + 1}" for j in range(k))
            cols.extend(f"{name}.thrust{j + 1}" for j in range(k))
        return cols

    @property
    def t(self) -> np.ndarray:
        """Output times, s."""
        return np.asarray(self.data[:, 0])

    def column(self, name: str) -> np.ndarray:
        """One column by name (e.g. ``"A.roll"``)."""
        return np.asarray(self.data[:, self.columns().index(name)])

    def states(self, module: str) -> np.ndarray:
        """(k, 13) states ``[p, q, v, w]`` of one module over time."""
        cols = self.columns()
        i0 = cols.index(f"{module}.x")
        pose = self.data[:, i0 : i0 + 7]
        vel = self.data[:, i0 + 10 : i0 + 16]
        return np.hstack([pose, vel])

    def write(self, out_dir: Path) -> list[Path]:
        """Write ``trajectory.csv``, ``residuals.csv`` and ``constraint_forces.csv`` into a folder."""
        paths = [out_dir / "trajectory.csv", out_dir / "residuals.csv", out_dir / "constraint_forces.csv"]
        write_csv(paths[0], self.columns(), self.data)
        write_csv(paths[1], list(RESIDUAL_COLUMNS), self.residuals)
        fc_cols = ["t"] + [f"{n}.fc_{c}" for n in self.module_names for c in ("X", "Y", "Z", "K", "M", "N")]
        write_csv(paths[2], fc_cols, self.constraint_forces)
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
