"""``--live``: a real WebSocket client watches a run of the installed ``murkit`` command (issue 19, item 2).

The client is the ``websockets`` package speaking the Foxglove WebSocket protocol as foxglove-sdk 0.30 serves
it (subprotocol ``foxglove.sdk.v1``, the successor name of ``foxglove.websocket.v1``; the same
advertise -> subscribe -> binary message-data frames: opcode 1, uint32 subscription id, uint64 log time,
payload). Payloads are decoded with rosbags' CDR deserialiser (not the mcap_ros2 encoder murkit uses) and every
``/tf`` and odometry message received is compared with the ``trajectory.csv`` row of its stamp (read with the
``csv`` module): the NED pose and body twist as written, the ENU/FLU odometry derived here with SciPy's
rotations (REP 103 / REP 105, as in the MCAP test). The run's ``summary.json`` still says ``"running"`` when
the first transform arrives: the messages come while the run runs. The pacing is checked on a driven clock:
the schedule is ``t / speed``.
"""

from __future__ import annotations

import asyncio
import csv
import json
import os
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

pytest.importorskip("foxglove", reason="the live view needs foxglove-sdk (pip install 'murkit[live]')")
websockets = pytest.importorskip("websockets")

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
START_ISO = "2025-06-15T15:06:40.25Z"
START_NS = 1_750_000_000_250_000_000
RUN_TIMEOUT_S = 300.0  # far above the paced run's few seconds: the machine may be busy; nothing is timed
CSV_TOL = 1e-9  # trajectory.csv holds 10 significant digits; the live values are the unrounded ones
ROT_TOL = 1e-8  # rotation-matrix entries from 10-digit quaternions
T_MATCH = 1e-6  # s: a stamp names its row exactly (ns resolution); rows are 0.02 s apart
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # columns: N, E, D in ENU
R_FRD_FLU = np.diag([1.0, -1.0, -1.0])  # columns: F, L, U in FRD
TYPES = get_typestore(Stores.ROS2_HUMBLE)
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _murkit_command() -> list[str]:
    """The installed console script next to this interpreter (the project's own sources first on the path)."""
    script = Path(sys.executable).with_name("murkit")
    assert script.exists(), f"the murkit console script is not installed next to {sys.executable}"
    return [str(script)]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    return env


async def _watch(url: str, summary: Path) -> tuple[dict[str, list[tuple[int, bytes]]], dict[str, Any], str]:
    """Subscribe to every advertised channel and collect its messages until the server closes."""
    deadline = asyncio.get_running_loop().time() + RUN_TIMEOUT_S
    received: dict[str, list[tuple[int, bytes]]] = {}
    channels: dict[str, dict[str, Any]] = {}
    subscriptions: dict[int, str] = {}
    status_at_first_tf: dict[str, Any] = {}
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
        chosen = str(ws.subprotocol)
        try:
            while asyncio.get_running_loop().time() < deadline:
                frame = await asyncio.wait_for(ws.recv(), RUN_TIMEOUT_S)
                if isinstance(frame, str):
                    op = json.loads(frame)
                    if op["op"] == "advertise":
                        subs = []
                        for ch in op["channels"]:
                            sid = len(subscriptions) + 1
                            subscriptions[sid] = ch["topic"]
                            channels[ch["topic"]] = ch
                            subs.append({"id": sid, "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    continue
                assert frame[0] == 0x01, "a binary frame from the server is message data (opcode 1)"
                sid, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = subscriptions[sid]
                if topic == "/tf" and not status_at_first_tf:
                    status_at_first_tf = json.loads(summary.read_text(encoding="utf-8"))
                received.setdefault(topic, []).append((log_time, bytes(frame[13:])))
        except websockets.ConnectionClosed:
            pass  # the run ended and the server stopped
    return received, {"channels": channels, "summary": status_at_first_tf}, chosen


def _live_run(args: list[str], out: Path) -> tuple[dict[str, list[tuple[int, bytes]]], dict[str, Any], str]:
    """Start ``murkit ARGS --live`` on a port the system picks, watch it to the end, check its exit."""
    cmd = [*_murkit_command(), *args, "--out", str(out), "--live", "--live-port", "0",
           "--start-time", START_ISO]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        assert proc.stdout is not None
        url = None
        for line in proc.stdout:
            if " live on ws://" in line:
                url = line.split(" live on ", 1)[1].split()[0]
                break
        assert url is not None and url.startswith("ws://127.0.0.1:"), (
            "the server says where it is, on loopback"
        )
        received, info, chosen = asyncio.run(_watch(url, out / "summary.json"))
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
        assert proc.returncode == 0, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return received, info, chosen


def _rows(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(v) if v else np.nan for v in row] for row in reader])
    return data[:, 0], {name: data[:, j] for j, name in enumerate(header)}


