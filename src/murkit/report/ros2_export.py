"""A result folder as ROS 2 writes it: MCAP with ``ros2msg`` schemas and CDR messages (``mcap-ros2-support``).

Frames (REP 103 / REP 105), all in ``/tf_static`` or ``/tf``::

    world                         ENU (x East, y North, z Up): the fixed frame for RViz and Foxglove
    └── world_ned                 NED (x North, y East, z Down), static: murkit's {n}
        ├── <m>/base_link_frd     module m's body frame {b} (x Forward, y Right, z Down), from trajectory.csv
        │   └── <m>/base_link     the same body in REP 103's FLU (x Forward, y Left, z Up), static
        └── assembly/base_link_frd   the controlled assembly's frame {a}, from control.csv (when present)

Topics (message times ``start + t``, ns; each message's header stamp is the same time):

- ``/tf_static`` (``tf2_msgs/msg/TFMessage``): ``world -> world_ned`` (rotation pi about (1, 1, 0)/sqrt 2) and
  per module ``<m>/base_link_frd -> <m>/base_link`` (rotation pi about x), once at the first sample.
- ``/tf``: per sample ``world_ned -> <m>/base_link_frd`` with translation ``p_nb_n`` (m) and rotation ``q_nb``.
- ``/<m>/odom`` (``nav_msgs/msg/Odometry``): pose of ``<m>/base_link`` in ``world`` (ENU position, FLU body
  attitude) and its twist in ``<m>/base_link`` (FLU: ``u, -v, -w`` m/s and ``p, -q, -r`` rad/s).
- ``/<m>/odom_ned`` (``nav_msgs/msg/Odometry``): murkit's own values, ``p_nb_n`` and ``q_nb`` in
  ``world_ned``, twist ``nu`` in ``<m>/base_link_frd``.
- ``/<m>/thrusters/pwm`` and ``/<m>/thrusters/thrust`` (``std_msgs/msg/Float64MultiArray``), when the CSV
  has them: PWM (µs) and thrust (N) in CSV order; the dimension label names the columns (``pwm1 ... pwm6``).
  Rows where every value is empty (no PWM input yet) are left out.
- ``/<m>/constraint_wrench`` (``geometry_msgs/msg/WrenchStamped``, frame ``<m>/base_link_frd``): the weld
  wrench of ``constraint_forces.csv`` (N, N m).
- ``/<v>/applied_wrench`` (``geometry_msgs/msg/WrenchStamped``, frame ``<v>/base_link_frd``): a docking run's
  input of ``inputs.csv`` (``X``, ``Y``, ``N``; the other components zero).
- ``/assembly/...`` from ``control.csv`` (runs under the assembly controller), at each control call: ``/tf``
  ``world_ned -> assembly/base_link_frd`` (the assembly frame {a}: combined CoM, reference module's axes, from
  ``x y z roll pitch yaw``); ``/assembly/reference`` (``geometry_msgs/msg/PoseStamped`` in ``world_ned``:
  ``x_ref y_ref z_ref``, heading ``yaw_ref``); ``/assembly/commanded_wrench``, ``/assembly/achieved_wrench``
  and ``/assembly/detector_residual`` (``geometry_msgs/msg/WrenchStamped`` in ``assembly/base_link_frd``:
  ``tau_*``, ``achieved_*``, ``residual_*``, N and N m); ``/assembly/control_status``
  (``std_msgs/msg/Float64MultiArray``: ``position_error`` m, ``yaw_error`` rad, ``saturated``, ``failed``,
  ``modules``). Each is written when its columns are in the file.
- ``/<v>/<camera>/bearing`` (``std_msgs/msg/Float64MultiArray``): ``bearing, limit_lo, limit_hi`` (rad).
- ``/events`` (``rcl_interfaces/msg/Log``): one message per summary event (WARN for faults, else INFO).
- ``/scene`` (``foxglove_msgs/msg/SceneUpdate``): hull boxes and heading arrows locked to each
  ``<m>/base_link_frd``, camera cones (``CONE_RANGE`` long), and a marker at each weld while it exists.

``summary.json`` is the metadata record ``murkit.summary`` (values JSON-encoded), as in the JSON flavour.

The messages of one sample (:func:`pose_transforms`, :func:`odometry_messages`, :func:`event_message`) and the
scene's entities (:func:`hull_entity`, :func:`cone_entity`, :func:`weld_entity`) are built by functions of
their own, which the live view (:mod:`murkit.report.live`) shares with the file.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from mcap_ros2.writer import Writer

from murkit.backend import NUMPY
from murkit.kinematics.rotations import quat_from_zyx, quat_mult
from murkit.report import ros2_schemas as msgs
from murkit.report.result_data import Camera, Event, ModuleTrack, ResultData

WORLD_FRAME: str = "world"
"""The fixed ENU frame (REP 103)."""

WORLD_NED_FRAME: str = "world_ned"
"""murkit's NED frame {n}, a static child of ``world``."""

