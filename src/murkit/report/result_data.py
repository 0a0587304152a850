"""Reading a result folder (spec 00, "Result folder") into validated arrays for figures, HTML and MCAP.

Every writer of :mod:`murkit.report` goes through :func:`load_result`, so a bad folder gives the same
:class:`~murkit.errors.DataError` (naming the file and key) whichever output was asked for.

Files read, when present: ``trajectory.csv``, ``summary.json``, ``bearings.csv`` (docking runs), ``control.csv``
(runs under the assembly controller) and, for sweeps, ``bands.csv`` and ``metrics.csv``. A folder needs ``trajectory.csv`` or one of the sweep tables.
Frames: positions ``p_nb_n`` in NED (m), quaternions ``q_nb`` scalar first (body to NED), body velocities
``nu`` linear first (m/s, rad/s).
``load_result(folder, max_rows=N)``: tables streamed and reduced for display (:mod:`murkit.results.decimate`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import DataError, MurkitInputError
from murkit.results import MODULE_FIELDS, printable, read_csv
from murkit.results.decimate import (
    DISPLAY_MAX_ROWS,
    DecimatedTable,
    is_pose_column,
    read_decimated,
)
from murkit.results.parquet import table_file

DEFAULT_MODULE_SIZE: tuple[float, float, float] = (0.457, 0.338, 0.254)
"""Box drawn for a module whose size ``summary.json`` does not give (length, width, height in m; about a
BlueROV2 frame). Display only: nothing physical depends on it."""

CONNECTION_EVENTS: frozenset[str] = frozenset({"connect", "disconnect"})
"""Event types that change which connections exist; any other type (``docked``, ...) is only a marker."""

OTHER_TABLES: tuple[str, ...] = ("bearings", "bands", "metrics", "control", "constraint_forces", "inputs")
"""The tables of a folder besides ``trajectory.csv`` that :func:`load_result` reads (``NAME.csv``)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ModuleTrack:
    """One module's trajectory.

    Parameters
    ----------
    name : str
        Module name (the column prefix in ``trajectory.csv``).
    p_nb_n : (N, 3) ndarray
        Position of the body origin in NED, m.
    q_nb : (N, 4) ndarray
        Unit quaternion body to NED, scalar first.
    euler : (N, 3) ndarray
        Roll, pitch, yaw, rad (zyx).
    nu : (N, 6) ndarray
        Body velocity ``[u, v, w, p, q, r]``, m/s and rad/s, body frame.
    pwm : (N, K) ndarray
        Thruster PWM commands, µs (``K`` may be 0); NaN where not given.
    thrust : (N, K) ndarray
        Thruster forces, N (``K`` may be 0); NaN where not given.
    size : (3,) tuple of float
        Box length, width, height, m (display only).
    pwm_ids, thrust_ids : tuple of int
        The thruster number ``k`` of each column of ``pwm`` and ``thrust`` as the CSV names it
        (``pwm<k>``, ``thrust<k>``; 1-based in murkit's own files).
    """

    name: str
    p_nb_n: np.ndarray
    q_nb: np.ndarray
    euler: np.ndarray
    nu: np.ndarray
    pwm: np.ndarray
    thrust: np.ndarray
    size: tuple[float, float, float]
    pwm_ids: tuple[int, ...] = ()
    thrust_ids: tuple[int, ...] = ()


@dataclass(frozen=True, kw_only=True, slots=True)
class Event:
    """A timeline event from ``summary.json`` ``events``.

    Parameters
    ----------
    t : float
        Time, s.
    type : str
        ``connect``, ``disconnect``, ``docked`` or another marker type.
    between : tuple of str
        The modules concerned (may be empty for a marker).
    points : tuple of two (3,) tuples or None
        For a ``connect`` event, the common point in each module's body frame (m) when the event gives it.
    details : tuple of (str, str) pairs
        The entry's other scalar keys (e.g. ``module``, ``thruster``, ``kind`` of a ``fault``), as text.
    """

    t: float
    type: str
    between: tuple[str, ...]
    points: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    details: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True, kw_only=True, slots=True)
