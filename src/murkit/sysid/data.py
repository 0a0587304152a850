"""CSV readers of tank-experiment data (spec 03, "the same code must accept a user's CSV files").

Every file is UTF-8 text (a leading byte-order mark, as Excel's "CSV UTF-8" writes, is dropped), comma
separated, with one header row of column names; lines starting with ``#`` are comments; every other row has
exactly as many fields as the header (a decimal comma would shift the columns); columns not listed here are
ignored. SI units, except where a name carries a unit suffix (``_deg`` degrees, ``_us`` microseconds). An
optional integer column ``run`` splits one file into several runs (each run's rows contiguous or not; each run
sorted by time as given). Errors are :class:`murkit.errors.DataError` naming the file and the column (missing
column, empty or non-numeric cell, NaN, time not strictly increasing, non-uniform sampling, too few samples),
or the file alone (not a regular file -- a folder, a device, a FIFO --, larger than :data:`MAX_FILE_BYTES`,
not UTF-8, broken CSV quoting, a cell over the CSV field limit, a row with the wrong number of fields).

Towing-tank run (:func:`read_tow_runs`)
    ``t`` time, s; ``speed`` measured carriage speed, m/s (rad/s on a rotating rig, e.g. pitch); the force as
    either ``f_m1``, ``f_m2`` (load cells, N), ``f_m3`` (strain gauge on the wire, N) and ``phi_deg`` (wire
    angle, degrees) -- combined as ``f_D = f_m1 + f_m2 - f_m3 cos(phi)`` -- or ``f_total`` (already combined,
    N or N m), drag counted positive. Runs with thrusters engaged add ``pwm_us`` (command of every engaged
    thruster, us) and optionally ``rpm`` (measured shaft speed, rev/min).
Bollard pull (:func:`read_bollard_runs`)
    ``t`` s; ``pwm_us`` us; ``thrust`` N (signed, negative in reverse); optional ``rpm`` rev/min.
Free decay (:func:`read_decay_runs`)
    ``t`` s; ``roll`` rad or ``roll_deg`` degrees: the roll of the upright hull (hull A of the free-decay rig,
    :mod:`murkit.sysid.decay_rig`), the first sample at the release (at rest); optional ``roll0`` rad or
    ``roll0_deg`` degrees: the release angle, one value repeated on every row of a run (default: the first
    roll sample).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.errors import DataError
from murkit.formats.yaml_io import check_regular_file
from murkit.sysid.bookkeeping import total_force

MIN_SAMPLES = 20
"""Fewest samples a run may have (a plateau, a filter and a variance need some)."""
SAMPLING_JITTER = 0.5
"""Largest allowed ``|dt - median(dt)| / median(dt)``: the filters assume uniform sampling."""
MAX_FILE_BYTES = 1 << 30
"""Largest data file accepted, bytes (1 GiB: hours of tank data at 1 kHz; split anything larger)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Table:
    """Numeric columns of one CSV file.

    Attributes
    ----------
    file : str
        Path as given.
    columns : dict of str to (n,) array
        Values by column name.
    lines : (n,) int array
        File line number (1-based) of each row, for messages.
    """

    file: str
    columns: dict[str, np.ndarray]
    lines: np.ndarray


def _rows(path: str | os.PathLike[str]) -> tuple[str, list[tuple[int, list[str]]]]:
    """The file's non-comment, non-empty rows as (line number, fields), refusing what cannot be read as CSV."""
    file = str(path)
    check_regular_file(
        path, file=file, max_bytes=MAX_FILE_BYTES, error=DataError, what="CSV file", missing="file not found"
    )
    rows: list[tuple[int, list[str]]] = []
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh)
            for row in reader:
                if row and not row[0].lstrip().startswith("#"):
                    rows.append((reader.line_num, row))
    except UnicodeDecodeError as err:
        raise DataError(
            f"file is not UTF-8 text (binary data, or another encoding?) at byte {err.start}", file=file
        ) from None
    except csv.Error as err:  # a cell over the field limit, a NUL byte, broken quoting
        raise DataError(f"not a readable CSV file: {err}", file=file) from None
    except OSError as err:
        raise DataError(f"cannot read the file: {err.strerror or err}", file=file) from None
    return file, rows


def read_table(path: str | os.PathLike[str], required: Sequence[str], optional: Sequence[str] = ()) -> Table:
    """Read the named columns of a CSV file and check every cell is a finite number.

    Parameters
    ----------
    path : path-like
        The file.
    required : sequence of str
        Columns that must be present.
    optional : sequence of str
        Columns read when present.

    Returns
    -------
    Table

    Raises
    ------
    DataError
        Unreadable file (module docstring), missing or duplicated column, a row with another number of fields
        than the header, empty or non-numeric cell, NaN or infinity.
    """
    return _table(*_rows(path), required, optional)


