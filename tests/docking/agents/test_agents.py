"""Docking agents as separate OS processes over real Zenoh (issue 8, items 1-3), on the shortened P7 scenario
(see ``dist_cases.SHORT_P7``). Every test ends with the orphan check of ``conftest.no_orphans``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from dist_cases import P7, SHORT_P7, assert_gone, ready_pids

from murkit.docking.agents.coordinator import ProcessDockingController
from murkit.docking.agents.network import load_network, network_from_dict
from murkit.docking.agents.zenoh_transport import free_ports
from murkit.docking.run import DockingResult, DockingRun, run_docking
from murkit.docking.setup import DockingScenario
from murkit.results import read_csv

SOLVER_TOL = 1e-8
"""m, rad, m/s: IPOPT's convergence tolerance. Without faults the agents run the same arithmetic in their own
processes as in one process (messages in float64, the rounds in the same order), so the runs agree to round-off;
the tolerance allows no more than one solver tolerance."""
D_MAX_TOL = 1e-6
"""m: d_max = 3 m is a hard constraint of v1's own problem (test_docking_p7.D_MAX_TOL)."""
CSV_TOL = 1e-9
"""Relative and absolute (m, rad): trajectory.csv keeps 10 significant digits."""
MSG_BYTES = 12 + 16 * 9 * 8
"""Bytes of one negotiation message of the shortened run: 12-byte header, N+1 = 16 stages of X (6) and θ (3)
in float64 (murkit.docking.agents.wire)."""


def _murkit(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )


def _short_args() -> list[str]:
    args = ["dock", str(P7), "--agents", "processes", "--no-figures"]
    for ov in SHORT_P7:
        args += ["--set", ov]
    return args


def test_processes_reproduce_the_inprocess_run(
    short_p7: DockingScenario, inprocess_run: DockingResult
) -> None:
    """No faults: the multi-process run (two agent processes, Zenoh peer mesh on loopback) applies the same
    inputs and produces the same states as the in-process run at every sample (SOLVER_TOL), docks at the same
    time, and every round of every sample got both neighbours' fresh messages."""
    with ProcessDockingController(short_p7) as ctl:
        run = DockingRun(short_p7, controller=ctl)
        while not run.done:
            run.step()
        res = run.result()
        assert ctl.failures == []
        complete = [s.reports[v]["rounds_complete"] for s in ctl.log for v in ("v1", "v2")]
        stats = ctl.link_statistics()
    for v in ("v1", "v2"):
        np.testing.assert_allclose(res.states[v], inprocess_run.states[v], atol=SOLVER_TOL, rtol=0)
        np.testing.assert_allclose(res.inputs[v], inprocess_run.inputs[v], atol=SOLVER_TOL, rtol=0)
    assert res.docked and res.docking_time == pytest.approx(inprocess_run.docking_time)
    assert complete == [3] * (2 * 60)
    for link in ("v1->v2", "v2->v1"):
        assert stats[link]["used_fresh"] == 60 * 3 and stats[link]["used_stale"] == 0


FAULTY_NETWORK = "murkit: 1\nseed: 3\ndefaults: {latency_s: 0.1, loss: 0.1}\n"
"""100 ms latency and 10 % loss on both directions of the P7 link."""


@pytest.fixture(scope="module")
def faulty_cli_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess[str], Path]:
    """The shortened P7 run through ``murkit dock --agents processes --network`` with FAULTY_NETWORK."""
    tmp = tmp_path_factory.mktemp("faulty")
    net = tmp / "net.yaml"
    net.write_text(FAULTY_NETWORK)
    out = tmp / "res"
    proc = _murkit(*_short_args(), "--network", str(net), "--out", str(out), cwd=tmp)
    assert_gone(ready_pids(proc.stderr))
    return proc, out


