"""MCAP export of a result folder (spec 00, "Result folder": the run as an MCAP file for Foxglove / ROS 2).

:func:`write_mcap` writes either flavour: ``"ros2"`` (the default; ``ros2msg`` schemas, CDR messages, ENU
``world`` and REP 105 frames: :mod:`murkit.report.ros2_export`) or ``"json"`` (below), with message times
``start + t`` from a settable start time. :func:`export_mcap` is the JSON flavour with times from 0.

In the JSON flavour all channels are JSON-encoded with JSON Schemas (MCAP schema encoding ``jsonschema``, message encoding
``json``):

- ``/tf``, schema ``foxglove.FrameTransforms`` (Foxglove's published schema): one message per trajectory
  sample holding, per module, the transform from parent frame ``world`` to child frame ``<module>``:
  translation ``p_nb_n`` (m) and rotation ``q_nb`` (x, y, z, w). ``world`` is NED (x North, y East, z Down),
  as in the CSV; each channel's metadata says so (``frame_convention: NED``).
- ``/<module>/velocity`` (``murkit.BodyVelocity``): ``u v w`` (m/s) and ``p q r`` (rad/s), body frame.
- ``/<module>/attitude`` (``murkit.EulerAngles``): ``roll pitch yaw`` (rad, zyx).
- ``/<module>/thrusters`` (``murkit.Thrusters``), when the CSV has ``pwm<k>`` / ``thrust<k>``: ``pwm`` (µs)
  and ``thrust`` (N) arrays, ``null`` where a value is missing.
- ``/<vehicle>/<camera>/bearing`` (``murkit.CameraBearing``), from ``bearings.csv``: ``bearing``,
  ``limit_lo``, ``limit_hi`` (rad).
- ``/events`` (``foxglove.Log``, level INFO): one message per summary event, e.g. ``connect A B``.

Message times (log and publish time, and each message's ``timestamp``) are the trajectory times in ns after
the start time (0 for :func:`export_mcap`). ``summary.json`` is stored as the MCAP metadata record ``murkit.summary`` (values
JSON-encoded).
Every sample is exported (no thinning).
"""

from __future__ import annotations

import io
import json
import math
import os
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer

from murkit import __version__
from murkit.errors import DataError, MurkitInputError
from murkit.report.result_data import ResultData, load_result
from murkit.results import atomic_write_bytes

WORLD_FRAME: str = "world"
"""Parent frame of every transform (NED)."""

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}


def _numbers(description: str, names: dict[str, str]) -> dict[str, Any]:
    props: dict[str, Any] = {"timestamp": dict(_TIME, description="Sample time")}
    props.update({k: {"type": "number", "description": v} for k, v in names.items()})
    return {"title": description, "type": "object", "properties": props}


FRAME_TRANSFORMS_SCHEMA: dict[str, Any] = {
    "title": "foxglove.FrameTransforms",
    "description": "An array of FrameTransform messages",
    "type": "object",
    "properties": {
        "transforms": {
            "type": "array",
            "description": "Array of transforms",
            "items": {
                "title": "foxglove.FrameTransform",
                "description": "A transform between two reference frames in 3D space",
                "type": "object",
                "properties": {
                    "timestamp": dict(_TIME, description="Timestamp of transform"),
                    "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
                    "child_frame_id": {"type": "string", "description": "Name of the child frame"},
                    "translation": {
                        "title": "foxglove.Vector3",
                        "description": "Translation component of the transform",
                        "type": "object",
                        "properties": {
                            axis: {"type": "number", "description": f"{axis} coordinate length"}
                            for axis in "xyz"
                        },
                    },
                    "rotation": {
                        "title": "foxglove.Quaternion",
                        "description": "Rotation component of the transform",
                        "type": "object",
                        "properties": {c: {"type": "number", "description": f"{c} value"} for c in "xyzw"},
                    },
                },
            },
        }
    },
}
"""Foxglove's ``foxglove.FrameTransforms`` JSON Schema (foxglove-sdk, ``schemas/jsonschema/``)."""

LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": dict(_TIME, description="Timestamp of log message"),
        "level": {
            "title": "foxglove.LogLevel",
            "description": "Log level",
            "oneOf": [
                {"title": name, "const": i}
                for i, name in enumerate(("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"))
            ],
        },
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
}
"""Foxglove's ``foxglove.Log`` JSON Schema (foxglove-sdk ``schemas/jsonschema/Log.json``)."""

