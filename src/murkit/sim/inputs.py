"""Inputs of a simulation: constant body wrenches and PWM commands per thruster (constant or a time table).

Commands are held values; the simulator turns PWM into thrust through the propulsion chain at every
integrator stage (thrust depends on the inflow, hence on the velocity).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from murkit.errors import ScenarioError

INTERPOLATIONS = ("hold", "linear")


@dataclass(frozen=True, kw_only=True, slots=True)
class ModuleInput:
    """What drives one module.

    Attributes
    ----------
    wrench : (6,) array
        Constant external body wrench ``[X, Y, Z, K, M, N]`` in {b}, N and N m.
    pwm_times : (k,) array or None
        Times of the PWM table, s (strictly increasing); ``None`` with ``pwm_values`` of one row = constant.
    pwm_values : (k, n_thrusters) array or None
        PWM per thruster, us.
    interpolation : str
        ``"hold"`` (zero-order hold, the default) or ``"linear"`` between table rows.
    """

    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    pwm_times: np.ndarray | None = None
    pwm_values: np.ndarray | None = None
    interpolation: str = "hold"

    def __post_init__(self) -> None:
        w = np.array(self.wrench, dtype=float).reshape(-1)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ScenarioError("'wrench' must be 6 finite numbers [X, Y, Z, K, M, N]", key="wrench")
        object.__setattr__(self, "wrench", w)
        if self.interpolation not in INTERPOLATIONS:
            raise ScenarioError(f"'interpolation' must be one of {INTERPOLATIONS}", key="interpolation")
        if self.pwm_values is not None:
            vals = np.atleast_2d(np.array(self.pwm_values, dtype=float))
            if not np.all(np.isfinite(vals)):
                raise ScenarioError("PWM values must be finite", key="pwm")
            object.__setattr__(self, "pwm_values", vals)
            if self.pwm_times is not None:
                ts = np.array(self.pwm_times, dtype=float).reshape(-1)
                if ts.shape[0] != vals.shape[0]:
                    raise ScenarioError("PWM table: as many times as rows are needed", key="pwm.table")
                if np.any(np.diff(ts) <= 0.0) or not np.all(np.isfinite(ts)):
                    raise ScenarioError(
                        "PWM table times must be finite and strictly increasing", key="pwm.table"
                    )
                object.__setattr__(self, "pwm_times", ts)

    @property
    def n_pwm(self) -> int:
        """Number of PWM channels (0 when driven by a wrench only)."""
        return 0 if self.pwm_values is None else int(self.pwm_values.shape[1])

    def pwm_at(self, t: float) -> np.ndarray | None:
        """PWM commands at time ``t`` (us), or None.

        Parameters
        ----------
        t : float
            Simulation time, s.

        Returns
        -------
        (n_thrusters,) array or None
            PWM per thruster, us: the single row of a constant command (or the first row when there are no
            table times); with ``"hold"`` the last table row at or before ``t`` (1500 us, neutral, before the
            first time); with ``"linear"`` interpolated between rows (the first and last row held outside the
            table). None when the module has no PWM commands.
        """
        if self.pwm_values is None:
            return None
        if self.pwm_times is None or self.pwm_values.shape[0] == 1:
            return np.asarray(self.pwm_values[0])
        ts = self.pwm_times
        if self.interpolation == "linear":
            return np.array(
                [np.interp(t, ts, self.pwm_values[:, j]) for j in range(self.pwm_values.shape[1])]
            )
        i = int(np.searchsorted(ts, t, side="right")) - 1
        if i < 0:
            return np.full(self.pwm_values.shape[1], 1500.0)
        return np.asarray(self.pwm_values[i])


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