def _row(t_csv: np.ndarray, ns: int) -> int:
    t = (ns - START_NS) / 1e9
    k = int(np.argmin(np.abs(t_csv - t)))
    assert abs(t_csv[k] - t) < T_MATCH, f"stamp t = {t} s is no row of trajectory.csv"
    return k


def _expected(cols: dict[str, np.ndarray], m: str, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = np.array([cols[f"{m}.{c}"][k] for c in ("x", "y", "z")])
    q = np.array([cols[f"{m}.{c}"][k] for c in ("qw", "qx", "qy", "qz")])
    nu = np.array([cols[f"{m}.{c}"][k] for c in ("u", "v", "w", "p", "q", "r")])
    return p, q, nu


def _close(a: Any, b: Any, tol: float = CSV_TOL) -> bool:
    return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=tol, atol=tol))


def _check_transforms(received: dict[str, list[tuple[int, bytes]]], t_csv: np.ndarray, cols: dict[str, Any],
                      modules: tuple[str, ...]) -> int:  # fmt: skip
    """Every ``/tf`` message against its row: ``world_ned -> <m>/base_link_frd`` = (p_nb_n, q_nb)."""
    for log_time, payload in received["/tf"]:
        msg = TYPES.deserialize_cdr(payload, "tf2_msgs/msg/TFMessage")
        k = _row(t_csv, log_time)
        assert {tr.child_frame_id for tr in msg.transforms} == {f"{m}/base_link_frd" for m in modules}
        for tr in msg.transforms:
            stamp = tr.header.stamp.sec * 1_000_000_000 + tr.header.stamp.nanosec
            assert stamp == log_time and tr.header.frame_id == "world_ned"
            p, q, _ = _expected(cols, tr.child_frame_id.split("/")[0], k)
            t, r = tr.transform.translation, tr.transform.rotation
            assert _close([t.x, t.y, t.z], p) and _close([r.w, r.x, r.y, r.z], q)
    return len(received["/tf"])


def _check_odometry(received: dict[str, list[tuple[int, bytes]]], t_csv: np.ndarray, cols: dict[str, Any],
                    m: str) -> int:  # fmt: skip
    """``/<m>/odom_ned`` as the row holds it; ``/<m>/odom`` in ENU / FLU from SciPy's rotations."""
    for log_time, payload in received[f"/{m}/odom_ned"]:
        msg = TYPES.deserialize_cdr(payload, "nav_msgs/msg/Odometry")
        p, q, nu = _expected(cols, m, _row(t_csv, log_time))
        pose, tw = msg.pose.pose, msg.twist.twist
        assert msg.header.frame_id == "world_ned" and msg.child_frame_id == f"{m}/base_link_frd"
        assert _close([pose.position.x, pose.position.y, pose.position.z], p)
        assert _close([pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z], q)
        assert _close([tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z], nu)
    for log_time, payload in received[f"/{m}/odom"]:
        msg = TYPES.deserialize_cdr(payload, "nav_msgs/msg/Odometry")
        p, q, nu = _expected(cols, m, _row(t_csv, log_time))
        pose, tw = msg.pose.pose, msg.twist.twist
        assert msg.header.frame_id == "world" and msg.child_frame_id == f"{m}/base_link"
        assert _close([pose.position.x, pose.position.y, pose.position.z], R_ENU_NED @ p)
        R_nb = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        o = pose.orientation
        R_got = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix()
        assert _close(R_got, R_ENU_NED @ R_nb @ R_FRD_FLU, ROT_TOL)
        flu = np.concatenate([R_FRD_FLU @ nu[0:3], R_FRD_FLU @ nu[3:6]])
        assert _close([tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z], flu)
    return len(received[f"/{m}/odom_ned"]) + len(received[f"/{m}/odom"])