LOG_LEVEL_INFO: int = 2
"""``foxglove.LogLevel`` INFO."""

BODY_VELOCITY_SCHEMA = _numbers(
    "murkit.BodyVelocity",
    {
        "u": "surge velocity, m/s, body frame",
        "v": "sway velocity, m/s, body frame",
        "w": "heave velocity, m/s, body frame",
        "p": "roll rate, rad/s, body frame",
        "q": "pitch rate, rad/s, body frame",
        "r": "yaw rate, rad/s, body frame",
    },
)
"""Body velocity ``nu`` of one module."""

EULER_NAMES: tuple[str, str, str] = ("roll", "pitch", "yaw")

EULER_SCHEMA = _numbers(
    "murkit.EulerAngles", {"roll": "roll, rad", "pitch": "pitch, rad", "yaw": "yaw, rad (zyx, body to NED)"}
)
"""Roll, pitch and yaw of one module."""

BEARING_SCHEMA = _numbers(
    "murkit.CameraBearing",
    {
        "bearing": "target bearing from the camera axis, rad",
        "limit_lo": "lower field-of-view limit, rad",
        "limit_hi": "upper field-of-view limit, rad",
    },
)
"""Bearing of a camera's target and the field-of-view limits."""

THRUSTERS_SCHEMA: dict[str, Any] = {
    "title": "murkit.Thrusters",
    "type": "object",
    "properties": {
        "timestamp": dict(_TIME, description="Sample time"),
        "pwm": {
            "type": "array",
            "items": {"type": ["number", "null"]},
            "description": "PWM per thruster, µs",
        },
        "thrust": {
            "type": "array",
            "items": {"type": ["number", "null"]},
            "description": "thrust per thruster, N",
        },
    },
}
"""PWM commands and thrust of one module's thrusters."""


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _times_ns(t: np.ndarray, file: Path, start_ns: int = 0) -> list[int]:
    if t.size and start_ns + float(t[0]) * 1e9 < 0.0:
        raise DataError(
            "MCAP times are unsigned: trajectory times must not be negative", file=str(file), key="t"
        )
    return [start_ns + round(float(v) * 1e9) for v in t]