def test_latency_and_loss_still_dock_and_are_reported(
    faulty_cli_run: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    """100 ms latency and 10 % loss on both directions (seed 3, FAULTY_NETWORK), through the CLI. 100 ms is six rounds of
    50/3 ms: no round ever gets the neighbour's message of the same round, every update uses its latest
    message shifted. The vehicles still dock (or the outcome says why not), v1 stays within d_max, and
    summary.json reports the measured bit rate per link (hand-computed: MSG_BYTES · 8 · 3 rounds / 50 ms, every
    message is sent; loss happens in the link) against the spec's 1.7 Mbit/s, the rounds completed, the
    docking time and the violations."""
    proc, out = faulty_cli_run
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    d = s["distributed"]
    assert s["docked"], s["outcome"]
    assert s["outcome"] == f"docked at t = {s['docking_time']:.2f} s"
    assert s["max_distance_violation"] <= D_MAX_TOL and "max_cone_violation" in s
    for link in ("v1->v2", "v2->v1"):
        st = d["links"][link]
        assert st["messages_sent"] == 60 * 3 and st["message_bytes"] == MSG_BYTES
        assert d["bit_rate_per_link"][link] == pytest.approx(MSG_BYTES * 8 * 3 / 0.05)
        assert d["bit_rate_per_link_over_spec_estimate"][link] == pytest.approx(
            MSG_BYTES * 8 * 3 / 0.05 / 1.7e6
        )
        # 180 messages at 10 %: 18 expected, 5 sigma = 20
        assert 0 < st["lost_in_link"] <= 40
        assert st["used_fresh"] == 0 and st["used_stale"] > 0
    assert d["spec_estimate_bit_rate"] == 1.7e6
    assert d["rounds_completed"]["v1"]["max"] == 0 and d["rounds_per_sample"] == 3
    assert d["failures"] == [] and d["link_events"] == []
    net_csv = read_csv(out / "network.csv")
    assert set(net_csv["v1.rounds_complete"]) == {0.0} and np.all(
        net_csv["v1.v2.bits_sent"] == MSG_BYTES * 8 * 3
    )


def test_summary_reports_the_refused_messages_and_the_authentication(
    faulty_cli_run: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    """summary.json's distributed section counts the refused messages of every process (decision 009): none in
    an honest run, whatever the link faults (a message lost or corrupted by the emulated link is not refused:
    it was authentic), and states how messages and sessions are authenticated (a 41-byte seal: sender, sequence
    number, HMAC-SHA256 tag)."""
    proc, out = faulty_cli_run
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "summary.json").read_text())["distributed"]
    assert d["refused_messages"] == {"coordinator": {}, "v1": {}, "v2": {}}
    assert d["refused_messages_total"] == 0
    auth = d["middleware"]["authentication"]
    assert auth["seal_bytes"] == 1 + 8 + 32 and "HMAC-SHA256" in auth["messages"]
    assert auth["sessions"] == "Zenoh user-password"


def test_faulty_run_is_reproducible_from_its_seed(
    faulty_cli_run: tuple[subprocess.CompletedProcess[str], Path], short_p7: DockingScenario
) -> None:
    """The faults act in simulated time with one seed per message (murkit.docking.agents.link_faults), so the same
    network file run again, here through the Python API in this process's own Zenoh session instead of the
    CLI, gives the same trajectory whatever the wall-clock timing of the processes (CSV_TOL)."""
    _, out = faulty_cli_run
    net = load_network(out.parent / "net.yaml", short_p7)
    with ProcessDockingController(short_p7, net) as ctl:
        res = run_docking(short_p7, controller=ctl)
    traj = read_csv(out / "trajectory.csv")
    for v in ("v1", "v2"):
        for i, f in enumerate(("x", "y", "yaw")):
            np.testing.assert_allclose(traj[f"{v}.{f}"], res.states[v][:, i], rtol=CSV_TOL, atol=CSV_TOL)