Q_ENU_NED: np.ndarray = np.array([0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0])
"""Rotation ``world -> world_ned`` (scalar first): NED axes in ENU, x_N = y_E, y_N = x_E, z_N = -z_E."""

Q_FRD_FLU: np.ndarray = np.array([0.0, 1.0, 0.0, 0.0])
"""Rotation ``base_link_frd -> base_link`` (scalar first): pi about x."""

ASSEMBLY_FRAME: str = "assembly/base_link_frd"
"""The controlled assembly's frame {a} (combined CoM, reference module's FRD axes), from ``control.csv``."""

CONTROL_WRENCHES: tuple[tuple[str, str], ...] = (
    ("tau", "commanded_wrench"),
    ("achieved", "achieved_wrench"),
    ("residual", "detector_residual"),
)
"""``control.csv`` column prefix (``<prefix>_X`` ... ``_N``) and the ``/assembly/<topic>`` it is written to."""

CONTROL_STATUS: tuple[str, ...] = ("position_error", "yaw_error", "saturated", "failed", "modules")
"""``control.csv`` columns of ``/assembly/control_status``, in this order."""

CONE_RANGE: float = 2.0
"""Length of a drawn camera cone, m (display only)."""

CONE_ARC_POINTS: int = 9
"""Points along the arc that closes a drawn camera cone."""

MODULE_COLOURS: tuple[tuple[float, float, float], ...] = (
    (0.12, 0.47, 0.71),
    (1.0, 0.5, 0.05),
    (0.17, 0.63, 0.17),
    (0.84, 0.15, 0.16),
    (0.58, 0.4, 0.74),
    (0.55, 0.34, 0.29),
)
"""Hull colours, one per module in column order (cycled)."""


def frd_frame(module: str) -> str:
    """Name of module ``module``'s FRD body frame."""
    return f"{module}/base_link_frd"


def flu_frame(module: str) -> str:
    """Name of module ``module``'s REP 103 (FLU) body frame."""
    return f"{module}/base_link"


def enu_position(p_nb_n: np.ndarray) -> np.ndarray:
    """NED positions (..., 3) as ENU positions (East, North, Up), m."""
    p = np.asarray(p_nb_n, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def enu_flu_quaternion(q_nb: np.ndarray) -> np.ndarray:
    """Attitude of the FLU body in ENU, ``q_enu_ned (x) q_nb (x) q_frd_flu`` (scalar first), per row."""
    q = np.atleast_2d(np.asarray(q_nb, dtype=float))
    out = [quat_mult(NUMPY, quat_mult(NUMPY, Q_ENU_NED, row), Q_FRD_FLU) for row in q]
    return np.array(out)


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(ns: int, frame: str) -> dict[str, Any]:
    return {"stamp": _stamp(ns), "frame_id": frame}


def _xyz(v: Any) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q: Any) -> dict[str, float]:
    """Scalar-first ``[w, x, y, z]`` as a ``geometry_msgs/Quaternion``."""
    return {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}


def _transform(ns: int, parent: str, child: str, p: Any, q: Any) -> dict[str, Any]:
    return {
        "header": _header(ns, parent),
        "child_frame_id": child,
        "transform": {"translation": _xyz(p), "rotation": _quat(q)},
    }