def _scene_ids(received: dict[str, list[tuple[int, bytes]]], info: dict[str, Any]) -> set[str]:
    """Entity ids of the ``/scene`` messages, decoded (mcap_ros2's decoder) with the schema text advertised."""
    from mcap_ros2._dynamic import generate_dynamic

    ch = info["channels"]["/scene"]
    decode = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
    return {e.id for _, payload in received.get("/scene", []) for e in decode(payload).entities}


@pytest.mark.slow
def test_live_simulate_streams_the_trajectory_while_it_runs(tmp_path: Path) -> None:
    text = (EXAMPLES / "bluerov-pair-straight.yaml").read_text(encoding="utf-8")
    scenario = tmp_path / "pair.yaml"
    scenario.write_text(text.replace("duration: 12.0", "duration: 6.0"), encoding="utf-8")
    out = tmp_path / "run"
    received, info, chosen = _live_run(["simulate", str(scenario), "--no-figures", "--live-speed", "3"], out)
    assert chosen == "foxglove.sdk.v1"
    modules = ("port_rov", "bracket", "starboard_rov")
    for topic in (
        "/tf",
        "/tf_static",
        *(f"/{m}/odom" for m in modules),
        *(f"/{m}/odom_ned" for m in modules),
    ):
        ch = info["channels"][topic]
        assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg")
    assert info["summary"]["status"] == "running", "the first transform came while the run was running"
    t_csv, cols = _rows(out / "trajectory.csv")
    assert json.loads((out / "summary.json").read_text(encoding="utf-8"))["status"] == "completed"
    # the thrusters start at 3 s: the pair moves, so matching rows is a real check of the values
    assert np.ptp(cols["port_rov.x"]) > 0.1
    n_tf = _check_transforms(received, t_csv, cols, modules)
    assert n_tf >= 20, f"only {n_tf} transforms received from a run paced over 2 s"
    for m in modules:
        assert _check_odometry(received, t_csv, cols, m) >= 2 * 20
    static = TYPES.deserialize_cdr(received["/tf_static"][0][1], "tf2_msgs/msg/TFMessage")
    pairs = {(tr.header.frame_id, tr.child_frame_id) for tr in static.transforms}
    assert ("world", "world_ned") in pairs
    assert {(f"{m}/base_link_frd", f"{m}/base_link") for m in modules} <= pairs
    ids = _scene_ids(received, info)
    assert {f"hull/{m}" for m in modules} <= ids
    assert {"connection/port_rov-bracket", "connection/bracket-starboard_rov"} <= ids


@pytest.mark.slow
def test_live_dock_streams_the_vehicles_and_their_cameras(tmp_path: Path) -> None:
    out = tmp_path / "dock"
    args = ["dock", str(EXAMPLES / "docking-p7.yaml"), "--samples", "30", "--no-figures", "--live-speed", "2"]
    received, info, _ = _live_run(args, out)
    t_csv, cols = _rows(out / "trajectory.csv")
    assert np.ptp(cols["v1.x"]) > 1e-3, "the vehicles move under the MPC"
    assert _check_transforms(received, t_csv, cols, ("v1", "v2")) >= 10
    for m in ("v1", "v2"):
        assert _check_odometry(received, t_csv, cols, m) >= 2 * 10
    ids = _scene_ids(received, info)
    assert {"hull/v1", "hull/v2", "camera/v1/front", "camera/v1/port", "camera/v2/starboard"} <= ids