class ConnectionSpan:
    """One interval during which a rigid connection exists.

    Parameters
    ----------
    between : (2,) tuple of str
        The connected modules ``(a, b)``.
    point_a, point_b : (3,) tuple of float
        The common point in module ``a``'s and ``b``'s body frames, m.
    t_on, t_off : float
        Start and end of the interval, s (``t_off`` is the last trajectory time when never disconnected).
    """

    between: tuple[str, str]
    point_a: tuple[float, float, float]
    point_b: tuple[float, float, float]
    t_on: float
    t_off: float


@dataclass(frozen=True, kw_only=True, slots=True)
class Camera:
    """A camera from ``summary.json`` ``cameras``.

    Parameters
    ----------
    vehicle, name : str
        Carrying module and camera name.
    mounting_angle : float
        Camera axis relative to the body x axis, about body z, rad.
    half_angle : float
        Half the horizontal field of view, rad.
    target : str or None
        Module or object the camera should keep in view.
    """

    vehicle: str
    name: str
    mounting_angle: float
    half_angle: float
    target: str | None


@dataclass(frozen=True, kw_only=True, slots=True)
class ResultData:
    """Everything murkit's report reads from one result folder.

    Parameters
    ----------
    folder : Path
        The result folder.
    summary : dict
        ``summary.json`` as read (empty when absent).
    kind : str
        ``simulate``, ``dock``, ``demo``, ``sweep`` or ``result`` when the summary does not say.
    t : (N,) ndarray
        Trajectory sample times, s, non-decreasing (empty without ``trajectory.csv``).
    modules : tuple of ModuleTrack
        In column order.
    events : tuple of Event
        Sorted by time.
    connections : tuple of ConnectionSpan
        Every interval a connection is active.
    cameras : tuple of Camera
    objects : dict of str to (2,) tuple
        Fixed objects, North and East in m.
    bearings : dict of str to ndarray or None
        ``bearings.csv`` columns (rad), when present.
    bands : dict of str to ndarray or None
        ``bands.csv`` columns, when present.
    metrics : dict of str to ndarray or None
        ``metrics.csv`` columns, when present.
    control : dict of str to ndarray or None
        ``control.csv`` columns (the assembly controller's log: errors in m and rad, wrenches in N and N m),
        when present.
    constraint_forces : dict of str to ndarray or None
        ``constraint_forces.csv`` columns (``<module>.fc_X`` ... ``fc_N``: N and N m in {b}), when present.
    inputs : dict of str to ndarray or None
        ``inputs.csv`` columns of a docking run (``<vehicle>.X``, ``.Y``, ``.N``: N, N, N m in {b}), when
        present.
    trajectory_rows : int
        Rows of ``trajectory.csv`` in the file (more than ``t.size`` when read decimated; 0 without it).
    """

    folder: Path
    summary: dict[str, Any]
    kind: str
    t: np.ndarray
    modules: tuple[ModuleTrack, ...]
    events: tuple[Event, ...] = ()
    connections: tuple[ConnectionSpan, ...] = ()
    cameras: tuple[Camera, ...] = ()
    objects: dict[str, tuple[float, float]] = field(default_factory=dict)
    bearings: dict[str, np.ndarray] | None = None
    bands: dict[str, np.ndarray] | None = None
    metrics: dict[str, np.ndarray] | None = None
    control: dict[str, np.ndarray] | None = None
    constraint_forces: dict[str, np.ndarray] | None = None
    inputs: dict[str, np.ndarray] | None = None
    trajectory_rows: int = 0

    def module(self, name: str) -> ModuleTrack:
        """Return the track of module ``name`` (KeyError if absent)."""
        for track in self.modules:
            if track.name == name:
                return track
        raise KeyError(name)

    @property
    def module_names(self) -> tuple[str, ...]:
        """Module names in column order."""
        return tuple(m.name for m in self.modules)