def _table(
    file: str, rows: list[tuple[int, list[str]]], required: Sequence[str], optional: Sequence[str]
) -> Table:
    if not rows:
        raise DataError("file is empty (no header row)", file=file)
    header = [h.strip() for h in rows[0][1]]
    for name in header:
        if header.count(name) > 1:
            raise DataError(f"column '{name}' appears more than once in the header", file=file, key=name)
    for name in required:
        if name not in header:
            raise DataError(f"missing column '{name}' (header has: {', '.join(header)})", file=file, key=name)
    wanted = [c for c in (*required, *optional) if c in header]
    index = {c: header.index(c) for c in wanted}
    body = rows[1:]
    values = {c: np.empty(len(body)) for c in wanted}
    lines = np.array([line for line, _ in body], dtype=int)
    for k, (line, row) in enumerate(body):
        if len(row) != len(header):
            raise DataError(
                f"line {line} has {len(row)} fields but the header has {len(header)} (a decimal comma, or a "
                "missing or extra separator?)",
                file=file,
            )
        for c in wanted:
            cell = row[index[c]].strip()
            if cell == "":
                raise DataError(f"empty cell at line {line}", file=file, key=c)
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"'{cell[:40]}' at line {line} is not a number", file=file, key=c) from None
            if not math.isfinite(v):
                raise DataError(
                    f"{cell[:40]} at line {line}: NaN or infinite values are not allowed", file=file, key=c
                )
            values[c][k] = v
    return Table(file=file, columns=values, lines=lines)


def _split_runs(table: Table) -> list[tuple[str, np.ndarray]]:
    """Row indices of each run (``run`` column, or the whole file), labels ``file#run``."""
    n = table.lines.size
    if "run" not in table.columns:
        return [(table.file, np.arange(n))]
    run = table.columns["run"]
    if np.any(run != np.round(run)):
        bad = int(np.flatnonzero(run != np.round(run))[0])
        raise DataError(f"run labels must be integers (line {table.lines[bad]})", file=table.file, key="run")
    out = []
    _, first = np.unique(run, return_index=True)
    for value in run[np.sort(first)]:
        out.append((f"{table.file}#{int(value)}", np.flatnonzero(run == value)))
    return out


def _check_time(table: Table, rows: np.ndarray, label: str) -> np.ndarray:
    t = table.columns["t"][rows]
    if rows.size < MIN_SAMPLES:
        raise DataError(
            f"run '{label}' has {rows.size} samples; at least {MIN_SAMPLES} are needed",
            file=table.file,
            key="t",
        )
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        bad = int(np.flatnonzero(dt <= 0.0)[0]) + 1
        raise DataError(
            f"time is not strictly increasing at line {table.lines[rows[bad]]} (run '{label}')",
            file=table.file,
            key="t",
        )
    med = float(np.median(dt))
    if np.max(np.abs(dt - med)) > SAMPLING_JITTER * med:
        bad = int(np.argmax(np.abs(dt - med))) + 1
        raise DataError(
            f"sampling is not uniform at line {table.lines[rows[bad]]} (step {dt[bad - 1]:.4g} s, median "
            f"{med:.4g} s; run '{label}'): resample the data first",
            file=table.file,
            key="t",
        )
    return np.asarray(t)


@dataclass(frozen=True, kw_only=True, slots=True)
class TowRun:
    """One towing-tank run.

    Attributes
    ----------
    label : str
        ``file`` or ``file#run``.
    file : str
        Source file.
    t : (n,) array
        Time, s.
    speed : (n,) array
        Carriage speed, m/s (rad/s on a rotating rig).
    force : (n,) array
        Total measured force ``f_D`` (drag positive), N (N m on a rotating rig).
    pwm_us : (n,) array or None
        Thruster command, us.
    rpm : (n,) array or None
        Shaft speed, rev/min.
    force_columns : tuple of str
        The file's columns the force was made from (for messages; empty when not read from a file).
    """

    label: str
    file: str
    t: np.ndarray
    speed: np.ndarray
    force: np.ndarray
    pwm_us: np.ndarray | None = None
    rpm: np.ndarray | None = None
    force_columns: tuple[str, ...] = ()