@pytest.mark.slow
def test_live_demo_streams_both_phases_on_one_clock(tmp_path: Path) -> None:
    """The docking phase (port points moved to the centres of mass, as trajectory.csv holds them) and the
    welded pair after it (its times shifted by the capture time) both match their rows; the weld and the undock
    come as events and scene updates."""
    out = tmp_path / "demo"
    args = ["demo", "--docking-samples", "20", "--live-speed", "50"]
    received, info, _ = _live_run(args, out)
    t_csv, cols = _rows(out / "trajectory.csv")
    t_capture = json.loads((out / "summary.json").read_text(encoding="utf-8"))["phases"][1]["t0"]
    stamps = np.array([(ns - START_NS) / 1e9 for ns, _ in received["/tf"]])
    assert np.any(stamps < t_capture) and np.any(stamps > t_capture + 1.0), "both phases were shown"
    assert _check_transforms(received, t_csv, cols, ("v1", "v2")) >= 20
    for m in ("v1", "v2"):
        _check_odometry(received, t_csv, cols, m)
    logs = [TYPES.deserialize_cdr(p, "rcl_interfaces/msg/Log").msg for _, p in received["/events"]]
    assert logs == ["connect v1 v2", "disconnect v1 v2"]
    assert "connection/v1-v2" in _scene_ids(received, info)


@pytest.mark.slow
def test_live_four_vehicle_demo_streams_every_vehicle(tmp_path: Path) -> None:
    """``murkit demo --vehicles 4 --live``: the four vehicles' transforms match their trajectory.csv rows, and
    the scene holds the four hulls."""
    out = tmp_path / "four"
    received, info, _ = _live_run(
        ["demo", "--vehicles", "4", "--docking-samples", "30", "--live-speed", "2"], out
    )
    t_csv, cols = _rows(out / "trajectory.csv")
    assert _check_transforms(received, t_csv, cols, ("v1", "v2", "v3", "v4")) >= 10
    assert {f"hull/v{k}" for k in range(1, 5)} <= _scene_ids(received, info)


def test_shipped_layout_shows_world_and_plots_topics_the_live_view_sends() -> None:
    """docs/foxglove/murkit-layout.json (foxglove-sdk's layout format, version 1): the 3-D panel renders in the
    ENU ``world`` frame, and every plotted path names a topic and field the live view sends for the demo."""
    from murkit.report.live import live_topics

    layout = json.loads((ROOT / "docs" / "foxglove" / "murkit-layout.json").read_text(encoding="utf-8"))
    panels: list[dict[str, Any]] = []

    def walk(node: dict[str, Any]) -> None:
        if node.get("type") == "panel":
            panels.append(node)
        for item in node.get("items", []):
            walk(item["content"])

    walk(layout["content"])
    three_d = [p for p in panels if p["panelType"] == "ThreeDee"]
    assert len(three_d) == 1 and three_d[0]["config"]["followTf"] == "world"
    topics = {t for t, _ in live_topics(("v1", "v2"))}
    paths = [s["value"] for p in panels if p["panelType"] == "Plot" for s in p["config"]["paths"]]
    assert paths
    odom_fields = {"twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.angular.z"}
    for path in paths:
        topic, fields = path.split(".", 1)
        assert topic in topics and fields in odom_fields, path


def test_pacing_follows_the_run_clock_at_the_speed_factor() -> None:
    """Driven clock: the last of samples 0 ... 1 s at speed 2 goes out 0.5 s after the first (schedule
    t / speed), and the rate cap keeps samples ``speed / MAX_RATE_HZ`` of run time apart."""
    from murkit.report.live import MAX_RATE_HZ, LiveOptions, LiveScene, LiveServer

    now = [100.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        now[0] += dt

    live = LiveServer(LiveOptions(port=0, speed=2.0, start_ns=START_NS), clock=lambda: now[0], sleep=sleep)
    live.start()
    try:
        live.show(LiveScene(sizes=(("a", (1.0, 0.5, 0.3)),)))
        times = np.arange(101) * 0.01
        x = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        for t in times:
            live.sample(float(t), {"a": x})
        live.pace()
        assert sum(slept) == pytest.approx(times[-1] / 2.0, abs=1e-12)
        every = round(2.0 / MAX_RATE_HZ / 0.01)  # samples 0.01 s apart: every k-th one is kept
        assert every * 0.01 == pytest.approx(2.0 / MAX_RATE_HZ)
        kept = len(times[::every])
        assert times[::every][-1] == times[-1]
        # each kept sample is one /tf and two odometry messages; /tf_static and /scene once at the start
        assert live.sent == kept * 3 + 2
    finally:
        live.close()
