"""control.csv in the ROS 2 MCAP, read back by the mcap ROS 2 decoder and by rosbags, against the file.

The log is hand-written with a distinct known value in every column (so a swapped or dropped column shows),
beside the two-circle trajectory of ``report_fixtures``. Checked per control call and per reader: the
commanded, achieved and residual wrenches (``geometry_msgs/WrenchStamped`` in the assembly frame) equal the
``tau_*``, ``achieved_*``, ``residual_*`` columns; the reference (``geometry_msgs/PoseStamped`` in
``world_ned``) has the reference position and a pure yaw rotation of ``yaw_ref``; the assembly frame on ``/tf``
has the pose columns as translation and the rotation SciPy builds from the zyx Euler angles (an independent
implementation of ``Rz(yaw) Ry(pitch) Rx(roll)``); the status array holds the error and flag columns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from report_fixtures import write_circle_result, write_table
from rosbags.highlevel import AnyReader
from scipy.spatial.transform import Rotation

from murkit.report import write_mcap
from murkit.results import read_csv

START = 1_750_000_000.0  # s since the epoch
START_NS = 1_750_000_000_000_000_000
CSV_TOL = 1e-9  # the fixture writes 12 significant digits
ROT_TOL = 1e-9  # rotation-matrix entries from 12-digit angles
CONTROL_DT = 0.1  # s, control period of the hand-written log
AXES = "XYZKMN"
WRENCH_TOPICS = (
    ("tau", "/assembly/commanded_wrench"),
    ("achieved", "/assembly/achieved_wrench"),
    ("residual", "/assembly/detector_residual"),
)
STATUS = ("position_error", "yaw_error", "saturated", "failed", "modules")


def _control_table(t: np.ndarray) -> dict[str, np.ndarray]:
    """Every control.csv column of the spec with its own known signal."""
    cols: dict[str, np.ndarray] = {"t": t}
    cols |= {"x_ref": 3.0 + 0 * t, "y_ref": -2.0 + 0.1 * t, "z_ref": 1.5 + 0 * t, "yaw_ref": 0.2 * t - 1.0}
    cols |= {"x": 2.0 * np.cos(t), "y": 2.0 * np.sin(t), "z": 1.4 + 0.01 * t}
    cols |= {"roll": 0.1 * np.sin(t), "pitch": -0.05 * np.cos(t), "yaw": 0.4 * t - 2.5}
    cols |= {"position_error": np.exp(-t), "yaw_error": 0.1 * np.cos(t)}
    for j, prefix in enumerate(("tau", "achieved", "residual")):
        for i, c in enumerate(AXES):
            cols[f"{prefix}_{c}"] = (10.0 * j + i + 1.0) * np.cos(t + i)
    cols |= {"saturated": (t > 3.0).astype(float), "failed": (t > 4.0).astype(float), "modules": 2 + 0 * t}
    return cols


@pytest.fixture(scope="module")
def control_bag(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = write_circle_result(tmp_path_factory.mktemp("ros2ctl") / "run", duration=5.0, thrusters=False)
    table = _control_table(np.arange(0.0, 5.0 + 1e-9, CONTROL_DT))
    write_table(folder / "control.csv", list(table), np.column_stack(list(table.values())))
    path = write_mcap(folder, folder / "ros2.mcap", start_time=START)
    decoded: dict[str, list[Any]] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, ros in reader.iter_decoded_messages(log_time_order=True):
            decoded.setdefault(channel.topic, []).append(ros)
    via_rosbags: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            via_rosbags.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    # compared with the CSV as written (12 significant digits), not with the arrays above
    return {"csv": read_csv(folder / "control.csv"), "readers": (decoded, via_rosbags)}


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def _rot(q: Any) -> np.ndarray:
    return Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def test_wrenches_equal_the_control_columns(control_bag: dict[str, Any]) -> None:
    """One WrenchStamped per control call and topic, stamped start + t, in the assembly frame; force and
    torque are the ``<prefix>_X..N`` columns."""
    csv = control_bag["csv"]
    for messages in control_bag["readers"]:
        for prefix, topic in WRENCH_TOPICS:
            got = messages[topic]
            assert len(got) == csv["t"].size
            assert {w.header.frame_id for w in got} == {"assembly/base_link_frd"}
            assert [_stamp_ns(w.header.stamp) for w in got] == [START_NS + round(t * 1e9) for t in csv["t"]]
            values = np.array([np.r_[_vec(w.wrench.force), _vec(w.wrench.torque)] for w in got])
            want = np.column_stack([csv[f"{prefix}_{c}"] for c in AXES])
            np.testing.assert_allclose(values, want, atol=CSV_TOL)


def test_reference_pose_and_status(control_bag: dict[str, Any]) -> None:
    """PoseStamped in world_ned at the reference position, rotated by yaw_ref about NED z (SciPy's Rz); the
    status array labels and values equal the error and flag columns."""
    csv = control_bag["csv"]
    for messages in control_bag["readers"]:
        refs = messages["/assembly/reference"]
        assert {r.header.frame_id for r in refs} == {"world_ned"}
        for k, r in enumerate(refs):
            want = [csv["x_ref"][k], csv["y_ref"][k], csv["z_ref"][k]]
            np.testing.assert_allclose(_vec(r.pose.position), want, atol=CSV_TOL)
            rz = Rotation.from_euler("z", csv["yaw_ref"][k]).as_matrix()
            np.testing.assert_allclose(_rot(r.pose.orientation), rz, atol=ROT_TOL)
        status = messages["/assembly/control_status"]
        assert status[0].layout.dim[0].label == ",".join(STATUS)
        got = np.array([list(s.data) for s in status])
        np.testing.assert_allclose(got, np.column_stack([csv[c] for c in STATUS]), atol=CSV_TOL)


def test_assembly_frame_is_in_the_tf_tree(control_bag: dict[str, Any]) -> None:
    """/tf world_ned -> assembly/base_link_frd at each control call: translation x y z, rotation
    Rz(yaw) Ry(pitch) Rx(roll) built by SciPy ('ZYX', intrinsic); the module transforms are still there."""
    csv = control_bag["csv"]
    for messages in control_bag["readers"]:
        assembly = [
            (tf, _stamp_ns(tf.header.stamp))
            for msg in messages["/tf"]
            for tf in msg.transforms
            if tf.child_frame_id == "assembly/base_link_frd"
        ]
        assert len(assembly) == csv["t"].size
        children = {tf.child_frame_id for msg in messages["/tf"] for tf in msg.transforms}
        assert children == {"A/base_link_frd", "B/base_link_frd", "assembly/base_link_frd"}
        for k, (tf, ns) in enumerate(assembly):
            assert tf.header.frame_id == "world_ned"
            assert ns == START_NS + round(csv["t"][k] * 1e9)
            xyz = [csv["x"][k], csv["y"][k], csv["z"][k]]
            np.testing.assert_allclose(_vec(tf.transform.translation), xyz, atol=CSV_TOL)
            euler = [csv["yaw"][k], csv["pitch"][k], csv["roll"][k]]
            R = Rotation.from_euler("ZYX", euler).as_matrix()
            np.testing.assert_allclose(_rot(tf.transform.rotation), R, atol=ROT_TOL)


def test_a_log_without_the_wrench_columns_writes_only_what_it_has(tmp_path: Path) -> None:
    """A control.csv holding only t and position_error gives only the status topic, with that one column."""
    folder = write_circle_result(tmp_path / "run", duration=0.5, thrusters=False)
    t = np.arange(0.0, 0.5 + 1e-9, CONTROL_DT)
    write_table(folder / "control.csv", ["t", "position_error"], np.column_stack([t, 0.5 * t]))
    path = write_mcap(folder, folder / "ros2.mcap", start_time=START)
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        topics = [c.topic for _, c, _, _ in reader.iter_decoded_messages()]
    assert {t for t in topics if t.startswith("/assembly")} == {"/assembly/control_status"}
    assert topics.count("/assembly/control_status") == t.size