def _fail(message: str, file: Path, key: str | None = None) -> DataError:
    """The error of a bad folder; text copied from its files (names, cells) has control bytes escaped."""
    return DataError(printable(message), file=printable(str(file)), key=key and printable(key))


def _read_table(
    path: Path, max_rows: int | None = None, decimated: DecimatedTable | None = None
) -> tuple[dict[str, np.ndarray], int, dict[str, int]]:
    """Columns (decimated to ``max_rows``), rows in the file, first empty row per column of a decimated read.

    ``decimated``: the file's rows already reduced in memory (a run's own, as :func:`read_decimated` reads
    them), checked as a read table is.
    """
    nonfinite: dict[str, int] = {}
    try:
        if decimated is None and max_rows is None:
            columns = read_csv(path)
            rows = next(iter(columns.values())).size if columns else 0
            t = columns.get("t", np.zeros(0))
            bad_t = not np.all(np.isfinite(t))
            decreases = t.size > 1 and bool(np.any(np.diff(t) < 0.0))
        else:
            table = decimated
            if table is None:
                table = read_decimated(
                    path, DISPLAY_MAX_ROWS if max_rows is None else max_rows, exact=is_pose_column
                )
            columns, rows, nonfinite = table.columns, table.rows, table.nonfinite
            bad_t = "t" in nonfinite
            decreases = table.time_decreases_at is not None
    except (OSError, ValueError) as err:
        raise _fail(f"cannot read the table ({printable(str(err))})", path) from err
    if "t" in columns and bad_t:
        raise _fail("time column has empty or non-numeric entries", path, "t")
    if "t" in columns and decreases:
        raise _fail("time column decreases; rows must be in time order", path, "t")
    return columns, rows, nonfinite