def _finite_or_none(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


def _encode(message: dict[str, Any]) -> bytes:
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")


class _Channels:
    """Schema and channel registration on one writer (each schema registered once)."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schemas: dict[str, int] = {}

    def channel(self, topic: str, schema: dict[str, Any]) -> int:
        name = schema["title"]
        if name not in self.schemas:
            data = json.dumps(schema, indent=None).encode("utf-8")
            self.schemas[name] = self.writer.register_schema(
                name=name, encoding=SchemaEncoding.JSONSchema, data=data
            )
        return int(
            self.writer.register_channel(
                topic=topic,
                message_encoding=MessageEncoding.JSON,
                schema_id=self.schemas[name],
                metadata={"frame_convention": "NED", "source": "murkit"},
            )
        )


def _add(writer: Writer, channel: int, ns: int, sequence: int, message: dict[str, Any]) -> None:
    writer.add_message(channel, log_time=ns, publish_time=ns, sequence=sequence, data=_encode(message))


def _write_trajectory(data: ResultData, writer: Writer, channels: _Channels, start_ns: int) -> None:
    times = _times_ns(data.t, data.folder / "trajectory.csv", start_ns)
    tf = channels.channel("/tf", FRAME_TRANSFORMS_SCHEMA)
    vel = {m.name: channels.channel(f"/{m.name}/velocity", BODY_VELOCITY_SCHEMA) for m in data.modules}
    att = {m.name: channels.channel(f"/{m.name}/attitude", EULER_SCHEMA) for m in data.modules}
    thr = {
        m.name: channels.channel(f"/{m.name}/thrusters", THRUSTERS_SCHEMA)
        for m in data.modules
        if m.pwm.shape[1] or m.thrust.shape[1]
    }
    for k, ns in enumerate(times):
        stamp = _stamp(ns)
        transforms = []
        for m in data.modules:
            p, q = m.p_nb_n[k], m.q_nb[k]
            transforms.append(
                {
                    "timestamp": stamp,
                    "parent_frame_id": WORLD_FRAME,
                    "child_frame_id": m.name,
                    "translation": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                    "rotation": {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])},
                }
            )
        _add(writer, tf, ns, k, {"transforms": transforms})
        for m in data.modules:
            nu = (float(v) for v in m.nu[k])
            _add(writer, vel[m.name], ns, k, {"timestamp": stamp, **dict(zip("uvwpqr", nu, strict=True))})
            euler = (float(v) for v in m.euler[k])
            _add(
                writer, att[m.name], ns, k, {"timestamp": stamp, **dict(zip(EULER_NAMES, euler, strict=True))}
            )
            if m.name in thr:
                message = {
                    "timestamp": stamp,
                    "pwm": _finite_or_none(m.pwm[k]),
                    "thrust": _finite_or_none(m.thrust[k]),
                }
                _add(writer, thr[m.name], ns, k, message)


def _write_bearings(
    table: dict[str, np.ndarray], file: Path, writer: Writer, channels: _Channels, start_ns: int
) -> None:
    times = _times_ns(table["t"], file, start_ns)
    fields = ("bearing", "limit_lo", "limit_hi")
    for cam in sorted({c[: -len(".bearing")] for c in table if c.endswith(".bearing")}):
        channel = channels.channel("/" + "/".join(cam.split(".", 1)) + "/bearing", BEARING_SCHEMA)
        cols = [table.get(f"{cam}.{f}") for f in fields]
        for k, ns in enumerate(times):
            message: dict[str, Any] = {"timestamp": _stamp(ns)}
            for f, col in zip(fields, cols, strict=True):
                if col is not None and math.isfinite(col[k]):
                    message[f] = float(col[k])
            _add(writer, channel, ns, k, message)


def _write_events(data: ResultData, writer: Writer, channels: _Channels, start_ns: int) -> None:
    channel = channels.channel("/events", LOG_SCHEMA)
    times = _times_ns(np.array([e.t for e in data.events]), data.folder / "summary.json", start_ns)
    for k, (event, ns) in enumerate(zip(data.events, times, strict=True)):
        message = {
            "timestamp": _stamp(ns),
            "level": LOG_LEVEL_INFO,
            "message": " ".join([event.type, *event.between]),
            "name": "murkit",
            "file": "summary.json",
            "line": 0,
        }
        _add(writer, channel, ns, k, message)


def _write(data: ResultData, writer: Writer, start_ns: int) -> None:
    channels = _Channels(writer)
    if data.modules:
        _write_trajectory(data, writer, channels, start_ns)
    if data.bearings is not None:
        _write_bearings(data.bearings, data.folder / "bearings.csv", writer, channels, start_ns)
    if data.events:
        _write_events(data, writer, channels, start_ns)
    if data.summary:
        writer.add_metadata(
            "murkit.summary", {str(k): json.dumps(v, separators=(",", ":")) for k, v in data.summary.items()}
        )


def export_mcap(result_dir: str | Path, path: str | Path | None = None) -> Path:
    """Write a result folder as an MCAP file (topics and schemas in the module docstring).

    Parameters
    ----------
    result_dir : str or Path
        A murkit result folder.
    path : str or Path, optional
        Output file; default ``result_dir/run.mcap`` (replaced if present).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    MurkitInputError
        If the folder is not a readable result folder or a time is negative.
    """
    data = load_result(result_dir)
    out = Path(path) if path is not None else data.folder / "run.mcap"
    atomic_write_bytes(out, _json_flavour(data, 0))
    return out


def _json_flavour(data: ResultData, start_ns: int) -> bytes:
    buffer = io.BytesIO()
    writer = Writer(buffer)
    writer.start(profile="", library=f"murkit {__version__}")
    _write(data, writer, start_ns)
    writer.finish()  # type: ignore[no-untyped-call]
    return buffer.getvalue()


McapFlavour = Literal["ros2", "json"]
"""``"ros2"``: ROS 2 messages in CDR; ``"json"``: JSON messages with JSON Schemas."""

MCAP_FLAVOURS: tuple[str, ...] = ("ros2", "json")


def parse_start_time(text: str) -> float:
    """Read a start time as the CLI takes it: ISO 8601 (UTC when no zone is given) or Unix seconds.

    Parameters
    ----------
    text : str
        E.g. ``2025-06-01T10:00:00Z``, ``2025-06-01 10:00:00+02:00`` or ``1748772000``.

    Returns
    -------
    float
        Seconds since the Unix epoch.

    Raises
    ------
    MurkitInputError
        If the text is neither form, or the time lies before 1970 or after 2038 (ROS 2 time is int32 s).
    """
    try:
        seconds = float(text)
    except ValueError:
        try:
            moment = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
        except ValueError:
            raise MurkitInputError(
                f"start time {text!r} is neither an ISO 8601 date-time (e.g. 2025-06-01T10:00:00Z) "
                "nor Unix seconds"
            ) from None
        if moment.tzinfo is None:
            moment = moment.replace(tzinfo=UTC)
        seconds = moment.timestamp()
    if not 0.0 <= seconds < 2.0**31:
        raise MurkitInputError(
            f"start time {text!r} is outside 1970-01-01 .. 2038-01-19 (ROS 2 stamps hold int32 seconds)"
        )
    return seconds


def default_start_time(data: ResultData) -> float:
    """When the run started, as well as the folder tells (Unix seconds).

    ``summary.json``'s ``started_at`` (ISO 8601) when present; else the time ``trajectory.csv`` (or
    ``summary.json``) was last written less the run's ``wall_time``.

    Parameters
    ----------
    data : ResultData
        The loaded folder.

    Returns
    -------
    float
        Seconds since the Unix epoch.
    """
    started = data.summary.get("started_at")
    if isinstance(started, str):
        try:
            return parse_start_time(started)
        except MurkitInputError:
            pass
    files = [data.folder / name for name in ("trajectory.csv", "summary.json")]
    written = max((os.stat(f).st_mtime for f in files if f.exists()), default=0.0)
    wall = data.summary.get("wall_time")
    if isinstance(wall, (int, float)) and not isinstance(wall, bool) and math.isfinite(wall) and wall > 0:
        written -= float(wall)
    return max(written, 0.0)


def seconds_to_ns(seconds: float) -> int:
    """Unix seconds as integer nanoseconds, exact to the float's own precision (no 2**53 rounding).

    Parameters
    ----------
    seconds : float
        Seconds since the epoch.

    Returns
    -------
    int
        Nanoseconds since the epoch.
    """
    whole = math.floor(seconds)
    return int(whole) * 1_000_000_000 + round((seconds - whole) * 1e9)


def write_mcap(
    result_dir: str | Path,
    path: str | Path | None = None,
    *,
    flavour: McapFlavour = "ros2",
    start_time: float | datetime | None = None,
) -> Path:
    """Write a result folder as an MCAP file, as ROS 2 writes it (default) or as JSON.

    Parameters
    ----------
    result_dir : str or Path
        A murkit result folder.
    path : str or Path, optional
        Output file; default ``result_dir/run.mcap`` (replaced if present: murkit's own output).
    flavour : {"ros2", "json"}
        ``"ros2"``: ``ros2msg`` schemas and CDR messages (:mod:`murkit.report.ros2_export`), readable by
        ``ros2 bag``, rosbags and Foxglove; ``"json"``: the JSON-Schema channels of :func:`export_mcap`.
    start_time : float or datetime, optional
        Time of ``t = 0``: Unix seconds or an aware datetime (naive means UTC); default
        :func:`default_start_time`.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    MurkitInputError
        If the folder is not a readable result folder, the flavour is unknown, or a time falls before 1970.
    """
    if flavour not in MCAP_FLAVOURS:
        raise MurkitInputError(f"unknown MCAP flavour {flavour!r}; choose one of {', '.join(MCAP_FLAVOURS)}")
    data = load_result(result_dir)
    if isinstance(start_time, datetime):
        moment = start_time if start_time.tzinfo is not None else start_time.replace(tzinfo=UTC)
        start = moment.timestamp()
    else:
        start = default_start_time(data) if start_time is None else float(start_time)
    start_ns = seconds_to_ns(start)
    if data.t.size and start_ns + float(data.t[0]) * 1e9 < 0.0:
        raise DataError(
            "MCAP times are unsigned: the start time plus the first sample time is before 1970",
            file=str(data.folder / "trajectory.csv"),
            key="t",
        )
    out = Path(path) if path is not None else data.folder / "run.mcap"
    if flavour == "json":
        payload = _json_flavour(data, start_ns)
    else:
        from murkit.report.ros2_export import write_ros2

        payload = write_ros2(data, start_ns)
    atomic_write_bytes(out, payload)
    return out