def test_corrupted_messages_are_refused_and_the_run_carries_on(short_p7: DockingScenario) -> None:
    """20 % of the messages on both links arrive corrupted (one number NaN; network file key ``corrupt``, seed 11).
    Each receiving agent refuses every corrupted message and carries on as if it were lost (its neighbour's last
    good message, shifted): the number refused per link equals the number the link corrupted, replayed here
    from the same per-message seeds (murkit.docking.agents.link_faults; 60 samples x 3 rounds, no other fault), every
    state stays finite, v1 keeps d_max, the vehicles still dock, and the refusals reach summary.json's link
    statistics and each vehicle's ``rejected_messages``."""
    from murkit.docking.agents.link_faults import LinkEmulator, RoundClock
    from murkit.docking.results import docking_summary

    net = network_from_dict({"murkit": 1, "seed": 11, "defaults": {"corrupt": 0.2}}, short_p7)
    with ProcessDockingController(short_p7, net) as ctl:
        res = run_docking(short_p7, controller=ctl)
        stats = ctl.link_statistics()
    clock = RoundClock(dt=short_p7.controller.dt, round_period=net.timing.round_period_s)
    for a, b in (("v1", "v2"), ("v2", "v1")):
        em = LinkEmulator(net.links[(a, b)], clock, net.seed, a, b)
        corrupted = sum(em.admit(k, r, MSG_BYTES * 8).corrupted for k in range(60) for r in range(3))
        assert 0 < corrupted < 0.4 * 180  # 36 expected, 5 sigma = 27
        assert stats[f"{a}->{b}"]["rejected"] == corrupted
        assert int(np.sum(res.rejected_messages[b])) == corrupted
        assert np.all(np.isfinite(res.states[a]))
    assert np.max(res.distances["v1.O_A"]) <= 3.0 + D_MAX_TOL
    assert res.docked
    s = docking_summary(res)
    assert s["rejected_messages"] == stats["v1->v2"]["rejected"] + stats["v2->v1"]["rejected"]


def test_killed_agent_makes_its_neighbour_hold_and_report(short_p7: DockingScenario) -> None:
    """v2's process is killed (SIGKILL) after 15 samples. The coordinator reports v2 as failed by SIGKILL and
    gives it zero input; v1 stops waiting for it after one round timeout, declares the link lost once nothing
    has arrived for link_timeout_s = 0.25 s of simulated time (5 samples), holds the pose it had then, reports
    the lost link, and stays within its coasting distance of that pose while its speed decays."""
    net = network_from_dict(
        {"murkit": 1, "timing": {"round_timeout_s": 1.0, "link_timeout_s": 0.25}}, short_p7
    )
    with ProcessDockingController(short_p7, net) as ctl:
        run = DockingRun(short_p7, controller=ctl)
        for _ in range(15):
            run.step()
        victim = ctl.pid("v2")
        os.kill(victim, signal.SIGKILL)
        for _ in range(30):
            run.step()
        res = run.result()
        log = ctl.log
    assert_gone([victim])
    [fail] = ctl.failures
    assert fail["agent"] == "v2" and fail["kind"] == "crashed" and "SIGKILL" in fail["exit"]
    assert fail["sample"] in (15, 16)
    lost = [e for s in log for e in s.reports["v1"]["events"] if e["type"] == "link_lost"]
    assert len(lost) == 1 and lost[0]["neighbour"] == "v2"
    k_lost = lost[0]["sample"]
    assert k_lost in range(19, 22)  # last message at sample 14 or 15, + 5 samples of silence
    holding = [s.reports["v1"]["holding"] for s in log]
    assert not any(holding[:k_lost]) and all(holding[k_lost:])
    assert [s.reports["v1"]["lost"] for s in log][-1] == ["v2"]
    np.testing.assert_array_equal(res.inputs["v2"][fail["sample"] :], 0.0)
    x_lost = res.states["v1"][k_lost]
    speed = np.hypot(res.states["v1"][:, 3], res.states["v1"][:, 4])
    coast = speed[k_lost] * 10.0 / 30.0  # M/D · speed: the drift with no input at all
    drift = np.hypot(*(res.states["v1"][k_lost:, 0:2] - x_lost[0:2]).T)
    assert np.max(drift) <= coast
    assert speed[-1] < 0.5 * speed[k_lost]