def _number(value: Any, file: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(f"expected a finite number, got {value!r}", file, key)
    return float(value)


def _vector3(value: Any, file: Path, key: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise _fail(f"expected a list of 3 numbers, got {value!r}", file, key)
    x, y, z = (_number(v, file, f"{key}[{i}]") for i, v in enumerate(value))
    return (x, y, z)


def _pair(value: Any, names: tuple[str, ...], file: Path, key: str) -> tuple[str, str]:
    if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(isinstance(v, str) for v in value):
        raise _fail(f"expected two module names, got {value!r}", file, key)
    for v in value:
        if names and v not in names:
            raise _fail(f"module '{v}' is not in trajectory.csv (modules: {', '.join(names)})", file, key)
    if value[0] == value[1]:
        raise _fail(f"a connection needs two different modules, got {value!r}", file, key)
    return (value[0], value[1])


def _indexed_columns(
    columns: dict[str, np.ndarray], module: str, kind: str
) -> tuple[np.ndarray, tuple[int, ...]]:
    """Columns ``<module>.<kind><k>`` stacked in order of ``k``: (N, K), K possibly 0, and the ``k``."""
    prefix = f"{module}.{kind}"
    keys = sorted(
        (int(c[len(prefix) :]), c) for c in columns if c.startswith(prefix) and c[len(prefix) :].isdigit()
    )
    n = columns["t"].size
    stacked = np.column_stack([columns[c] for _, c in keys]) if keys else np.zeros((n, 0))
    return stacked, tuple(k for k, _ in keys)


def _module_tracks(
    columns: dict[str, np.ndarray],
    sizes: dict[str, tuple[float, float, float]],
    path: Path,
    nonfinite: Mapping[str, int],
) -> tuple[ModuleTrack, ...]:
    """One track per module; ``nonfinite`` names columns with empty cells in rows a decimated read left out."""
    names = [c[: -len(".x")] for c in columns if c.endswith(".x") and c != "t"]
    if not names:
        raise _fail("no module columns found (expected '<name>.x', '<name>.y', ...)", path)
    tracks = []
    for name in names:
        missing = [f"{name}.{f}" for f in MODULE_FIELDS if f"{name}.{f}" not in columns]
        if missing:
            raise _fail(f"module '{name}' lacks columns {', '.join(missing)}", path, missing[0])
        block = np.column_stack([columns[f"{name}.{f}"] for f in MODULE_FIELDS])
        dropped = np.array([f"{name}.{f}" in nonfinite for f in MODULE_FIELDS])
        bad = ~np.all(np.isfinite(block), axis=0) | dropped
        if np.any(bad):
            raise _fail("empty or non-finite values", path, f"{name}.{MODULE_FIELDS[int(np.argmax(bad))]}")
        q = block[:, 3:7]
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms < 0.5):
            raise _fail("quaternion is far from unit length", path, f"{name}.qw")

        pwm, pwm_ids = _indexed_columns(columns, name, "pwm")
        thrust, thrust_ids = _indexed_columns(columns, name, "thrust")
        tracks.append(
            ModuleTrack(
                name=name,
                p_nb_n=block[:, 0:3],
                q_nb=q / norms[:, None],
                euler=block[:, 7:10],
                nu=block[:, 10:16],
                pwm=pwm,
                thrust=thrust,
                size=sizes.get(name, DEFAULT_MODULE_SIZE),
                pwm_ids=pwm_ids,
                thrust_ids=thrust_ids,
            )
        )
    return tuple(tracks)


def _sizes(summary: dict[str, Any], file: Path) -> dict[str, tuple[float, float, float]]:
    modules = summary.get("modules", {})
    if not isinstance(modules, dict):
        raise _fail("expected a mapping of module name to {size: [l, w, h]}", file, "modules")
    sizes = {}
    for name, entry in modules.items():
        if not isinstance(entry, dict) or "size" not in entry:
            continue
        size = _vector3(entry["size"], file, f"modules.{name}.size")
        if min(size) <= 0.0:
            raise _fail("sizes must be positive (m)", file, f"modules.{name}.size")
        sizes[name] = size
    return sizes


def _events(summary: dict[str, Any], names: tuple[str, ...], file: Path) -> tuple[Event, ...]:
    raw = summary.get("events", [])
    if not isinstance(raw, list):
        raise _fail("expected a list of events", file, "events")
    events = []
    for i, entry in enumerate(raw):
        key = f"events[{i}]"
        if not isinstance(entry, dict):
            raise _fail("expected {t, type, between}", file, key)
        t = _number(entry.get("t"), file, f"{key}.t")
        kind = entry.get("type")
        if not isinstance(kind, str) or not kind:
            raise _fail(f"expected an event type such as 'connect', got {kind!r}", file, f"{key}.type")
        between: tuple[str, ...] = ()
        points = None
        if kind in CONNECTION_EVENTS or "between" in entry:
            pair = _pair(entry.get("between"), names, file, f"{key}.between")
            between = pair
            points = _connection_points(entry, pair, file, key)
        details = tuple(
            (str(k), str(v))
            for k, v in entry.items()
            if k not in ("t", "type", "between")
            and not k.startswith("point_")
            and isinstance(v, (str, int, float))
        )
        events.append(Event(t=t, type=kind, between=between, points=points, details=details))
    events.sort(key=lambda e: e.t)
    return tuple(events)


def _connection_points(
    entry: dict[str, Any], pair: tuple[str, str], file: Path, key: str
) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    """Read ``point_<name>`` keys (scenario-file form), else literal ``point_A``/``point_B`` by position."""
    a, b = pair
    if f"point_{a}" in entry and f"point_{b}" in entry and a != b:
        return (
            _vector3(entry[f"point_{a}"], file, f"{key}.point_{a}"),
            _vector3(entry[f"point_{b}"], file, f"{key}.point_{b}"),
        )
    if "point_A" in entry and "point_B" in entry:
        return (
            _vector3(entry["point_A"], file, f"{key}.point_A"),
            _vector3(entry["point_B"], file, f"{key}.point_B"),
        )
    return None


def _connections(
    summary: dict[str, Any],
    events: tuple[Event, ...],
    names: tuple[str, ...],
    t0: float,
    t_end: float,
    file: Path,
) -> tuple[ConnectionSpan, ...]:
    """Build connection intervals: ``connections`` at ``t0``, then connect/disconnect events in time order.

    Points of a connection made by an event come from the event's own ``point_*`` keys, else from the
    ``connections`` entry for the same pair, else the two body origins.
    """
    raw = summary.get("connections", [])
    if not isinstance(raw, list):
        raise _fail("expected a list of connections", file, "connections")
    known: dict[frozenset[str], tuple[tuple[str, str], Any]] = {}
    active: dict[frozenset[str], tuple[tuple[str, str], Any, float]] = {}
    for i, entry in enumerate(raw):
        key = f"connections[{i}]"
        if not isinstance(entry, dict):
            raise _fail("expected {between, point_A, point_B}", file, key)
        pair = _pair(entry.get("between"), names, file, f"{key}.between")
        points = _connection_points(entry, pair, file, key)
        known[frozenset(pair)] = (pair, points)
        active[frozenset(pair)] = (pair, points, t0)
    spans: list[ConnectionSpan] = []
    origin = (0.0, 0.0, 0.0)

    def close(pair: tuple[str, str], points: Any, t_on: float, t_off: float) -> None:
        pa, pb = points if points is not None else (origin, origin)
        spans.append(ConnectionSpan(between=pair, point_a=pa, point_b=pb, t_on=t_on, t_off=t_off))

    for event in events:
        if event.type not in CONNECTION_EVENTS:
            continue
        pair = (event.between[0], event.between[1])
        k = frozenset(pair)
        if event.type == "connect" and k not in active:
            points = event.points
            if points is None and k in known:
                known_pair, known_points = known[k]
                points = known_points if known_pair == pair or known_points is None else known_points[::-1]
            active[k] = (pair, points, event.t)
        elif event.type == "disconnect" and k in active:
            a_pair, a_points, t_on = active.pop(k)
            close(a_pair, a_points, t_on, event.t)
    for a_pair, a_points, t_on in active.values():
        close(a_pair, a_points, t_on, t_end)
    return tuple(sorted(spans, key=lambda s: (s.t_on, s.between)))


def _cameras(summary: dict[str, Any], names: tuple[str, ...], file: Path) -> tuple[Camera, ...]:
    raw = summary.get("cameras", [])
    if not isinstance(raw, list):
        raise _fail("expected a list of cameras", file, "cameras")
    cams = []
    for i, entry in enumerate(raw):
        key = f"cameras[{i}]"
        if not isinstance(entry, dict):
            raise _fail("expected {vehicle, name, mounting_angle, half_angle, target}", file, key)
        vehicle = entry.get("vehicle")
        if not isinstance(vehicle, str) or (names and vehicle not in names):
            raise _fail(f"vehicle {vehicle!r} is not a module of trajectory.csv", file, f"{key}.vehicle")
        half = _number(entry.get("half_angle"), file, f"{key}.half_angle")
        if not 0.0 < half < math.pi:
            raise _fail("half_angle must lie in (0, pi) rad", file, f"{key}.half_angle")
        target = entry.get("target")
        cams.append(
            Camera(
                vehicle=vehicle,
                name=str(entry.get("name", f"camera{i}")),
                mounting_angle=_number(entry.get("mounting_angle", 0.0), file, f"{key}.mounting_angle"),
                half_angle=half,
                target=target if isinstance(target, str) else None,
            )
        )
    return tuple(cams)


def _objects(summary: dict[str, Any], file: Path) -> dict[str, tuple[float, float]]:
    raw = summary.get("objects", {})
    if not isinstance(raw, dict):
        raise _fail("expected a mapping of object name to [N, E]", file, "objects")
    objects = {}
    for name, value in raw.items():
        key = f"objects.{name}"
        if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
            raise _fail(f"expected [N, E] in m, got {value!r}", file, key)
        objects[str(name)] = (_number(value[0], file, f"{key}[0]"), _number(value[1], file, f"{key}[1]"))
    return objects


def load_result(
    result_dir: str | Path,
    *,
    max_rows: int | None = None,
    tables: Collection[str] = OTHER_TABLES,
    trajectory: DecimatedTable | None = None,
) -> ResultData:
    """Read and validate a result folder.

    Parameters
    ----------
    result_dir : str or Path
        Folder written by ``murkit simulate``, ``dock``, ``demo`` or ``sweep``.
    max_rows : int, optional
        Read every time table (``trajectory.csv``, ``control.csv``, ...) for display, reduced to at most
        this many rows (module docstring); ``metrics.csv`` is always read whole. Default: every row.
    tables : collection of str
        Which of :data:`OTHER_TABLES` to read when present (default: all); the others are left as None
        (the figures read no ``constraint_forces.csv``, ``control.csv`` nor ``inputs.csv``).
    trajectory : DecimatedTable, optional
        The rows of ``trajectory.csv`` already reduced in memory, used instead of reading the file: a streamed
        run's own (:meth:`murkit.sim.simulation.Simulation.display_rows`, made with ``max_rows`` and the pose
        columns exact, :func:`is_pose_column`), equal to what the read gives. Checked as a read table is.

    Returns
    -------
    ResultData

    Raises
    ------
    MurkitInputError
        If the folder does not exist or holds neither ``trajectory.csv`` nor a sweep table.
    DataError
        If a file is malformed (the message names the file and the column or key).
    """
    folder = Path(result_dir)
    if not folder.is_dir():
        raise MurkitInputError(f"result folder '{folder}' does not exist or is not a folder")
    summary_path = folder / "summary.json"
    summary: dict[str, Any] = {}
    if summary_path.exists():
        try:
            loaded = json.loads(summary_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise _fail(f"not valid JSON ({err})", summary_path) from err
        if not isinstance(loaded, dict):
            raise _fail("expected a JSON object at the top level", summary_path)
        summary = loaded
    traj_path = table_file(folder / "trajectory.csv")  # or trajectory.parquet (decision 020)
    wanted = set(tables)
    tables = {name: table_file(folder / f"{name}.csv") for name in OTHER_TABLES if name in wanted}
    read = {
        name: _read_table(p, None if name == "metrics" else max_rows)[0]
        for name, p in tables.items()
        if p.exists()
    }
    if not traj_path.exists() and "bands" not in read and "metrics" not in read:
        raise MurkitInputError(
            f"result folder '{folder}' holds no trajectory.csv (nor a sweep's bands.csv/metrics.csv); "
            "is it a murkit result folder?"
        )
    modules: tuple[ModuleTrack, ...] = ()
    t = np.zeros(0)
    rows = 0
    if traj_path.exists():
        columns, rows, nonfinite = _read_table(traj_path, max_rows, trajectory)
        if "t" not in columns:
            raise _fail("missing the time column", traj_path, "t")
        t = columns["t"]
        if t.size == 0:
            raise _fail("no data rows", traj_path)
        modules = _module_tracks(columns, _sizes(summary, summary_path), traj_path, nonfinite)
    names = tuple(m.name for m in modules)
    t0 = float(t[0]) if t.size else 0.0
    t_end = float(t[-1]) if t.size else 0.0
    events = _events(summary, names, summary_path)
    kind = summary.get("kind", "result")
    for name, table in read.items():
        if name in ("bearings", "bands", "control", "constraint_forces", "inputs") and "t" not in table:
            raise _fail("missing the time column", tables[name], "t")
    return ResultData(
        folder=folder,
        summary=summary,
        kind=kind if isinstance(kind, str) else "result",
        t=t,
        modules=modules,
        events=events,
        connections=_connections(summary, events, names, t0, t_end, summary_path),
        cameras=_cameras(summary, names, summary_path),
        objects=_objects(summary, summary_path),
        bearings=read.get("bearings"),
        bands=read.get("bands"),
        metrics=read.get("metrics"),
        control=read.get("control"),
        constraint_forces=read.get("constraint_forces"),
        inputs=read.get("inputs"),
        trajectory_rows=rows,
    )
