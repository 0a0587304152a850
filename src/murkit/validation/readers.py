"""Readers for measured runs: CSV tables and ROS 1 / ROS 2 bags (spec 04, "Data logs").

CSV runs
--------
A measured run in CSV uses the result-folder columns of spec 00, so a simulated ``trajectory.csv`` and a
measured run read the same way: a header row, then one numeric row per sample.

============================  ==========  ==============================================================
column                        unit        meaning
============================  ==========  ==============================================================
``t``                         s           time stamp, strictly increasing (required, first column or not)
``<name>.x y z``              m           position of module ``<name>`` (CoM, or the marker) in NED
``<name>.qw qx qy qz``        1           attitude quaternion, scalar first, body to NED
``<name>.roll pitch yaw``     rad         zyx Euler angles
``<name>.u v w``              m/s         linear velocity in the body frame
``<name>.p q r``              rad/s       angular velocity in the body frame
``<name>.pwm<k>``             us          thruster command ``k``
``<name>.thrust<k>``          N           thruster force ``k``
============================  ==========  ==============================================================

A Parquet table of the same columns (``.parquet``, as a run with ``simulation.output_format: parquet`` writes
it; nulls are NaN) is read the same way, with the same checks; its messages count rows from 1 where a CSV's
count lines.

Any subset of these columns is accepted (a tracker log may only have ``t``, ``A.x``, ``A.y``, ``A.yaw``);
extra numeric columns are kept. Empty cells and ``nan`` are NaN, refused unless the column is named in
``allow_nan`` (tracker dropouts) or is empty in every row: a column the run did not fill, as a simulated
module without a PWM command writes its ``pwm<k>`` and ``thrust<k>`` columns (spec 00); it is kept as NaN,
and a comparison that names it refuses it then (NaN on the grid). Every row has as many fields as the header. The file must be a regular file
(not a folder, a device or a FIFO) of at most :data:`MAX_CSV_BYTES`, in UTF-8 (a leading byte-order mark is
dropped). Every error is a :class:`murkit.errors.DataError` naming the file and, where there is one, the column.

Bags
----
ROS 1 (``.bag``) and ROS 2 (folder with ``metadata.yaml``; sqlite3 or MCAP storage) bags are read with
``rosbags.highlevel.AnyReader``. Poses come from a ``geometry_msgs/PoseStamped``,
``geometry_msgs/PoseWithCovarianceStamped`` or ``nav_msgs/Odometry`` topic, stamped with the message header
(the tracker's clock); commands from a ``std_msgs/*MultiArray`` topic (for instance ``Float64MultiArray``
with one PWM value per thruster, us), which has no header and is stamped with the bag's receive time. The two
clocks are then aligned on timestamps (:mod:`murkit.validation.align`).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import DataError
from murkit.formats.yaml_io import check_regular_file
from murkit.kinematics.rotations import euler_from_quat_np
from murkit.results import iter_csv_blocks
from murkit.results.parquet import is_parquet, table_file
from murkit.validation.align import align_commands_and_poses, check_time
from murkit.validation.messages import printable

MIN_POINTS: int = 3
"""Fewest samples a run must have by default (a rate needs two, a comparison a few more)."""

MAX_CSV_BYTES: int = 1 << 30
"""Largest CSV run accepted, bytes (1 GiB: an hour of a few modules' trajectory at 100 Hz is well below)."""

POSE_TYPES: tuple[str, ...] = (
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "nav_msgs/msg/Odometry",
)
"""Bag message types accepted as poses."""

NS_PER_S: float = 1e9
"""Nanoseconds per second (ROS time stamps)."""


def read_run_csv(
    path: str | os.PathLike[str],
    *,
    required: Collection[str] = ("t",),
    allow_nan: Collection[str] = (),
    min_points: int = MIN_POINTS,
) -> dict[str, np.ndarray]:
    """Read a run from CSV into columns (module docstring: columns and units).

    Parameters
    ----------
    path : path-like
        The CSV file, or a Parquet table of the same columns (``.parquet``, as ``simulation.output_format:
        parquet`` writes; a ``.csv`` path whose file is absent reads its ``.parquet`` sibling).
    required : collection of str
        Columns that must be present (``t`` always is).
    allow_nan : collection of str
        Columns in which empty cells / NaN are accepted (dropouts); a column empty in every row always is.
    min_points : int
        Fewest data rows accepted.

    Returns
    -------
    dict of str to (N,) float array
        Columns in file order.

    Raises
    ------
    DataError
        Naming the file and the column for an unreadable file, missing or duplicate columns, a non-numeric
        cell, NaN, a non-monotonic time column or too few rows.
    """
    path = table_file(path)
    name = printable(str(path))
    parquet = is_parquet(path)
    check_regular_file(
        path,
        file=name,
        max_bytes=MAX_CSV_BYTES,
        error=DataError,
        what="Parquet file" if parquet else "CSV file",
        missing="file not found",
    )
    read = _parquet_table if parquet else _csv_table
    header, data = read(path, name, required, min_points)
    allowed = set(allow_nan)
    columns = {h: data[:, c] for c, h in enumerate(header)}
    for h, col in columns.items():
        bad = ~np.isfinite(col)
        if not np.any(bad) or np.all(np.isnan(col)):  # all finite, or unfilled (PWM columns without PWM)
            continue
        if h not in allowed or np.any(np.isinf(col)):
            first = int(np.argmax(bad))
            where = f"row {first + 1}" if parquet else f"line {first + 2}"
            raise DataError(f"{where}: the value is missing, NaN or infinite", file=name, key=h)
    check_time(columns["t"], key="t", file=name, min_points=min_points)
    return columns


def _check_header(
    header: list[str], rows: int, name: str, required: Collection[str], min_points: int
) -> None:
    """Refuse empty, unprintable or duplicate column names, a missing required column and too few rows."""
    for k, h in enumerate(header):
        if not h:
            raise DataError(f"column {k + 1} has an empty name", file=name)
        if not h.isprintable():
            raise DataError(f"column {k + 1} has control characters in its name ({printable(h)})", file=name)
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise DataError("duplicate column name", file=name, key=dupes[0])
    for want in ("t", *required):
        if want not in header:
            raise DataError(
                f"required column is missing (columns: {', '.join(header)})", file=name, key=printable(want)
            )
    if rows < min_points:
        raise DataError(f"too few samples: {rows} (need at least {min_points})", file=name, key="t")


def _csv_table(
    path: str | os.PathLike[str], name: str, required: Collection[str], min_points: int
) -> tuple[list[str], np.ndarray]:
    """Header and values of a CSV run (empty cells NaN), refusing what cannot be read, cell by cell."""
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise DataError("file not found", file=name) from None
    except UnicodeDecodeError as err:
        raise DataError(
            f"file is not UTF-8 text (binary data, or another encoding?) at byte {err.start}", file=name
        ) from None
    except csv.Error as err:  # a cell over the field limit, a NUL byte, broken quoting
        raise DataError(f"not a readable CSV file: {printable(str(err))}", file=name) from None
    except OSError as err:
        raise DataError(f"cannot read the file ({printable(str(err))})", file=name) from None
    rows = [r for r in rows if r and any(cell.strip() for cell in r)]
    if not rows:
        raise DataError("the file is empty (no header row)", file=name)
    header = [h.strip() for h in rows[0]]
    body = rows[1:]
    _check_header(header, len(body), name, required, min_points)  # before the cells: the clearer message
    data = np.empty((len(body), len(header)))
    for r, row in enumerate(body):
        line = r + 2
        if len(row) != len(header):
            raise DataError(f"line {line} has {len(row)} fields but the header has {len(header)}", file=name)
        for c, cell in enumerate(row):
            text = cell.strip()
            try:
                data[r, c] = float(text) if text else math.nan
            except ValueError:
                raise DataError(
                    f"line {line}: '{printable(text)}' is not a number", file=name, key=header[c]
                ) from None
    return header, data


def _parquet_table(
    path: str | os.PathLike[str], name: str, required: Collection[str], min_points: int
) -> tuple[list[str], np.ndarray]:
    """Header and values of a Parquet run (``simulation.output_format: parquet``; nulls NaN)."""
    try:
        header, blocks = iter_csv_blocks(path)
        parts = [b for b in blocks if b.size]
    except ValueError as err:  # a cut or foreign file (a run killed before its footer was written)
        raise DataError(printable(str(err)), file=name) from None
    header = [h.strip() for h in header]
    data = np.vstack(parts) if parts else np.zeros((0, len(header)))
    _check_header(header, data.shape[0], name, required, min_points)
    return header, data


@dataclass(frozen=True, kw_only=True, slots=True)
class PoseSeries:
    """Poses read from a bag topic.

    Parameters
    ----------
    t : (N,) array
        Header time stamps, s (strictly increasing).
    position_n : (N, 3) array
        Position in the tracker's frame (NED in murkit's convention), m.
    quaternion : (N, 4) array
        Attitude, scalar first ``[w, x, y, z]``.
    topic : str
        The topic.
    """

    t: np.ndarray
    position_n: np.ndarray
    quaternion: np.ndarray
    topic: str


@dataclass(frozen=True, kw_only=True, slots=True)
class CommandSeries:
    """Array commands (e.g. PWM per thruster) read from a bag topic.

    Parameters
    ----------
    t : (N,) array
        Bag receive time stamps, s (strictly increasing).
    values : (N, k) array
        One row per message, in the message's unit (us for PWM).
    topic : str
        The topic.
    """

    t: np.ndarray
    values: np.ndarray
    topic: str


def _open_bag(path: str | os.PathLike[str]) -> Any:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    if not p.exists():
        raise DataError("bag not found", file=str(p))
    try:
        reader = AnyReader([p], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as err:  # rosbags raises several unrelated types for unreadable bags
        raise DataError(f"cannot open the bag ({err})", file=str(p)) from None
    return reader


def bag_topics(path: str | os.PathLike[str]) -> dict[str, str]:
    """Topics of a ROS 1 or ROS 2 bag and their message types.

    Parameters
    ----------
    path : path-like
        A ``.bag`` file or a ROS 2 bag folder.

    Returns
    -------
    dict of str to str
        Topic to message type (``pkg/msg/Type``).
    """
    reader = _open_bag(path)
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def _read_topic(path: str | os.PathLike[str], topic: str, accepted: tuple[str, ...] | None) -> list[Any]:
    reader = _open_bag(path)
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
            raise DataError(f"topic not in the bag (topics: {topics})", file=str(path), key=topic)
        msgtype = conns[0].msgtype
        if accepted is not None and msgtype not in accepted:
            raise DataError(
                f"message type {msgtype} is not supported here (expected one of {', '.join(accepted)})",
                file=str(path),
                key=topic,
            )
        if accepted is None and not msgtype.endswith("MultiArray"):
            raise DataError(
                f"message type {msgtype} is not a std_msgs/*MultiArray", file=str(path), key=topic
            )
        out = []
        try:
            for conn, stamp_ns, raw in reader.messages(connections=conns):
                out.append((stamp_ns, reader.deserialize(raw, conn.msgtype)))
        except Exception as err:  # deserialisation errors of a corrupt bag
            raise DataError(f"cannot decode the messages ({err})", file=str(path), key=topic) from None
        return out
    finally:
        reader.close()


def _sorted_stamps(t: np.ndarray, path: str | os.PathLike[str], topic: str) -> np.ndarray:
    order = np.argsort(t, kind="stable")
    check_time(t[order], key=topic, file=str(path), min_points=2)
    return order


def read_bag_poses(path: str | os.PathLike[str], topic: str) -> PoseSeries:
    """Read a pose topic (PoseStamped, PoseWithCovarianceStamped or Odometry) from a ROS 1 or ROS 2 bag.

    Messages are ordered by their header stamp (a tracker's messages may arrive out of order); two messages
    with the same stamp are refused.

    Parameters
    ----------
    path : path-like
        A ``.bag`` file or a ROS 2 bag folder.
    topic : str
        The pose topic.

    Returns
    -------
    PoseSeries
        Header-stamped poses.

    Raises
    ------
    DataError
        Naming the bag and topic for a missing topic, another message type, fewer than 2 messages or repeated
        stamps.
    """
    msgs = _read_topic(path, topic, POSE_TYPES)
    t = np.empty(len(msgs))
    pos = np.empty((len(msgs), 3))
    quat = np.empty((len(msgs), 4))
    for k, (_, m) in enumerate(msgs):
        t[k] = m.header.stamp.sec + m.header.stamp.nanosec / NS_PER_S
        pose = m.pose if hasattr(m.pose, "position") else m.pose.pose
        pos[k] = (pose.position.x, pose.position.y, pose.position.z)
        o = pose.orientation
        quat[k] = (o.w, o.x, o.y, o.z)
    order = _sorted_stamps(t, path, topic)
    return PoseSeries(t=t[order], position_n=pos[order], quaternion=quat[order], topic=topic)


def read_bag_commands(path: str | os.PathLike[str], topic: str) -> CommandSeries:
    """Read an array command topic (``std_msgs/*MultiArray``, e.g. PWM in us) from a ROS 1 or ROS 2 bag.

    Parameters
    ----------
    path : path-like
        A ``.bag`` file or a ROS 2 bag folder.
    topic : str
        The command topic; every message must have the same number of entries.

    Returns
    -------
    CommandSeries
        Commands stamped with the bag's receive time.

    Raises
    ------
    DataError
        Naming the bag and topic for a missing topic, another message type, ragged arrays or too few messages.
    """
    msgs = _read_topic(path, topic, None)
    if not msgs:
        raise DataError("the topic has no messages", file=str(path), key=topic)
    t = np.array([stamp / NS_PER_S for stamp, _ in msgs])
    rows = [np.asarray(m.data, dtype=float).ravel() for _, m in msgs]
    sizes = {r.size for r in rows}
    if len(sizes) != 1:
        raise DataError(f"messages have different lengths {sorted(sizes)}", file=str(path), key=topic)
    values = np.vstack(rows)
    order = _sorted_stamps(t, path, topic)
    return CommandSeries(t=t[order], values=values[order], topic=topic)


def bag_run_columns(
    path: str | os.PathLike[str],
    *,
    name: str,
    pose_topic: str,
    pwm_topic: str | None = None,
    dt: float | None = None,
) -> dict[str, np.ndarray]:
    """Read a measured run from a bag as result-folder columns on one grid (spec 00 columns, spec 04).

    Parameters
    ----------
    path : path-like
        A ``.bag`` file or a ROS 2 bag folder.
    name : str
        Module name for the columns (``<name>.x`` ...).
    pose_topic : str
        Pose topic (see :func:`read_bag_poses`).
    pwm_topic : str, optional
        PWM topic (see :func:`read_bag_commands`), becomes ``<name>.pwm1..k``, us, zero-order hold.
    dt : float, optional
        Grid step, s. Default: the pose stream's median step.

    Returns
    -------
    dict of str to (M,) array
        ``t`` (s, pose clock, starting at the first common sample), ``<name>.x y z``, ``qw qx qy qz``,
        ``roll pitch yaw`` (yaw unwrapped) and the PWM columns.
    """
    poses = read_bag_poses(path, pose_topic)
    quat = poses.quaternion / np.linalg.norm(poses.quaternion, axis=1, keepdims=True)
    euler = np.array([euler_from_quat_np(q) for q in quat])
    pose_cols: dict[str, np.ndarray] = {}
    for i, f in enumerate(("x", "y", "z")):
        pose_cols[f"{name}.{f}"] = poses.position_n[:, i]
    for i, f in enumerate(("qw", "qx", "qy", "qz")):
        pose_cols[f"{name}.{f}"] = quat[:, i]
    for i, f in enumerate(("roll", "pitch", "yaw")):
        pose_cols[f"{name}.{f}"] = euler[:, i]
    angles = [f"{name}.{f}" for f in ("roll", "pitch", "yaw")]
    if pwm_topic is None:
        t_cmd, cmd_cols = poses.t, {}
    else:
        cmds = read_bag_commands(path, pwm_topic)
        t_cmd = cmds.t
        cmd_cols = {f"{name}.pwm{k + 1}": cmds.values[:, k] for k in range(cmds.values.shape[1])}
    return align_commands_and_poses(
        t_cmd, cmd_cols, poses.t, pose_cols, dt=dt, angle_columns=angles, file=printable(str(path))
    )


def column_unit(column: str) -> str:
    """Return the unit of a result-folder column from its field name (spec 00; ``speed``: planar speed).

    Parameters
    ----------
    column : str
        ``t`` or ``<name>.<field>``.

    Returns
    -------
    str
        The unit (``m``, ``rad``, ``m/s``, ``rad/s``, ``us``, ``N``, ``1``, ``s``), or ``""`` if unknown.
    """
    if column == "t":
        return "s"
    field = column.rsplit(".", 1)[-1]
    units: Mapping[str, str] = {
        **dict.fromkeys(("x", "y", "z"), "m"),
        **dict.fromkeys(("qw", "qx", "qy", "qz"), "1"),
        **dict.fromkeys(("roll", "pitch", "yaw"), "rad"),
        **dict.fromkeys(("u", "v", "w", "speed"), "m/s"),
        **dict.fromkeys(("p", "q", "r"), "rad/s"),
    }
    if field in units:
        return units[field]
    if field.startswith("pwm"):
        return "us"
    if field.startswith("thrust"):
        return "N"
    return ""