def _odometry(ns: int, frame: str, child: str, p: Any, q: Any, nu: Any) -> dict[str, Any]:
    zeros = [0.0] * 36
    return {
        "header": _header(ns, frame),
        "child_frame_id": child,
        "pose": {"pose": {"position": _xyz(p), "orientation": _quat(q)}, "covariance": zeros},
        "twist": {"twist": {"linear": _xyz(nu[0:3]), "angular": _xyz(nu[3:6])}, "covariance": zeros},
    }


def _multi_array(label: str, values: Any) -> dict[str, Any]:
    data = [float(v) for v in values]
    return {
        "layout": {"dim": [{"label": label, "size": len(data), "stride": len(data)}], "data_offset": 0},
        "data": data,
    }


def _colour(k: int, alpha: float) -> dict[str, float]:
    r, g, b = MODULE_COLOURS[k % len(MODULE_COLOURS)]
    return {"r": r, "g": g, "b": b, "a": alpha}


_IDENTITY_POSE: dict[str, Any] = {
    "position": {"x": 0.0, "y": 0.0, "z": 0.0},
    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
}


@dataclass
class _Out:
    """The writer, its registered schemas and the time offset of one export."""

    writer: Writer
    start_ns: int
    schemas: dict[str, Any] = field(default_factory=dict)
    sequences: dict[str, int] = field(default_factory=dict)

    def ns(self, t: float) -> int:
        return self.start_ns + round(float(t) * 1e9)

    def write(self, topic: str, datatype: str, ns: int, message: dict[str, Any]) -> None:
        if datatype not in self.schemas:
            self.schemas[datatype] = self.writer.register_msgdef(datatype, msgs.msgdef(datatype))
        seq = self.sequences.get(topic, 0)
        self.sequences[topic] = seq + 1
        self.writer.write_message(
            topic, self.schemas[datatype], message, log_time=ns, publish_time=ns, sequence=seq
        )


Message = tuple[str, str, dict[str, Any]]
"""One message to write: ``(topic, datatype, message)`` with the message as a dict of ROS 2 fields."""


def static_transforms(ns: int, names: Sequence[str]) -> Message:
    """The ``/tf_static`` message: ``world -> world_ned`` and every module's ``base_link_frd -> base_link``.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    names : sequence of str
        Module names.
    """
    transforms = [_transform(ns, WORLD_FRAME, WORLD_NED_FRAME, (0.0, 0.0, 0.0), Q_ENU_NED)]
    transforms += [_transform(ns, frd_frame(m), flu_frame(m), (0.0, 0.0, 0.0), Q_FRD_FLU) for m in names]
    return ("/tf_static", msgs.TF_MESSAGE, {"transforms": transforms})


def pose_transforms(ns: int, poses: Sequence[tuple[str, Any, Any]]) -> Message:
    """The ``/tf`` message of one sample: ``world_ned -> <m>/base_link_frd`` per module.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    poses : sequence of (name, p_nb_n (3,) m, q_nb (4,) scalar first)
        Each module's pose in NED.
    """
    transforms = [_transform(ns, WORLD_NED_FRAME, frd_frame(name), p, q) for name, p, q in poses]
    return ("/tf", msgs.TF_MESSAGE, {"transforms": transforms})


def odometry_messages(ns: int, name: str, p_nb_n: Any, q_nb: Any, nu: Any) -> list[Message]:
    """The two odometry messages of one module at one sample: ``/<m>/odom_ned`` (NED/FRD) and ``/<m>/odom``.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    name : str
        Module name.
    p_nb_n : (3,) array_like
        Position in NED, m.
    q_nb : (4,) array_like
        Attitude body to NED, scalar first.
    nu : (6,) array_like
        Body velocity ``[u, v, w, p, q, r]`` in FRD, m/s and rad/s.
    """
    nu = np.asarray(nu, dtype=float)
    q_enu = enu_flu_quaternion(q_nb)[0]
    odom_ned = _odometry(ns, WORLD_NED_FRAME, frd_frame(name), p_nb_n, q_nb, nu)
    odom = _odometry(ns, WORLD_FRAME, flu_frame(name), enu_position(p_nb_n), q_enu, _flu_twist(nu))
    return [(f"/{name}/odom_ned", msgs.ODOMETRY, odom_ned), (f"/{name}/odom", msgs.ODOMETRY, odom)]


