"""No stranger steers a vehicle (issue 15, items 9 and 13): a separate attacker process with its own Zenoh session
joins the agents' network (attacker.py), learns the key prefix from the traffic and forges, strips or replays
messages; none of it changes the run. Plus: a dead router is a clear error, and a run leaves neither Zenoh
shared memory nor temporary files behind.

The message-level attacks go through a Zenoh router that admits anyone (one the test opens on loopback, as a
router on a shared network would be): there only the messages' own authentication and checks stand between the
attacker and the vehicles. In the default peer mesh the attacker is refused as a session already.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from dist_cases import P7, SHORT_P7

from murkit.docking.agents.coordinator import ProcessDockingController
from murkit.docking.agents.zenoh_transport import free_ports
from murkit.docking.run import DockingResult, DockingRun
from murkit.docking.setup import DockingScenario

ATTACKER = Path(__file__).with_name("attacker.py")
ATTACK_SAMPLES = 8
"""Samples run under attack (the attacker strikes at every one from the first report on)."""
SOLVER_TOL = 1e-8
"""m, rad, m/s, N: as in test_agents.SOLVER_TOL: an attack that is refused leaves the run equal to the
in-process run to round-off."""
HANG_S = 120.0
"""s: guard against a hung attacker (it joins in well under a second)."""


class _Attacker:
    """attacker.py in its own process; its output lines are collected by a thread."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(ATTACKER), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.expect("joined")

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def expect(self, start: str) -> None:
        """Wait (at most HANG_S) for an output line that starts with ``start``."""
        while True:
            line = self.lines.get(timeout=HANG_S)
            self.seen.append(line)
            if line.startswith(start):
                return

    def stop(self) -> list[str]:
        """Terminate it; every line it printed."""
        self.proc.terminate()
        try:
            self.proc.wait(timeout=HANG_S)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=HANG_S)
        while not self.lines.empty():
            self.seen.append(self.lines.get_nowait())
        return self.seen