def read_tow_runs(path: str | os.PathLike[str], *, require_pwm: bool = False) -> list[TowRun]:
    """Read a towing-tank CSV file (module docstring) into runs.

    Parameters
    ----------
    path : path-like
    require_pwm : bool
        Thruster runs: the ``pwm_us`` column is required.

    Returns
    -------
    list of TowRun

    Raises
    ------
    DataError
    """
    file, raw_rows = _rows(path)
    header = [h.strip() for h in raw_rows[0][1]] if raw_rows else []
    combined = "f_total" in header
    force_cols = ["f_total"] if combined else ["f_m1", "f_m2", "f_m3", "phi_deg"]
    required = ["t", "speed", *force_cols] + (["pwm_us"] if require_pwm else [])
    optional = ["run", "rpm"] + ([] if require_pwm else ["pwm_us"])
    table = _table(file, raw_rows, required, optional)
    c = table.columns
    if combined:
        force = c["f_total"]
    else:
        if np.any(np.abs(c["phi_deg"]) >= 90.0):
            bad = int(np.flatnonzero(np.abs(c["phi_deg"]) >= 90.0)[0])
            raise DataError(
                f"wire angle must be below 90 degrees in magnitude (line {table.lines[bad]})",
                file=file,
                key="phi_deg",
            )
        force = total_force(c["f_m1"], c["f_m2"], c["f_m3"], np.deg2rad(c["phi_deg"]))
    runs = []
    for label, rows in _split_runs(table):
        t = _check_time(table, rows, label)
        runs.append(
            TowRun(
                label=label,
                file=file,
                t=t,
                speed=c["speed"][rows],
                force=force[rows],
                pwm_us=c["pwm_us"][rows] if "pwm_us" in c else None,
                rpm=c["rpm"][rows] if "rpm" in c else None,
                force_columns=tuple(force_cols[:3]),
            )
        )
    return runs


@dataclass(frozen=True, kw_only=True, slots=True)
class BollardRun:
    """A bollard-pull record (usually a PWM staircase).

    Attributes
    ----------
    label, file : str
    t : (n,) array
        Time, s.
    pwm_us : (n,) array
        Command, us.
    thrust : (n,) array
        Thrust, N.
    rpm : (n,) array or None
        Shaft speed, rev/min.
    """

    label: str
    file: str
    t: np.ndarray
    pwm_us: np.ndarray
    thrust: np.ndarray
    rpm: np.ndarray | None = None


def read_bollard_runs(path: str | os.PathLike[str]) -> list[BollardRun]:
    """Read a bollard-pull CSV file (module docstring).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of BollardRun

    Raises
    ------
    DataError
    """
    table = read_table(path, ["t", "pwm_us", "thrust"], ["run", "rpm"])
    c = table.columns
    out = []
    for label, rows in _split_runs(table):
        t = _check_time(table, rows, label)
        out.append(
            BollardRun(
                label=label,
                file=table.file,
                t=t,
                pwm_us=c["pwm_us"][rows],
                thrust=c["thrust"][rows],
                rpm=c["rpm"][rows] if "rpm" in c else None,
            )
        )
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class DecayRun:
    """A free-decay roll record.

    Attributes
    ----------
    label, file : str
    t : (n,) array
        Time, s (``t[0]`` the release).
    roll : (n,) array
        Roll angle, rad.
    roll0 : float or None
        Release angle given by the file, rad.
    """

    label: str
    file: str
    t: np.ndarray
    roll: np.ndarray
    roll0: float | None = None

    @property
    def release_roll(self) -> float:
        """Release angle, rad: :attr:`roll0`, else the first roll sample."""
        return float(self.roll[0]) if self.roll0 is None else float(self.roll0)


def _angle_column(table: Table, name: str) -> np.ndarray | None:
    """Column ``name`` (rad) or ``name_deg`` (degrees, converted) of a table, or None."""
    if name in table.columns and f"{name}_deg" in table.columns:
        raise DataError(f"give '{name}' (rad) or '{name}_deg' (degrees), not both", file=table.file, key=name)
    if name in table.columns:
        return table.columns[name]
    if f"{name}_deg" in table.columns:
        return np.asarray(np.deg2rad(table.columns[f"{name}_deg"]))
    return None


def read_decay_runs(path: str | os.PathLike[str]) -> list[DecayRun]:
    """Read a free-decay CSV file (module docstring): ``t``, ``roll`` or ``roll_deg``, optional ``roll0``.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of DecayRun

    Raises
    ------
    DataError
        Besides the common defects: no roll column, or a release angle that changes within a run.
    """
    file = str(path)
    table = read_table(path, ["t"], ["run", "roll", "roll_deg", "roll0", "roll0_deg"])
    roll_all = _angle_column(table, "roll")
    if roll_all is None:
        raise DataError("missing column 'roll' (rad) or 'roll_deg' (degrees)", file=file, key="roll")
    roll0_all = _angle_column(table, "roll0")
    roll0_key = "roll0" if "roll0" in table.columns else "roll0_deg"
    out = []
    for label, rows in _split_runs(table):
        t = _check_time(table, rows, label)
        roll0 = None
        if roll0_all is not None:
            values = roll0_all[rows]
            if np.any(values != values[0]):
                bad = int(np.flatnonzero(values != values[0])[0])
                raise DataError(
                    f"the release angle must be one value per run; it changes at line "
                    f"{table.lines[rows[bad]]} (run '{label}')",
                    file=file,
                    key=roll0_key,
                )
            roll0 = float(values[0])
        out.append(DecayRun(label=label, file=file, t=t, roll=roll_all[rows], roll0=roll0))
    return out