def _write_static(data: ResultData, out: _Out) -> None:
    ns = out.ns(data.t[0])
    out.write(*_at(static_transforms(ns, data.module_names), ns))


def _at(message: Message, ns: int) -> tuple[str, str, int, dict[str, Any]]:
    """``(topic, datatype, ns, message)``: the arguments of :meth:`_Out.write`."""
    return (message[0], message[1], ns, message[2])


def _flu_twist(nu: np.ndarray) -> np.ndarray:
    return np.asarray(nu * np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0]))


def _write_module_topics(m: ModuleTrack, k: int, ns: int, out: _Out) -> None:
    for message in odometry_messages(ns, m.name, m.p_nb_n[k], m.q_nb[k], m.nu[k]):
        out.write(*_at(message, ns))
    for kind, values, ids in (("pwm", m.pwm, m.pwm_ids), ("thrust", m.thrust, m.thrust_ids)):
        if values.shape[1] and np.any(np.isfinite(values[k])):
            label = ",".join(f"{kind}{i}" for i in ids)
            out.write(
                f"/{m.name}/thrusters/{kind}", msgs.FLOAT64_MULTI_ARRAY, ns, _multi_array(label, values[k])
            )


def _write_trajectory(data: ResultData, out: _Out) -> None:
    for k, t in enumerate(data.t):
        ns = out.ns(t)
        out.write(*_at(pose_transforms(ns, [(m.name, m.p_nb_n[k], m.q_nb[k]) for m in data.modules]), ns))
        for m in data.modules:
            _write_module_topics(m, k, ns, out)


def _write_wrenches(
    table: dict[str, np.ndarray], names: tuple[str, ...], columns: tuple[str, ...], topic: str, out: _Out
) -> None:
    """WrenchStamped per module from ``<m>.<col>`` columns (``columns``: the six names, "" for zero)."""
    for name in names:
        cols = [table.get(f"{name}.{c}") if c else None for c in columns]
        if all(c is None for c in cols):
            continue
        block = np.column_stack([c if c is not None else np.zeros_like(table["t"]) for c in cols])
        for k, t in enumerate(table["t"]):
            ns = out.ns(t)
            message = {
                "header": _header(ns, frd_frame(name)),
                "wrench": {"force": _xyz(block[k, 0:3]), "torque": _xyz(block[k, 3:6])},
            }
            out.write(f"/{name}/{topic}", msgs.WRENCH_STAMPED, ns, message)


