"""Inputs of a simulation: body wrenches, PWM per thruster and supply voltage (constants or time tables).

Commands are held values; the simulator turns PWM into thrust through the propulsion chain at every
integrator stage (thrust depends on the inflow, hence on the velocity). :class:`ModuleInput` is what drives
one module, :class:`HeldInputs` what a running simulation holds for all of them (tables evaluated in blocks by
:func:`table_rows`). The supply voltage of a module with a voltage-dependent thrust map is an input like its
PWM: sampled at the start of each step and held over it, packed after the PWM of all thrusters
(:meth:`HeldInputs.command_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from murkit.errors import ScenarioError
from murkit.propulsion.params import ThrusterParams, pwm_limits, pwm_range_text
from murkit.propulsion.supply import nominal_voltage, voltage_dependent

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
    voltage_times : (k,) array or None
        Times of the supply-voltage table, s (strictly increasing); ``None`` with one value = constant.
    voltage_values : (k,) array or None
        Supply (battery) voltage of the module, V, linearly interpolated between the table's times and held
        outside them; None: the nominal voltage of its thrust maps (:func:`murkit.propulsion.supply.nominal_voltage`).
    """

    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    pwm_times: np.ndarray | None = None
    pwm_values: np.ndarray | None = None
    interpolation: str = "hold"
    voltage_times: np.ndarray | None = None
    voltage_values: np.ndarray | None = None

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
        self._check_voltage()

    def _check_voltage(self) -> None:
        """Refuse a supply-voltage table that is not positive, finite and in increasing time."""
        if self.voltage_values is None:
            if self.voltage_times is not None:
                raise ScenarioError("voltage table times without values", key="battery_voltage")
            return
        vals = np.array(self.voltage_values, dtype=float).reshape(-1)
        if vals.size == 0 or not np.all(np.isfinite(vals)) or np.any(vals <= 0.0):
            raise ScenarioError("battery voltages must be positive finite numbers (V)", key="battery_voltage")
        object.__setattr__(self, "voltage_values", vals)
        if self.voltage_times is None:
            if vals.size != 1:
                raise ScenarioError(
                    "a battery voltage table needs a time for each voltage", key="battery_voltage"
                )
            return
        ts = np.array(self.voltage_times, dtype=float).reshape(-1)
        if ts.shape != vals.shape:
            raise ScenarioError(
                "battery voltage table: as many times as voltages are needed", key="battery_voltage"
            )
        if not np.all(np.isfinite(ts)) or np.any(np.diff(ts) <= 0.0):
            raise ScenarioError(
                "battery voltage table times must be finite and strictly increasing", key="battery_voltage"
            )
        object.__setattr__(self, "voltage_times", ts)

    def voltage_rows(self, times: np.ndarray) -> np.ndarray | None:
        """Supply voltage at each of ``times``, V: the constant, or the table linearly interpolated.

        Parameters
        ----------
        times : (m,) array
            Simulation times, s.

        Returns
        -------
        (m,) array or None
            Voltage per time, V (the first and last table values held outside the table); None when the
            input sets no voltage.
        """
        if self.voltage_values is None:
            return None
        t = np.asarray(times, dtype=float)
        if self.voltage_times is None:
            return np.full(t.shape, float(self.voltage_values[0]))
        return np.asarray(np.interp(t, self.voltage_times, self.voltage_values), dtype=float)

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


def check_pwm_table(name: str, inp: ModuleInput, thrusters: tuple[ThrusterParams, ...]) -> None:
    """Refuse a PWM table with the wrong number of values or leaving the thrusters' range.

    Parameters
    ----------
    name : str
        Module name (for the message and the key ``inputs.<name>.pwm``).
    inp : ModuleInput
        Its input, with a PWM table.
    thrusters : tuple of ThrusterParams
        The module's thrusters.

    Raises
    ------
    ScenarioError
        For a wrong number of values or a value outside ``[pwm_min_us, pwm_max_us]`` of a thruster.
    """
    n_thr = len(thrusters)
    if inp.n_pwm != n_thr:
        raise ScenarioError(
            f"module '{name}' has {n_thr} thrusters but {inp.n_pwm} PWM values were given",
            key=f"inputs.{name}.pwm",
        )
    lo, hi = pwm_limits(thrusters)
    values = np.asarray(inp.pwm_values, dtype=float).reshape(-1, n_thr)
    if np.any(values < lo) or np.any(values > hi):
        raise ScenarioError(
            f"PWM inputs of module '{name}' leave its thrusters' range ({pwm_range_text(thrusters)}"
            "; the thrust maps hold only there)",
            key=f"inputs.{name}.pwm",
        )


