"""The row layout of a run's result files (spec 00, "Result folder"): their names, columns and column indices.

``trajectory.csv`` has ``t``, the module fields of :data:`murkit.results.MODULE_FIELDS` per module
(:func:`murkit.results.module_columns`), then PWM and thrust per thruster; ``residuals.csv`` the worst weld
residuals; ``constraint_forces.csv`` the constraint wrench on each module. :class:`RowLayout` gives the column
indices the recorder fills.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.results import MODULE_FIELDS, module_columns

RESIDUAL_COLUMNS = ("t", "position_m", "angle_rad", "position_rate_m_s", "angle_rate_rad_s")
RESULT_FILES = ("trajectory.csv", "residuals.csv", "constraint_forces.csv")
"""The files of a run's rows (:meth:`Trajectory.write`; a streaming simulation writes them while it runs)."""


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
        cols.extend(module_columns(name))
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


def result_headers(module_names: Sequence[str], thruster_counts: Sequence[int]) -> tuple[list[str], ...]:
    """The headers of the three :data:`RESULT_FILES`, in that order.

    Parameters
    ----------
    module_names, thruster_counts : see :func:`trajectory_columns`
    """
    return (
        trajectory_columns(module_names, thruster_counts),
        list(RESIDUAL_COLUMNS),
        constraint_force_columns(module_names),
    )


@dataclass(frozen=True, slots=True)
class RowLayout:
    """Column indices of ``trajectory.csv`` rows (the order of :func:`trajectory_columns`).

    Attributes
    ----------
    ncols : int
    pose, euler, vel : (7n,), (3n,), (6n,) int arrays
        Columns of ``[x y z qw qx qy qz]``, ``[roll pitch yaw]`` and ``[u v w p q r]`` of every module.
    pwm, thrust : (n_thr,) int arrays
        Columns of each thruster's PWM and thrust.
    thr_module : (n_thr,) int array
        The module index of each thruster.
    """

    ncols: int
    pose: np.ndarray
    euler: np.ndarray
    vel: np.ndarray
    pwm: np.ndarray
    thrust: np.ndarray
    thr_module: np.ndarray

    @classmethod
    def of(cls, n_thr: Sequence[int]) -> RowLayout:
        """The layout of modules with ``n_thr`` thrusters each (in state order).

        Parameters
        ----------
        n_thr : sequence of int
        """
        n, per = len(n_thr), len(MODULE_FIELDS)
        base = 1 + per * np.arange(n)[:, None]
        pwm: list[int] = []
        thrust: list[int] = []
        thr_module: list[int] = []
        col = 1 + per * n
        for i, k in enumerate(n_thr):
            pwm.extend(range(col, col + k))
            thrust.extend(range(col + k, col + 2 * k))
            thr_module.extend([i] * k)
            col += 2 * k
        return cls(
            ncols=col,
            pose=(base + np.arange(7)).reshape(-1),
            euler=(base + 7 + np.arange(3)).reshape(-1),
            vel=(base + 10 + np.arange(6)).reshape(-1),
            pwm=np.array(pwm, dtype=int),
            thrust=np.array(thrust, dtype=int),
            thr_module=np.array(thr_module, dtype=int),
        )

    def rows(
        self, t: np.ndarray, X: np.ndarray, euler: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Rows with ``t``, every module's pose, Euler angles and velocity (thruster columns unset).

        The module columns are written through one (m, n, 16) view of the rows (the fields of
        :data:`murkit.results.MODULE_FIELDS` are contiguous per module), three slice copies in all.

        Parameters
        ----------
        t : (m,) array
            Sample times, s.
        X : (m, n, 13) array
            States ``[p_n (m), q (scalar first), v_b (m/s), w_b (rad/s)]`` of the n modules.
        euler : (m, n, 3) array
            Roll, pitch, yaw of each module, rad.
        out : (m, ncols) C-contiguous float64 array, optional
            Where to write the rows (e.g. the next rows of :class:`murkit.sim.row_tables.RowTables`); new
            rows when omitted.

        Returns
        -------
        (m, ncols) array
            ``out`` when given.
        """
        m, n = X.shape[0], X.shape[1]
        per = len(MODULE_FIELDS)
        data = np.empty((m, self.ncols)) if out is None else out
        data[:, 0] = t
        if m == 0 or n == 0:
            return data
        item = data.itemsize
        strides = (data.strides[0], per * item, item)  # (row, module, field), from column 1 of row 0
        modules: np.ndarray = np.ndarray(
            (m, n, per), dtype=data.dtype, buffer=data, offset=item, strides=strides
        )
        modules[:, :, 0:7] = X[:, :, 0:7]
        modules[:, :, 7:10] = euler
        modules[:, :, 10:16] = X[:, :, 7:13]
        return data

    def fill_thrusters(self, data: np.ndarray, mask: np.ndarray, pwm: np.ndarray, thrust: np.ndarray) -> None:
        """Write the PWM and thrust columns of ``data``: the values of commanded modules, NaN elsewhere.

        Parameters
        ----------
        data : (m, ncols) array
            Rows (:meth:`rows`), written in place.
        mask : (m, n) bool array
            Modules whose PWM is commanded at each sample.
        pwm : (m, n_thr) array
            PWM of every thruster, us.
        thrust : (m, n_thr) array
            Thrust of every thruster, N.
        """
        if not mask.any():  # no module commanded: every thruster column is NaN
            data[:, self.pwm[0] :] = np.nan
            return
        on = mask[:, self.thr_module]
        data[:, self.pwm] = np.where(on, pwm, np.nan)
        data[:, self.thrust] = np.where(on, thrust, np.nan)