def test_crashed_agent_cli_exit_status_names_it(tmp_path: Path) -> None:
    """An injected crash of v2 at sample 5 (network file, compact float32 pose-only messages): exit status 1,
    stderr and summary.json name v2, its log holds the error, network.csv shows it dead from then on, v1
    holds after the lost link, the outcome says why the vehicles did not dock. Message size hand-computed:
    12 + 16 stages x 6 float32 = 396 bytes."""
    net = tmp_path / "net.yaml"
    net.write_text(
        "murkit: 1\nmessage: {precision: float32, fields: pose}\n"
        "timing: {round_timeout_s: 1.0, link_timeout_s: 0.25}\nagents:\n  v2: {crash_at_sample: 5}\n"
    )
    out = tmp_path / "res"
    proc = _murkit(*_short_args(), "--samples", "15", "--network", str(net), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert_gone(ready_pids(proc.stderr))
    assert "agent v2" in proc.stderr and "crashed at sample 5" in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    [fail] = s["distributed"]["failures"]
    assert fail["agent"] == "v2" and fail["sample"] == 5 and "injected crash" in fail["reason"]
    assert "RuntimeError: injected crash of agent v2" in (out / "agents" / "v2.log").read_text()
    assert s["outcome"].startswith("not docked: agent v2 crashed at sample 5")
    assert "v1 lost its link to v2" in s["outcome"]
    assert s["distributed"]["message_bytes"] == 396
    net_csv = read_csv(out / "network.csv")
    np.testing.assert_array_equal(net_csv["v2.alive"], [1.0] * 5 + [0.0] * 10)
    assert net_csv["v1.holding"][-1] == 1.0


def test_stuck_agent_is_killed_and_reported(short_p7: DockingScenario) -> None:
    """v2 hangs at sample 3 (ignores the stop message and SIGTERM). After sample_timeout_s = 2 s without its
    report the coordinator declares it stuck, kills its process group (SIGKILL) and goes on; v1 keeps
    reporting every sample."""
    net = network_from_dict(
        {
            "murkit": 1,
            "timing": {"round_timeout_s": 0.5, "sample_timeout_s": 2.0, "link_timeout_s": 0.1},
            "agents": {"v2": {"stuck_at_sample": 3}},
        },
        short_p7,
    )
    with ProcessDockingController(short_p7, net) as ctl:
        run = DockingRun(short_p7, controller=ctl)
        for _ in range(8):
            run.step()
        pid = ctl.pid("v2")
        reported = [sorted(s.reports) for s in ctl.log]
    assert_gone([pid])
    [fail] = ctl.failures
    assert fail["agent"] == "v2" and fail["kind"] == "stuck" and fail["sample"] == 3
    assert "SIGKILL" in fail["exit"]
    assert reported == [["v1", "v2"]] * 3 + [["v1"]] * 5


def test_ctrl_c_stops_everything_and_keeps_finished_samples(tmp_path: Path) -> None:
    """SIGINT to the coordinator in the middle of a long run: exit status 130, the agents are stopped (their
    pids gone), summary.json holds the samples done and says it was interrupted."""
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "murkit.cli", *_short_args(), "--samples", "2000", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        pids = ready_pids(line)
        assert len(pids) == 2, line
        # wait until the run is under way (the agents' logs are silent until they stop; the coordinator
        # reports nothing per sample), then interrupt
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert_gone(pids)
    s = json.loads((out / "summary.json").read_text())
    assert s["distributed"]["interrupted"] and 1 <= s["steps"] < 2000
    assert f"interrupted after {s['steps']} samples" in s["outcome"]
    for name in ("v1", "v2"):
        assert "stopping" in (out / "agents" / f"{name}.log").read_text()


def test_agents_exit_when_the_coordinator_is_killed(tmp_path: Path) -> None:
    """SIGKILL to the coordinator (no chance to clean up): the agents get SIGTERM from the kernel (parent-death
    signal) or notice their parent is gone, and exit: no orphans."""
    cmd = [
        sys.executable,
        "-m",
        "murkit.cli",
        *_short_args(),
        "--samples",
        "2000",
        "--out",
        str(tmp_path / "r"),
    ]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        pids = ready_pids(proc.stderr.readline())
        assert len(pids) == 2
    finally:
        proc.kill()
        proc.wait()
    assert_gone(pids)


def test_agents_through_a_zenoh_router(short_p7: DockingScenario, inprocess_run: DockingResult) -> None:
    """With a router endpoint every process is a Zenoh client of that router (here a router session opened by
    the test on loopback): the first 10 samples equal the in-process run (SOLVER_TOL)."""
    import zenoh

    endpoint = f"tcp/127.0.0.1:{free_ports(1)[0]}"
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"router"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([endpoint]))
    router = zenoh.open(cfg)
    try:
        with ProcessDockingController(short_p7, router=endpoint) as ctl:
            run = DockingRun(short_p7, controller=ctl)
            for _ in range(10):
                run.step()
            res = run.result()
            assert ctl.failures == [] and ctl.endpoints == [endpoint]
    finally:
        router.close()
    for v in ("v1", "v2"):
        np.testing.assert_allclose(res.states[v], inprocess_run.states[v][:11], atol=SOLVER_TOL, rtol=0)