class HeldInputs:
    """What a running simulation holds on its modules: external wrenches and PWM (held values or tables).

    Parameters
    ----------
    thrusters : sequence of tuples of ThrusterParams
        The thrusters of each module, in state order.

    Attributes
    ----------
    wrench : (n, 6) array
        External body wrench on each module in its {b}, N and N m.
    u_held : (n_thr,) array
        The held PWM of all thrusters, us (1500, neutral, where none is commanded).
    mask : (n,) bool array
        Modules whose PWM is commanded (held or by a table).
    tables : dict of int to ModuleInput
        Modules driven by a PWM table.
    u_off : (n + 1,) int array
        Offsets of each module's thrusters in the packed PWM.
    v_modules : tuple of int
        Modules with a voltage-dependent thrust map (:func:`murkit.propulsion.supply.voltage_dependent`): their
        supply voltages follow the PWM in the packed command row, in this order (column ``n_thr_total + k``).
    voltage_inputs : dict of int to ModuleInput
        Modules whose input sets a supply voltage (constant or a table); the others run at the nominal
        voltage of their maps.
    """

    def __init__(self, thrusters: Sequence[tuple[ThrusterParams, ...]]) -> None:
        n = len(thrusters)
        self.thrusters = tuple(thrusters)
        self.n_thr = tuple(len(t) for t in thrusters)
        self.u_off = np.concatenate([[0], np.cumsum(self.n_thr)]).astype(int)
        self.pwm_range = tuple(pwm_limits(t) for t in thrusters)
        self.wrench = np.zeros((n, 6))
        self.pwm: dict[int, np.ndarray] = {}
        self.tables: dict[int, ModuleInput] = {}
        self.u_held = np.full(int(self.u_off[-1]), 1500.0)
        self.mask = np.zeros(n, dtype=bool)
        self.v_modules = tuple(i for i, t in enumerate(thrusters) if voltage_dependent(t))
        self._v_nominal = {i: float(nominal_voltage(thrusters[i]) or 0.0) for i in self.v_modules}
        self.voltage_inputs: dict[int, ModuleInput] = {}

    @property
    def n_inputs(self) -> int:
        """Entries of the packed command row: the PWM of all thrusters, then the supply voltages."""
        return int(self.u_off[-1]) + len(self.v_modules)

    @property
    def varying(self) -> bool:
        """Whether the packed command changes without a call (a PWM or a supply-voltage table)."""
        return bool(self.tables) or any(inp.voltage_times is not None for inp in self.voltage_inputs.values())

    def voltage_rows(self, i: int, times: np.ndarray) -> np.ndarray:
        """Supply voltage of a module at each of ``times``, V (its input's, else its maps' nominal).

        Parameters
        ----------
        i : int
            Module index (state order).
        times : (m,) array
            Simulation times, s.

        Returns
        -------
        (m,) array
            Voltage, V (NaN for a module without a voltage-dependent map and without a voltage input).
        """
        inp = self.voltage_inputs.get(i)
        rows = None if inp is None else inp.voltage_rows(times)
        if rows is None:
            return np.full(np.asarray(times).shape, self._v_nominal.get(i, math.nan))
        return rows

    def voltages(self, t: float) -> dict[int, float]:
        """Supply voltage (V) of each module of :attr:`v_modules` at a time.

        Parameters
        ----------
        t : float
            Simulation time, s (the start of a step: the voltage is held over it).

        Returns
        -------
        dict of int to float
            Voltage per module index, V.
        """
        return {i: float(self.voltage_rows(i, np.array([t]))[0]) for i in self.v_modules}

    def command_rows(self, times: np.ndarray) -> np.ndarray:
        """Packed commands at each of ``times``: PWM of all thrusters, then the supply voltages.

        Parameters
        ----------
        times : (m,) array
            Simulation times, s.

        Returns
        -------
        (m, n_inputs) array
            PWM (us, module i's at ``u_off[i] : u_off[i + 1]``), then the voltage (V) of each module of
            :attr:`v_modules`.
        """
        times = np.asarray(times, dtype=float)
        U = self.pwm_rows(times) if self.tables else np.tile(self.u_held, (times.shape[0], 1))
        if not self.v_modules:
            return U
        V = np.stack([self.voltage_rows(i, times) for i in self.v_modules], axis=1)
        return np.concatenate([U, V], axis=1)

    def held_row(self) -> np.ndarray:
        """The packed command held while nothing varies (:attr:`varying` False): (:attr:`n_inputs`,)."""
        if not self.v_modules:
            return self.u_held
        return np.asarray(self.command_rows(np.zeros(1))[0])

    def use(self, i: int, name: str, inp: ModuleInput) -> None:
        """Take module ``i``'s :class:`ModuleInput` (its wrench and PWM table, checked by :func:`check_pwm_table`).

        Parameters
        ----------
        i : int
            Index of the module in state order.
        name : str
            Its name, for the error message and the key ``inputs.<name>.pwm``.
        inp : ModuleInput
            Its input: the constant body wrench (in its {b}, N and N m) replaces the held one; a PWM table,
            if any, drives the module from now on.

        Raises
        ------
        ScenarioError
            For a PWM table with the wrong number of values or leaving the thrusters' range.
        """
        self.wrench[i] = inp.wrench
        if inp.voltage_values is not None:
            self.voltage_inputs[i] = inp
        if inp.pwm_values is not None:
            check_pwm_table(name, inp, self.thrusters[i])
            self.tables[i] = inp
            self.mask[i] = True

    def hold_pwm(self, i: int, cmd: np.ndarray) -> int:
        """Hold PWM on module ``i`` from now on (replacing a table), clamped to its range; returns the clamped count.

        Parameters
        ----------
        i : int
            Module index.
        cmd : (n_thrusters,) array
            Finite PWM per thruster of the module, us.
        """
        lo, hi = self.pwm_range[i]
        clamped = np.clip(cmd, lo, hi)
        count = int(np.count_nonzero(clamped != cmd))
        self.tables.pop(i, None)
        self.pwm[i] = clamped
        self.u_held[self.u_off[i] : self.u_off[i + 1]] = clamped
        self.mask[i] = True
        return count

    def commands(self, t: float) -> dict[int, np.ndarray]:
        """The PWM per module index at time ``t`` (s), us (tables evaluated).

        Parameters
        ----------
        t : float
            Simulation time, s.

        Returns
        -------
        dict of int to (n_thrusters,) array
            PWM of each commanded module's thrusters, us: the held values, or its table at ``t``
            (:meth:`ModuleInput.pwm_at`). Modules without commands are absent.
        """
        cmds = dict(self.pwm)
        for i, table in self.tables.items():
            value = table.pwm_at(t)
            if value is not None:
                cmds[i] = value
        return cmds

    def pwm_rows(self, times: np.ndarray) -> np.ndarray:
        """Packed PWM at each of ``times`` (len(times), n_thr), us, with the tables evaluated.

        Parameters
        ----------
        times : (m,) array
            Simulation times, s.

        Returns
        -------
        (m, n_thr) array
            PWM of all thrusters (module i's at columns ``u_off[i] : u_off[i + 1]``), us: the held values
            (1500, neutral, where none is commanded), the table rows of the modules driven by a table.
        """
        U = np.tile(self.u_held, (times.shape[0], 1))
        for i, table in self.tables.items():
            U[:, self.u_off[i] : self.u_off[i + 1]] = table_rows(table, times)
        return U


def checked_values(
    name: str, values: Sequence[float] | np.ndarray, terms: Sequence[str], what: str
) -> tuple[np.ndarray, list[str]]:
    """A module's input vector as floats, and the names of its non-finite entries.

    Parameters
    ----------
    name : str
        Module name (for the message).
    values : array_like
        The input, one value per entry of ``terms``.
    terms : sequence of str
        The entries' names (e.g. ``X Y Z K M N`` of a wrench, ``pwm1 ...`` of the PWM commands).
    what : str
        What the input is, for the message (``"a wrench"``).

    Returns
    -------
    values : (len(terms),) ndarray
        The input as floats.
    bad : list of str
        The names of the non-finite entries (empty when every value is finite).

    Raises
    ------
    ScenarioError
        When the number of values is not ``len(terms)``.
    """
    v = np.array(values, dtype=float).reshape(-1)
    if v.shape != (len(terms),):
        raise ScenarioError(f"{what} on module '{name}' needs {len(terms)} values [{', '.join(terms)}]")
    return v, [terms[int(j)] for j in np.flatnonzero(~np.isfinite(v))]