@pytest.fixture(scope="module")
def open_router() -> Iterator[str]:
    """A Zenoh router on loopback that admits any client (no authentication of its own)."""
    import zenoh

    endpoint = f"tcp/127.0.0.1:{free_ports(1)[0]}"
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"router"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("transport/shared_memory/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([endpoint]))
    router = zenoh.open(cfg)
    try:
        yield endpoint
    finally:
        router.close()


def _attacked_run(
    scenario: DockingScenario, router: str, mode: str
) -> tuple[DockingResult, ProcessDockingController, list[str]]:
    attacker = _Attacker(mode, "--router", router)
    try:
        with ProcessDockingController(scenario, router=router) as ctl:
            run = DockingRun(scenario, controller=ctl)
            for _ in range(ATTACK_SAMPLES):
                run.step()
            res = run.result()
    finally:
        lines = attacker.stop()
    return res, ctl, lines


def _assert_unaffected(res: DockingResult, ctl: ProcessDockingController, ref: DockingResult) -> None:
    """Both agents reported every sample, and states and inputs equal the in-process run's (SOLVER_TOL)."""
    assert ctl.failures == []
    assert [sorted(s.reports) for s in ctl.log] == [["v1", "v2"]] * ATTACK_SAMPLES
    for v in ("v1", "v2"):
        u_max = ctl.scenario.vehicle(v).u_max
        assert np.all(np.abs(res.inputs[v]) <= u_max * (1 + 1e-6))
        n = ATTACK_SAMPLES + 1
        np.testing.assert_allclose(res.states[v], ref.states[v][:n], atol=SOLVER_TOL, rtol=0)
        np.testing.assert_allclose(res.inputs[v], ref.inputs[v][: n - 1], atol=SOLVER_TOL, rtol=0)


def _refused(ctl: ProcessDockingController, label: str) -> int:
    """Messages refused under ``label`` (``<key kind>/<reason>``) by every process together."""
    return sum(per.get(label, 0) for per in ctl.refused_messages().values())


def test_forged_control_input_is_not_applied(
    short_p7: DockingScenario, inprocess_run: DockingResult, open_router: str
) -> None:
    """The attacker sends, at every sample and before v1's own report, a report of v1 (its captured last report,
    genuine seal appended) with u = 1000 N (u_max 5 N). On main the coordinator applied it. Now the tag does not
    verify: the coordinator refuses it as unauthenticated, waits for v1's genuine report, the inputs stay
    within u_max and the run equals the in-process one."""
    res, ctl, lines = _attacked_run(short_p7, open_router, "forge-u")
    assert any(line == "sent forge-u " + ctl.node.prefix + "/report/v1" for line in lines)  # type: ignore[union-attr]
    _assert_unaffected(res, ctl, inprocess_run)
    assert ctl.refused_messages()["coordinator"]["report/unauthenticated"] >= 1


def test_report_without_u_does_not_kill_the_coordinator(
    short_p7: DockingScenario, inprocess_run: DockingResult, open_router: str
) -> None:
    """A report of v1 without ``u`` at every sample: on main the coordinator died with a KeyError and wrote no
    samples. Now it is refused (unauthenticated) and the run goes on unchanged."""
    res, ctl, lines = _attacked_run(short_p7, open_router, "no-u")
    assert sum(line.startswith("sent no-u") for line in lines) >= 1
    _assert_unaffected(res, ctl, inprocess_run)
    assert _refused(ctl, "report/unauthenticated") >= 1


def test_forged_stop_does_not_stop_the_agents(
    short_p7: DockingScenario, inprocess_run: DockingResult, open_router: str
) -> None:
    """A stop control message at every sample (with a captured genuine seal): on main both agents stopped. Now
    every agent refuses it and keeps serving samples."""
    res, ctl, lines = _attacked_run(short_p7, open_router, "stop")
    assert sum(line.startswith("sent stop") for line in lines) >= 1
    _assert_unaffected(res, ctl, inprocess_run)
    assert _refused(ctl, "control/unauthenticated") >= 1


def test_replayed_genuine_messages_are_refused(
    short_p7: DockingScenario, inprocess_run: DockingResult, open_router: str
) -> None:
    """Every message of the previous sample (states, negotiation messages, reports), replayed byte for byte at
    the next one: its tag verifies, but its sequence number has been passed, so every receiver refuses it as a
    replay, and the run equals the in-process one."""
    res, ctl, lines = _attacked_run(short_p7, open_router, "replay")
    assert sum(line.startswith("sent replay") for line in lines) >= 1
    _assert_unaffected(res, ctl, inprocess_run)
    assert _refused(ctl, "state/replayed") >= 1 and _refused(ctl, "link/replayed") >= 1
    assert _refused(ctl, "report/replayed") >= 1


def test_a_stranger_cannot_join_the_peer_mesh(
    short_p7: DockingScenario, inprocess_run: DockingResult
) -> None:
    """The default peer mesh (as in the issue's reproduction): the attacker connects to every process's loopback
    endpoint, knows the key prefix and floods stop messages. Zenoh's user-password authentication refuses its
    sessions, so it is connected to nobody, and the agents run on unchanged."""
    with ProcessDockingController(short_p7) as ctl:
        assert ctl.node is not None
        peers = [arg for ep in ctl.endpoints for arg in ("--peer", ep)]
        attacker = _Attacker("stop", *peers, "--prefix", ctl.node.prefix)
        try:
            attacker.expect("sent stop")  # the flood is on before the run goes
            run = DockingRun(short_p7, controller=ctl)
            for _ in range(ATTACK_SAMPLES):
                run.step()
            res = run.result()
        finally:
            lines = attacker.stop()
    assert "peers 0" in lines
    _assert_unaffected(res, ctl, inprocess_run)


def _murkit(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=HANG_S
    )


def test_dead_router_is_a_clear_error(tmp_path: Path) -> None:
    """``--router`` to an address where nothing listens: one sentence naming the address and what to do, exit
    status 2 (the address is the user's input), summary.json "failed"; on main a zenoh.ZError traceback."""
    dead = f"tcp/127.0.0.1:{free_ports(1)[0]}"
    args = ["dock", str(P7), "--agents", "processes", "--no-figures", "--router", dead]
    for ov in SHORT_P7:
        args += ["--set", ov]
    proc = _murkit(*args, "--out", str(tmp_path / "res"), cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "ZError" not in proc.stderr and ".rs:" not in proc.stderr
    assert f"no Zenoh router answers at {dead} (--router)" in proc.stderr
    assert json.loads((tmp_path / "res" / "summary.json").read_text())["status"] == "failed"


def _zenoh_shm() -> set[str]:
    return {p.name for p in Path("/dev/shm").glob("*.zenoh")}


def _mapped_shm(pids: list[int]) -> set[str]:
    """Names of the /dev/shm files mapped by these processes (from /proc/PID/maps)."""
    out: set[str] = set()
    for pid in pids:
        for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
            fields = line.split(maxsplit=5)
            if len(fields) == 6 and fields[5].startswith("/dev/shm/"):
                out.add(Path(fields[5].removesuffix(" (deleted)")).name)
    return out


@pytest.mark.skipif(
    not Path("/dev/shm").is_dir() or not Path("/proc/self/maps").exists(), reason="Linux only"
)
def test_a_run_leaves_no_shared_memory_or_temporary_files(
    short_p7: DockingScenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two samples of a default run, with the temporary folder of the coordinator and the agents pointed at a
    folder of the test. During the run no process of it maps a Zenoh shared-memory file (on main each mapped
    pools of up to 16 MiB and left them in /dev/shm: 35 MB after one run); after it, /dev/shm holds no new file
    of theirs and the temporary folder is empty (on main the agents' log folder stayed)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    shm_before = _zenoh_shm()
    mine_before = _mapped_shm([os.getpid()])
    with ProcessDockingController(short_p7, env={**os.environ, "TMPDIR": str(tmp)}) as ctl:
        run = DockingRun(short_p7, controller=ctl)
        run.step()
        run.step()
        mapped = _mapped_shm([ctl.pid(v) for v in ("v1", "v2")]) | (_mapped_shm([os.getpid()]) - mine_before)
        assert any(tmp.iterdir())  # the run's own temporary files are there while it runs
    left = _zenoh_shm() - shm_before
    assert left & mapped == set()  # what a concurrent process elsewhere makes is not ours
    assert mapped == set()
    assert list(tmp.iterdir()) == []
