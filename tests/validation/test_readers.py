"""Measured-run readers: CSV (documented columns) and ROS 1 / ROS 2 bags (spec 04, "Data logs")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from murkit.errors import DataError
from murkit.validation.readers import (
    bag_run_columns,
    bag_topics,
    read_bag_commands,
    read_bag_poses,
    read_run_csv,
)

STAMP_TOL = 1e-9
"""Header stamps are integer nanoseconds: converting back to seconds loses at most 1 ns."""

VALUE_TOL = 1e-12
"""float64 fields round-trip exactly; the tolerance only absorbs quaternion normalisation."""


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


GOOD = "t,A.x,A.yaw\n0.0,0.0,0.1\n0.005,0.001,0.1\n0.01,0.002,0.11\n"


def test_reads_documented_columns(tmp_path):
    """A small run is read column by column (reference: the literal file)."""
    cols = read_run_csv(_write(tmp_path / "run.csv", GOOD))
    assert list(cols) == ["t", "A.x", "A.yaw"]
    assert np.array_equal(cols["A.x"], [0.0, 0.001, 0.002])


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("t,A.x\n0,1\n0.1,2\n0.2,3\n", "A.yaw", "missing"),  # required column absent
        ("A.x,A.yaw\n1,0\n2,0\n3,0\n", "t", "missing"),  # no time column
        ("t,A.x,A.yaw\n0,0,0\n0.2,0,0\n0.1,0,0\n", "t", "strictly increasing"),
        ("t,A.x,A.yaw\n0,0,0\n0.1,0,0\n", "t", "too few"),
        ("t,A.x,A.yaw\n0,0,0\n0.1,nan,0\n0.2,0,0\n", "A.x", "NaN"),
        ("t,A.x,A.yaw\n0,0,0\n0.1,,0\n0.2,0,0\n", "A.x", "missing"),  # empty cell
        ("t,A.x,A.yaw\n0,0,0\n0.1,abc,0\n0.2,0,0\n", "A.x", "not a number"),
        ("t,A.x,A.x\n0,0,0\n0.1,0,0\n0.2,0,0\n", "A.x", "duplicate"),
    ],
)
def test_malformed_csv_names_file_and_column(tmp_path, text, key, words):
    """Each malformed file gives a DataError whose message names the file and the offending column."""
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(DataError) as err:
        read_run_csv(path, required=("A.yaw",))
    assert err.value.file == str(path) and err.value.key == key
    assert words in str(err.value) and str(path) in str(err.value) and key in str(err.value)


def test_nan_allowed_for_dropout_columns_and_other_errors(tmp_path):
    """NaN is accepted only in the named dropout columns; ragged rows and missing files are refused."""
    path = _write(tmp_path / "drop.csv", "t,A.x\n0,0\n0.1,\n0.2,0.2\n")
    assert np.isnan(read_run_csv(path, allow_nan=("A.x",))["A.x"][1])
    with pytest.raises(DataError, match="fields"):
        read_run_csv(_write(tmp_path / "ragged.csv", "t,A.x\n0,0\n0.1\n0.2,0\n"))
    with pytest.raises(DataError, match="not found"):
        read_run_csv(tmp_path / "absent.csv")
    with pytest.raises(DataError, match="empty"):
        read_run_csv(_write(tmp_path / "empty.csv", ""))


# bags -------------------------------------------------------------------------------------------------
T_POSE = np.arange(0.0, 1.0, 0.005) + 1000.0  # 200 Hz, header stamps
T_PWM = np.arange(0.0, 1.0, 0.02) + 1000.0 + 0.003  # 50 Hz, receive stamps on another clock phase


def _pose_msg(ts, k, ros1):
    t = T_POSE[k]
    yaw = 3.0 + 0.8 * (t - 1000.0)  # wraps through pi
    ns = round(t * 1e9)
    stamp = ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    hkw = {"seq": k} if ros1 else {}
    header = ts.types["std_msgs/msg/Header"](**hkw, stamp=stamp, frame_id="world")
    pose = ts.types["geometry_msgs/msg/Pose"](
        position=ts.types["geometry_msgs/msg/Point"](x=0.3 * (t - 1000.0), y=-0.1, z=0.5),
        orientation=ts.types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)
        ),
    )
    return ts.types["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)


def _pwm_msg(ts, k):
    layout = ts.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    value = 1500.0 if T_PWM[k] < 1000.5 else 1700.0
    return ts.types["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array([value, 3000.0 - value]))


def _write_bag(path: Path, ros1: bool) -> Path:
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    pose_t, pwm_t = "geometry_msgs/msg/PoseStamped", "std_msgs/msg/Float64MultiArray"
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    with writer as w:
        c_pose = w.add_connection("/mocap/pose", pose_t, typestore=ts)
        c_pwm = w.add_connection("/pwm", pwm_t, typestore=ts)
        events = [(t, 0, k) for k, t in enumerate(T_POSE)] + [(t, 1, k) for k, t in enumerate(T_PWM)]
        for t, kind, k in sorted(events):
            stamp = round((t + 0.0004) * 1e9)  # receive time, 0.4 ms after the header stamp
            if kind == 0:
                w.write(c_pose, stamp, ser(_pose_msg(ts, k, ros1), pose_t))
            else:
                w.write(c_pwm, round(t * 1e9), ser(_pwm_msg(ts, k), pwm_t))
    return path


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2"])
def test_bag_round_trip(tmp_path, ros1):
    """Poses and PWM written with rosbags' writers read back unchanged (stamps, positions, quaternions)."""
    bag = _write_bag(tmp_path / ("run.bag" if ros1 else "run_ros2"), ros1)
    assert bag_topics(bag) == {
        "/mocap/pose": "geometry_msgs/msg/PoseStamped",
        "/pwm": "std_msgs/msg/Float64MultiArray",
    }
    poses = read_bag_poses(bag, "/mocap/pose")
    assert np.allclose(poses.t, T_POSE, atol=STAMP_TOL, rtol=0)
    assert np.allclose(poses.position_n[:, 0], 0.3 * (T_POSE - 1000.0), atol=VALUE_TOL)
    yaw = 3.0 + 0.8 * (T_POSE - 1000.0)
    assert np.allclose(poses.quaternion[:, 0], np.cos(yaw / 2), atol=VALUE_TOL)
    assert np.allclose(poses.quaternion[:, 3], np.sin(yaw / 2), atol=VALUE_TOL)
    cmds = read_bag_commands(bag, "/pwm")
    assert np.allclose(cmds.t, T_PWM, atol=STAMP_TOL, rtol=0)
    assert cmds.values.shape == (T_PWM.size, 2) and np.all(cmds.values.sum(axis=1) == 3000.0)


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2"])
def test_bag_run_columns_aligned(tmp_path, ros1):
    """A bag becomes result-folder columns on a 200 Hz grid: PWM held (switch ~1000.5 s), yaw unwrapped."""
    bag = _write_bag(tmp_path / ("run.bag" if ros1 else "run_ros2"), ros1)
    cols = bag_run_columns(bag, name="A", pose_topic="/mocap/pose", pwm_topic="/pwm")
    t = cols["t"]
    assert t[0] == pytest.approx(T_PWM[0], abs=1e-6)  # the PWM stream starts last
    assert np.allclose(cols["A.x"], 0.3 * (t - 1000.0), atol=1e-9)
    assert np.allclose(cols["A.yaw"], 3.0 + 0.8 * (t - 1000.0), atol=1e-9)  # continuous through +pi
    first_high = t[np.argmax(cols["A.pwm1"] > 1600.0)]
    last_low_cmd = T_PWM[T_PWM < 1000.5][-1]
    assert (
        last_low_cmd + 0.02 - 0.005 < first_high <= last_low_cmd + 0.02 + 1e-9
    )  # held until the next command