def _columns(table: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray | None:
    """The columns ``names`` of ``table`` as an (N, len(names)) block, or None unless every one is there."""
    if not all(c in table for c in names):
        return None
    return np.column_stack([table[c] for c in names])


def _write_control(table: dict[str, np.ndarray], out: _Out) -> None:
    """The assembly controller's log (``control.csv``) as TF, pose, wrench and status messages."""
    t = table["t"]
    pose = _columns(table, ("x", "y", "z", "roll", "pitch", "yaw"))
    reference = _columns(table, ("x_ref", "y_ref", "z_ref", "yaw_ref"))
    wrenches = [
        (topic, _columns(table, tuple(f"{p}_{c}" for c in "XYZKMN"))) for p, topic in CONTROL_WRENCHES
    ]
    status = [c for c in CONTROL_STATUS if c in table]
    q_a = None if pose is None else np.asarray(quat_from_zyx(NUMPY, pose[:, 3], pose[:, 4], pose[:, 5]))
    q_ref = None
    if reference is not None:
        zero = np.zeros_like(t)
        q_ref = np.asarray(quat_from_zyx(NUMPY, zero, zero, reference[:, 3]))
    for k, tk in enumerate(t):
        ns = out.ns(tk)
        if pose is not None and q_a is not None:
            tf = _transform(ns, WORLD_NED_FRAME, ASSEMBLY_FRAME, pose[k, 0:3], q_a[k])
            out.write("/tf", msgs.TF_MESSAGE, ns, {"transforms": [tf]})
        if reference is not None and q_ref is not None:
            message = {
                "header": _header(ns, WORLD_NED_FRAME),
                "pose": {"position": _xyz(reference[k, 0:3]), "orientation": _quat(q_ref[k])},
            }
            out.write("/assembly/reference", msgs.POSE_STAMPED, ns, message)
        for topic, block in wrenches:
            if block is not None:
                wrench = {
                    "header": _header(ns, ASSEMBLY_FRAME),
                    "wrench": {"force": _xyz(block[k, 0:3]), "torque": _xyz(block[k, 3:6])},
                }
                out.write(f"/assembly/{topic}", msgs.WRENCH_STAMPED, ns, wrench)
        if status:
            row = [table[c][k] for c in status]
            out.write(
                "/assembly/control_status", msgs.FLOAT64_MULTI_ARRAY, ns, _multi_array(",".join(status), row)
            )


def _write_bearings(table: dict[str, np.ndarray], out: _Out) -> None:
    fields = ("bearing", "limit_lo", "limit_hi")
    for cam in sorted({c[: -len(".bearing")] for c in table if c.endswith(".bearing")}):
        topic = "/" + "/".join(cam.split(".", 1)) + "/bearing"
        block = np.column_stack([table.get(f"{cam}.{f}", np.full_like(table["t"], np.nan)) for f in fields])
        for k, t in enumerate(table["t"]):
            out.write(topic, msgs.FLOAT64_MULTI_ARRAY, out.ns(t), _multi_array(",".join(fields), block[k]))


def event_message(ns: int, event: Event) -> Message:
    """The ``/events`` message (``rcl_interfaces/msg/Log``) of one event: WARN for faults, else INFO.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    event : Event
        The event (type, modules concerned, details).
    """
    text = " ".join([event.type, *event.between, *(f"{k}={v}" for k, v in event.details)])
    message = {
        "stamp": _stamp(ns),
        "level": msgs.LOG_WARN if event.type.startswith("fault") else msgs.LOG_INFO,
        "name": "murkit",
        "msg": text,
        "file": "summary.json",
        "function": "",
        "line": 0,
    }
    return ("/events", msgs.LOG, message)


def _write_events(data: ResultData, out: _Out) -> None:
    for event in data.events:
        ns = out.ns(event.t)
        out.write(*_at(event_message(ns, event), ns))


def _entity(ns: int, frame: str, entity_id: str, **primitives: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "timestamp": _stamp(ns),
        "frame_id": frame,
        "id": entity_id,
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": True,
        **primitives,
    }


def hull_entity(ns: int, k: int, name: str, size: Sequence[float]) -> dict[str, Any]:
    """The ``SceneEntity`` of module ``name`` (the ``k``-th): its hull box and a heading arrow, on its FRD frame.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    k : int
        Module number (picks the colour).
    name : str
        Module name.
    size : (3,) sequence of float
        Box length, width, height, m.
    """
    length = size[0]
    cube = {"pose": _IDENTITY_POSE, "size": _xyz(size), "color": _colour(k, 0.6)}
    arrow = {
        "pose": _IDENTITY_POSE,
        "shaft_length": 0.6 * length,
        "shaft_diameter": 0.04 * length,
        "head_length": 0.2 * length,
        "head_diameter": 0.1 * length,
        "color": _colour(k, 1.0),
    }
    return _entity(ns, frd_frame(name), f"hull/{name}", cubes=[cube], arrows=[arrow])


def cone_entity(ns: int, cam: Camera) -> dict[str, Any]:
    """A camera's ``SceneEntity``: a wedge in the body x-y plane about its axis (mounting angle about body z).

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    cam : Camera
        The camera (``CONE_RANGE`` long, its half-angle wide).
    """
    angles = np.linspace(
        cam.mounting_angle - cam.half_angle, cam.mounting_angle + cam.half_angle, CONE_ARC_POINTS
    )
    arc = [{"x": CONE_RANGE * math.cos(a), "y": CONE_RANGE * math.sin(a), "z": 0.0} for a in angles]
    origin = {"x": 0.0, "y": 0.0, "z": 0.0}
    line = {
        "type": msgs.LINE_STRIP,
        "pose": _IDENTITY_POSE,
        "thickness": 0.02,
        "scale_invariant": False,
        "points": [origin, *arc, origin],
        "color": {"r": 1.0, "g": 0.85, "b": 0.1, "a": 0.9},
    }
    return _entity(ns, frd_frame(cam.vehicle), f"camera/{cam.vehicle}/{cam.name}", lines=[line])


def weld_entity(ns: int, between: tuple[str, str], point_a: Sequence[float]) -> dict[str, Any]:
    """The ``SceneEntity`` of a weld: a sphere at the common point, on module ``a``'s FRD frame.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    between : (a, b)
        The welded modules.
    point_a : (3,) sequence of float
        The common point in ``a``'s body frame, m.
    """
    a, b = between
    sphere = {
        "pose": {"position": _xyz(point_a), "orientation": _IDENTITY_POSE["orientation"]},
        "size": {"x": 0.08, "y": 0.08, "z": 0.08},
        "color": {"r": 0.9, "g": 0.1, "b": 0.1, "a": 1.0},
    }
    return _entity(ns, frd_frame(a), f"connection/{a}-{b}", spheres=[sphere])


def weld_deletion(ns: int, between: tuple[str, str]) -> dict[str, Any]:
    """The ``SceneUpdate`` that removes a weld's entity (:func:`weld_entity`) when the weld breaks.

    Parameters
    ----------
    ns : int
        Stamp, ns since the Unix epoch.
    between : (a, b)
        The modules, in the order :func:`weld_entity` was given them.
    """
    deletion = {
        "timestamp": _stamp(ns),
        "type": msgs.SCENE_ENTITY_DELETION_MATCHING_ID,
        "id": f"connection/{between[0]}-{between[1]}",
    }
    return {"deletions": [deletion], "entities": []}


def _write_scene(data: ResultData, out: _Out) -> None:
    ns0 = out.ns(data.t[0])
    entities = [hull_entity(ns0, k, m.name, m.size) for k, m in enumerate(data.modules)]
    entities += [cone_entity(ns0, cam) for cam in data.cameras]
    updates: list[tuple[int, dict[str, Any]]] = [(ns0, {"deletions": [], "entities": entities})]
    t_end = float(data.t[-1])
    for span in data.connections:
        ns_on = out.ns(span.t_on)
        updates.append(
            (ns_on, {"deletions": [], "entities": [weld_entity(ns_on, span.between, span.point_a)]})
        )
        if span.t_off < t_end:
            ns_off = out.ns(span.t_off)
            updates.append((ns_off, weld_deletion(ns_off, span.between)))
    for ns, message in sorted(updates, key=lambda u: u[0]):
        out.write("/scene", msgs.SCENE_UPDATE, ns, message)


def write_ros2(data: ResultData, start_ns: int) -> bytes:
    """Encode a loaded result folder as a ROS 2 MCAP file (topics and frames in the module docstring).

    Parameters
    ----------
    data : ResultData
        The folder, as :func:`murkit.report.load_result` reads it.
    start_ns : int
        Time of ``t = 0`` of the run, ns since the Unix epoch (UTC).

    Returns
    -------
    bytes
        The MCAP file.
    """
    buffer = io.BytesIO()
    writer = Writer(buffer)
    out = _Out(writer=writer, start_ns=start_ns)
    if data.modules:
        _write_static(data, out)
        _write_scene(data, out)
        _write_trajectory(data, out)
    if data.constraint_forces is not None:
        forces = ("fc_X", "fc_Y", "fc_Z", "fc_K", "fc_M", "fc_N")
        _write_wrenches(data.constraint_forces, data.module_names, forces, "constraint_wrench", out)
    if data.inputs is not None:
        planar = ("X", "Y", "", "", "", "N")
        _write_wrenches(data.inputs, data.module_names, planar, "applied_wrench", out)
    if data.control is not None:
        _write_control(data.control, out)
    if data.bearings is not None:
        _write_bearings(data.bearings, out)
    if data.events:
        _write_events(data, out)
    if data.summary:
        writer.add_metadata(
            "murkit.summary", {str(k): json.dumps(v, separators=(",", ":")) for k, v in data.summary.items()}
        )
    writer.finish()  # type: ignore[no-untyped-call]
    return buffer.getvalue()