KGF_TO_N = 9.80665
"""One kilogram-force in newtons (standard gravity; manufacturers' tables give thrust in kgf)."""
STEADY_POINT_COLUMNS: tuple[str, ...] = ("pwm_us", "thrust", "thrust_kgf", "rpm", "voltage_V", "current_A")
"""Columns of a steady-point table (:func:`read_steady_points`)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SteadyPoints:
    """A steady-point thruster table: one row per steady operating point (e.g. a manufacturer's table).

    Attributes
    ----------
    file : str
        Source file.
    pwm_us : (n,) array
        Command, us.
    thrust : (n,) array
        Steady thrust, N (signed: negative in reverse; converted from ``thrust_kgf`` where given so).
    thrust_column : str
        ``"thrust"`` or ``"thrust_kgf"`` (for messages).
    rpm : (n,) array or None
        Shaft speed, rev/min (magnitude or signed).
    voltage_V : (n,) array or None
        Supply voltage, V.
    current_A : (n,) array or None
        Current drawn, A.
    lines : (n,) int array
        File line of each row.
    """

    file: str
    pwm_us: np.ndarray
    thrust: np.ndarray
    thrust_column: str
    rpm: np.ndarray | None
    voltage_V: np.ndarray | None
    current_A: np.ndarray | None
    lines: np.ndarray


def is_steady_point_table(path: str | os.PathLike[str]) -> bool:
    """Whether a thruster CSV file is a steady-point table (no ``t`` column) rather than a time series."""
    _, rows = _rows(path)
    return bool(rows) and "t" not in [h.strip() for h in rows[0][1]]


def read_steady_points(path: str | os.PathLike[str]) -> SteadyPoints:
    """Read a steady-point thruster table.

    Columns: ``pwm_us`` (us), and ``thrust`` (N) or ``thrust_kgf`` (kilogram-force, converted with
    :data:`KGF_TO_N`), signed (negative in reverse); optional ``rpm`` (rev/min), ``voltage_V`` (V, > 0),
    ``current_A`` (A, >= 0). One row per steady point; the order does not matter.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    SteadyPoints

    Raises
    ------
    DataError
        Besides the common defects (module docstring): both or neither thrust column, a PWM outside
        500..2500 us (not microseconds?), a voltage that is not positive, a negative current, fewer than 4 rows.
    """
    file, rows = _rows(path)
    header = [h.strip() for h in rows[0][1]] if rows else []
    has_n, has_kgf = "thrust" in header, "thrust_kgf" in header
    if has_n == has_kgf:
        raise DataError(
            "give the thrust as exactly one of 'thrust' (N) or 'thrust_kgf' (kilogram-force)"
            + (" (both are present)" if has_n else f" (header has: {', '.join(header)})"),
            file=file,
            key="thrust_kgf" if has_kgf else "thrust",
        )
    column = "thrust" if has_n else "thrust_kgf"
    table = _table(file, rows, ["pwm_us", column], ["rpm", "voltage_V", "current_A"])
    c = table.columns
    if table.lines.size < 4:
        raise DataError(
            f"{table.lines.size} rows; a thruster table needs at least 4", file=file, key="pwm_us"
        )
    checks = (
        ("pwm_us", 500.0, 2500.0, "a PWM in microseconds (500..2500)"),
        ("voltage_V", 1e-9, np.inf, "a positive voltage"),
        ("current_A", 0.0, np.inf, "a current >= 0"),
    )
    for name, lo, hi, what in checks:
        ok = (c[name] >= lo) & (c[name] <= hi) if name in c else None
        if ok is not None and not np.all(ok):
            bad = int(np.flatnonzero(~ok)[0])
            raise DataError(f"{c[name][bad]:g} at line {table.lines[bad]} is not {what}", file=file, key=name)
    scale = 1.0 if has_n else KGF_TO_N
    return SteadyPoints(
        file=file,
        pwm_us=c["pwm_us"],
        thrust=c[column] * scale,
        thrust_column=column,
        rpm=c.get("rpm"),
        voltage_V=c.get("voltage_V"),
        current_A=c.get("current_A"),
        lines=table.lines,
    )