def test_bag_errors_name_bag_and_topic(tmp_path):
    """Missing topics, a wrong message type and a missing bag are DataErrors naming the bag and topic."""
    bag = _write_bag(tmp_path / "run.bag", True)
    with pytest.raises(DataError) as err:
        read_bag_poses(bag, "/nope")
    assert err.value.key == "/nope" and err.value.file == str(bag) and "/mocap/pose" in str(err.value)
    with pytest.raises(DataError, match="not supported"):
        read_bag_poses(bag, "/pwm")
    with pytest.raises(DataError, match="MultiArray"):
        read_bag_commands(bag, "/mocap/pose")
    with pytest.raises(DataError, match="not found"):
        read_bag_poses(tmp_path / "absent.bag", "/mocap/pose")


def test_odometry_topic_is_read_as_poses(tmp_path):
    """nav_msgs/Odometry (pose nested in PoseWithCovariance) reads like PoseStamped (ROS 2 bag round trip)."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    odo_t = "nav_msgs/msg/Odometry"
    with Writer2(tmp_path / "odo", version=9) as w:
        conn = w.add_connection("/odom", odo_t, typestore=ts)
        for k in range(3):
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=float(k), y=2.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            twist = T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            )
            msg = T[odo_t](
                header=T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="w"
                ),
                child_frame_id="base",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
            )
            w.write(conn, k * 10**9, ts.serialize_cdr(msg, odo_t))
    poses = read_bag_poses(tmp_path / "odo", "/odom")
    assert np.array_equal(poses.t, [0.0, 1.0, 2.0]) and np.array_equal(
        poses.position_n[:, 0], [0.0, 1.0, 2.0]
    )
    assert np.array_equal(poses.quaternion[:, 0], [1.0, 1.0, 1.0])
