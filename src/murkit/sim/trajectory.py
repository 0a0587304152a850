"""The immutable result of a simulation run and its files (spec 00, "Result folder"; columns in :mod:`murkit.sim.rows`)."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.results import write_table
from murkit.results.parquet import table_file
from murkit.sim.rows import RESIDUAL_COLUMNS, RESULT_FILES, constraint_force_columns, trajectory_columns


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
                    source = table_file(src / name)  # trajectory.parquet, ... of a Parquet run
                    shutil.copyfile(source, dst.with_suffix(source.suffix))
            return paths
        write_table(paths[0], self.columns(), self.data)
        write_table(paths[1], list(RESIDUAL_COLUMNS), self.residuals)
        write_table(paths[2], constraint_force_columns(self.module_names), self.constraint_forces)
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
            "events": [
                {"t": e["t"], "type": e["type"], "between": list(e["between"])} if "between" in e else dict(e)
                for e in self.events
            ],
        }
