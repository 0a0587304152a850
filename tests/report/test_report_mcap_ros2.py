"""The ROS 2 flavour of run.mcap read back by two independent readers against trajectory.csv.

Readers: the ``mcap`` reader with ``mcap_ros2``'s CDR decoder (it parses the schema text the file holds) and
``rosbags``' AnyReader (its own schema parser and CDR deserialiser). Every message of every per-sample topic is
compared with the CSV: NED pose and body twist as written, the ENU/FLU pose and twist derived here with
SciPy's rotations (not murkit's), the TF tree's shape and its composed transforms, and the ENU velocity
against the analytic circle of the fixture.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from report_fixtures import (
    GAP,
    OMEGA,
    POINT_A,
    RADIUS_A,
    SIZE,
    T_CONNECT,
    T_DISCONNECT,
    write_circle_result,
    write_table,
)
from rosbags.highlevel import AnyReader
from scipy.spatial.transform import Rotation

from murkit.errors import DataError, MurkitInputError
from murkit.report import write_mcap
from murkit.report.mcap_export import parse_start_time
from murkit.results import read_csv

START = 1_750_000_000.25  # s since the epoch: 2025-06-15 15:06:40.25 UTC
START_NS = 1_750_000_000_250_000_000
CSV_TOL = 1e-9  # the fixture writes 12 significant digits
ROT_TOL = 1e-9  # rotation-matrix entries, from 12-digit quaternions
VEL_TOL = 1e-8  # m/s: analytic circle velocity against R v from 12-digit CSV values
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # columns: N, E, D in ENU
R_FRD_FLU = np.diag([1.0, -1.0, -1.0])  # columns: F, L, U in FRD
MODULES = ("A", "B")


def _wrench_tables(folder: Path, t: np.ndarray) -> None:
    """constraint_forces.csv and inputs.csv with distinct known values per column."""
    header, cols = ["t"], [t]
    for j, m in enumerate(MODULES):
        for i, c in enumerate("XYZKMN"):
            header.append(f"{m}.fc_{c}")
            cols.append((10 * j + i + 1) * np.cos(t))
    write_table(folder / "constraint_forces.csv", header, np.column_stack(cols))
    header, cols = ["t"], [t]
    for j, m in enumerate(MODULES):
        for i, c in enumerate("XYN"):
            header.append(f"{m}.{c}")
            cols.append((j + 1) * (i + 1) * np.sin(t))
    write_table(folder / "inputs.csv", header, np.column_stack(cols))


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = write_circle_result(tmp_path_factory.mktemp("ros2") / "run")
    csv = read_csv(folder / "trajectory.csv")
    _wrench_tables(folder, csv["t"][::10])
    path = write_mcap(folder, folder / "ros2.mcap", start_time=START)
    decoded: dict[str, list[tuple[Any, Any, Any, Any]]] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        for schema, channel, message, ros in reader.iter_decoded_messages(log_time_order=True):
            decoded.setdefault(channel.topic, []).append((schema, channel, message, ros))
    rosbags: dict[str, list[tuple[int, Any, str]]] = {}
    with AnyReader([path]) as reader:
        for conn, stamp, raw in reader.messages():
            rosbags.setdefault(conn.topic, []).append(
                (stamp, reader.deserialize(raw, conn.msgtype), conn.msgtype)
            )
    return {"folder": folder, "csv": csv, "decoded": decoded, "rosbags": rosbags, "header": header}


def _readers(bag: dict[str, Any], topic: str) -> list[list[Any]]:
    """The messages of one topic from each reader, in time order."""
    return [[m[3] for m in bag["decoded"][topic]], [m[1] for m in bag["rosbags"][topic]]]


def _ns(t: float) -> int:
    return START_NS + round(t * 1e9)


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def _q_wxyz(q: Any) -> np.ndarray:
    return np.array([q.w, q.x, q.y, q.z])


def _rot(q_wxyz: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(np.asarray(q_wxyz)[[1, 2, 3, 0]]).as_matrix()


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def test_both_readers_see_ros2_schemas_and_the_same_topics(bag: dict[str, Any]) -> None:
    """Profile ros2, every channel cdr with a ros2msg schema; equal topics, counts, types and times."""
    n = bag["csv"]["t"].size
    assert bag["header"].profile == "ros2"
    expected = {"/tf_static": 1, "/tf": n, "/events": 3, "/scene": 3, "/A/front/bearing": n}
    for m in MODULES:
        expected |= {
            f"/{m}/odom": n,
            f"/{m}/odom_ned": n,
            f"/{m}/thrusters/pwm": n,
            f"/{m}/thrusters/thrust": n,
        }
        expected |= {f"/{m}/constraint_wrench": n // 10 + 1, f"/{m}/applied_wrench": n // 10 + 1}
    assert {k: len(v) for k, v in bag["decoded"].items()} == expected
    assert {k: len(v) for k, v in bag["rosbags"].items()} == expected
    for topic, messages in bag["decoded"].items():
        schema, channel, _, _ = messages[0]
        assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr"), topic
        assert schema.name == bag["rosbags"][topic][0][2], topic
        assert [m[2].log_time for m in messages] == [s for s, _, _ in bag["rosbags"][topic]], topic


def test_tf_tree_is_one_tree_rooted_at_enu_world(bag: dict[str, Any]) -> None:
    """Every frame has one parent; all reach ``world``; world_ned maps North, East, Down to ENU."""
    parents: dict[str, str] = {}
    for topic in ("/tf_static", "/tf"):
        for msgs in _readers(bag, topic):
            for msg in msgs:
                for tf in msg.transforms:
                    assert parents.setdefault(tf.child_frame_id, tf.header.frame_id) == tf.header.frame_id
    assert parents == {
        "world_ned": "world",
        **{f"{m}/base_link_frd": "world_ned" for m in MODULES},
        **{f"{m}/base_link": f"{m}/base_link_frd" for m in MODULES},
    }
    for msgs in _readers(bag, "/tf_static"):
        by_child = {tf.child_frame_id: tf.transform for tf in msgs[0].transforms}
        np.testing.assert_allclose(_rot(_q_wxyz(by_child["world_ned"].rotation)), R_ENU_NED, atol=ROT_TOL)
        for m in MODULES:
            np.testing.assert_allclose(
                _rot(_q_wxyz(by_child[f"{m}/base_link"].rotation)), R_FRD_FLU, atol=ROT_TOL
            )
            np.testing.assert_allclose(_vec(by_child[f"{m}/base_link"].translation), 0.0)


def test_tf_messages_equal_the_csv_at_every_sample(bag: dict[str, Any]) -> None:
    """/tf world_ned -> <m>/base_link_frd: stamp = start + t, translation = x y z, rotation = qw..qz."""
    csv = bag["csv"]
    for msgs in _readers(bag, "/tf"):
        for k, msg in enumerate(msgs):
            for tf in msg.transforms:
                m = tf.child_frame_id.split("/")[0]
                assert _stamp_ns(tf.header.stamp) == _ns(csv["t"][k])
                xyz = [csv[f"{m}.{a}"][k] for a in "xyz"]
                np.testing.assert_allclose(_vec(tf.transform.translation), xyz, atol=CSV_TOL)
                q = [csv[f"{m}.q{a}"][k] for a in "wxyz"]
                np.testing.assert_allclose(_q_wxyz(tf.transform.rotation), q, atol=CSV_TOL)


def test_odometry_in_ned_and_enu_equals_the_csv(bag: dict[str, Any]) -> None:
    """odom_ned: CSV values; odom: the tf chain world -> world_ned -> base_link_frd -> base_link, FLU twist."""
    csv = bag["csv"]
    for m in MODULES:
        for ned, enu in zip(*[_readers(bag, f"/{m}/odom_ned"), _readers(bag, f"/{m}/odom")], strict=True):
            for k, (o_ned, o_enu) in enumerate(zip(ned, enu, strict=True)):
                p = np.array([csv[f"{m}.{a}"][k] for a in "xyz"])
                q = np.array([csv[f"{m}.q{a}"][k] for a in "wxyz"])
                nu = np.array([csv[f"{m}.{a}"][k] for a in "uvwpqr"])
                assert (o_ned.header.frame_id, o_ned.child_frame_id) == ("world_ned", f"{m}/base_link_frd")
                assert (o_enu.header.frame_id, o_enu.child_frame_id) == ("world", f"{m}/base_link")
                assert _stamp_ns(o_enu.header.stamp) == _ns(csv["t"][k])
                np.testing.assert_allclose(_vec(o_ned.pose.pose.position), p, atol=CSV_TOL)
                np.testing.assert_allclose(_q_wxyz(o_ned.pose.pose.orientation), q, atol=CSV_TOL)
                twist = np.r_[_vec(o_ned.twist.twist.linear), _vec(o_ned.twist.twist.angular)]
                np.testing.assert_allclose(twist, nu, atol=CSV_TOL)
                np.testing.assert_allclose(_vec(o_enu.pose.pose.position), [p[1], p[0], -p[2]], atol=CSV_TOL)
                R_enu_flu = R_ENU_NED @ _rot(q) @ R_FRD_FLU
                np.testing.assert_allclose(
                    _rot(_q_wxyz(o_enu.pose.pose.orientation)), R_enu_flu, atol=ROT_TOL
                )
                flu = np.r_[_vec(o_enu.twist.twist.linear), _vec(o_enu.twist.twist.angular)]
                np.testing.assert_allclose(flu, nu * [1, -1, -1, 1, -1, -1], atol=CSV_TOL)


def test_enu_velocity_is_the_analytic_circle(bag: dict[str, Any]) -> None:
    """R_enu_flu v_flu = radius OMEGA (cos theta, -sin theta, 0): the circle about the origin seen from above."""
    t = bag["csv"]["t"]
    for m, radius in (("A", RADIUS_A), ("B", RADIUS_A + GAP)):
        for msgs in _readers(bag, f"/{m}/odom"):
            for k in range(0, t.size, 37):
                o = msgs[k]
                v_enu = _rot(_q_wxyz(o.pose.pose.orientation)) @ _vec(o.twist.twist.linear)
                theta = OMEGA * t[k]
                expected = radius * OMEGA * np.array([math.cos(theta), -math.sin(theta), 0.0])
                np.testing.assert_allclose(v_enu, expected, atol=VEL_TOL)


def test_thrusters_wrenches_and_bearings_equal_their_tables(bag: dict[str, Any]) -> None:
    """Float64MultiArray rows = the CSV's pwm/thrust columns (labels as numbered there); wrenches = tables."""
    csv, folder = bag["csv"], bag["folder"]
    forces, inputs = read_csv(folder / "constraint_forces.csv"), read_csv(folder / "inputs.csv")
    bearings = read_csv(folder / "bearings.csv")
    for m in MODULES:
        for kind in ("pwm", "thrust"):
            for msgs in _readers(bag, f"/{m}/thrusters/{kind}"):
                assert msgs[0].layout.dim[0].label == f"{kind}0,{kind}1"
                values = np.array([list(msg.data) for msg in msgs])
                np.testing.assert_allclose(values, np.column_stack([csv[f"{m}.{kind}{i}"] for i in (0, 1)]))
        for msgs in _readers(bag, f"/{m}/constraint_wrench"):
            got = np.array([np.r_[_vec(w.wrench.force), _vec(w.wrench.torque)] for w in msgs])
            np.testing.assert_allclose(got, np.column_stack([forces[f"{m}.fc_{c}"] for c in "XYZKMN"]))
            assert {w.header.frame_id for w in msgs} == {f"{m}/base_link_frd"}
        for msgs in _readers(bag, f"/{m}/applied_wrench"):
            got = np.array([np.r_[_vec(w.wrench.force), _vec(w.wrench.torque)] for w in msgs])
            zero = np.zeros_like(inputs["t"])
            want = [inputs[f"{m}.X"], inputs[f"{m}.Y"], zero, zero, zero, inputs[f"{m}.N"]]
            np.testing.assert_allclose(got, np.column_stack(want))
    for msgs in _readers(bag, "/A/front/bearing"):
        got = np.array([list(msg.data) for msg in msgs])
        want = np.column_stack([bearings[f"A.front.{f}"] for f in ("bearing", "limit_lo", "limit_hi")])
        np.testing.assert_allclose(got, want)


def test_events_are_ros_log_messages(bag: dict[str, Any]) -> None:
    """rcl_interfaces/Log at INFO, stamped at start + event time."""
    for msgs in _readers(bag, "/events"):
        got = [(_stamp_ns(m.stamp), m.level, m.msg) for m in msgs]
        assert got == [
            (_ns(T_CONNECT), 20, "connect A B"),
            (_ns(T_CONNECT), 20, "docked A B"),
            (_ns(T_DISCONNECT), 20, "disconnect A B"),
        ]


def test_foxglove_scene_has_hulls_cones_and_welds(bag: dict[str, Any]) -> None:
    """SceneUpdate: a hull box per module in its FRD frame, A's cone, the weld shown from connect to disconnect."""
    for msgs in _readers(bag, "/scene"):
        first, weld, gone = msgs
        entities = {e.id: e for e in first.entities}
        assert set(entities) == {"hull/A", "hull/B", "camera/A/front"}
        for m in MODULES:
            hull = entities[f"hull/{m}"]
            assert (hull.frame_id, hull.frame_locked) == (f"{m}/base_link_frd", True)
            np.testing.assert_allclose(_vec(hull.cubes[0].size), SIZE)
        cone = entities["camera/A/front"].lines[0].points
        assert entities["camera/A/front"].frame_id == "A/base_link_frd"
        middle = _vec(cone[len(cone) // 2])
        assert middle[1] < 0.0 and abs(middle[0]) < 1e-9  # MOUNTING = -pi/2: to port, -y in FRD
        assert _stamp_ns(weld.entities[0].timestamp) == _ns(T_CONNECT)
        np.testing.assert_allclose(_vec(weld.entities[0].spheres[0].pose.position), POINT_A)
        assert (gone.deletions[0].id, _stamp_ns(gone.deletions[0].timestamp)) == (
            "connection/A-B",
            _ns(T_DISCONNECT),
        )


def test_json_flavour_and_the_start_time(tmp_path: Path) -> None:
    """flavour='json' keeps the JSON schemas, times shifted by the start time; the default start is the run's."""
    folder = write_circle_result(tmp_path / "run", duration=0.5)
    path = write_mcap(folder, tmp_path / "j.mcap", flavour="json", start_time=START)
    with path.open("rb") as fh:
        first = next(make_reader(fh).iter_messages(log_time_order=True))
    assert (first[0].encoding, first[2].log_time) == ("jsonschema", START_NS)
    summary = json.loads((folder / "summary.json").read_text())
    summary["wall_time"] = 12.5
    (folder / "summary.json").write_text(json.dumps(summary))
    written = 1_700_000_100.0
    for name in ("trajectory.csv", "summary.json"):
        os.utime(folder / name, (written, written))
    with write_mcap(folder).open("rb") as fh:
        first = next(make_reader(fh, decoder_factories=[DecoderFactory()]).iter_messages(log_time_order=True))
    assert first[2].log_time == round((written - 12.5) * 1e9)


def test_start_time_text_and_bad_input() -> None:
    """ISO 8601 (Z, offsets, naive = UTC) and Unix seconds parse; other text, a bad flavour are clear errors."""
    assert parse_start_time("2025-06-15T15:06:40.25Z") == START
    assert parse_start_time("2025-06-15 17:06:40.25+02:00") == START
    assert parse_start_time("2025-06-15T15:06:40.25") == START
    assert parse_start_time("1750000000.25") == START
    with pytest.raises(MurkitInputError, match="ISO 8601"):
        parse_start_time("yesterday")
    with pytest.raises(MurkitInputError, match="1970"):
        parse_start_time("1969-12-31T00:00:00Z")


def test_bad_flavour_and_times_before_1970(tmp_path: Path) -> None:
    folder = write_circle_result(tmp_path / "run", duration=0.1)
    with pytest.raises(MurkitInputError, match="ros2, json"):
        write_mcap(folder, flavour="xml")  # type: ignore[arg-type]
    with pytest.raises(DataError) as info:
        write_mcap(folder, start_time=-1.0)
    assert info.value.key == "t"
