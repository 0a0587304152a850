"""Helpers of the multi-process docking tests: the shortened P7 scenario and the orphan checks."""

from __future__ import annotations

import re
from pathlib import Path

from murkit.docking.agents.processes import pid_running, wait_pid_gone
from murkit.scenario.docking import CONFIGURATIONS

P7 = Path(__file__).resolve().parents[3] / "examples" / "docking-p7.yaml"
AGENT_MODULE = "murkit.docking.agents.agent_process"

SHORT_P7 = [
    *CONFIGURATIONS["ipopt"],
    "controller.weights.R=[0.01, 0.01, 0.01]",
    "controller.weights.P=[150, 150, 150]",
    "controller.rounds=3",
    "controller.horizon=15",
    "vehicles.v2.initial.position=[3.7, 2.5]",
    "simulation.samples=60",
]
"""Table P7 shortened for the test budget (each change stated): v2 starts on the same line of sight as in
Table P7 but at a tenth of the separation (0.58 m instead of 5.83 m), so every camera still sees its target at
t = 0; input weight R = 0.01 and pose weight P = 150 (instead of 10 and 15) so the vehicles close at full thrust
and dock within the run (in-process: at t = 2.3 s, sample 46 of 60); 3 negotiation rounds instead of 15 and
horizon 15 instead of 30 (local solves about 4x cheaper); the IPOPT configuration these tests were written for
(the default before issue 17)."""

ORPHAN_WAIT_S = 10.0
"""s: how long a stopped agent may take to disappear (it gets SIGTERM, then SIGKILL after 3 s grace)."""


def agent_pids_of(pid: int) -> list[int]:
    """Pids of the agent processes among the descendants of ``pid`` (from /proc, or psutil when installed)."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil is optional
        psutil = None
    if psutil is not None:
        try:
            kids = psutil.Process(pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []
        out = []
        for k in kids:
            try:
                if AGENT_MODULE in " ".join(k.cmdline()):
                    out.append(k.pid)
            except psutil.Error:
                pass
        return out
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if AGENT_MODULE in cmd and ppid == pid:
            out.append(int(entry.name))
    return out


def ready_pids(stderr_line: str) -> list[int]:
    """Agent pids from the coordinator's 'agent processes ready (v1 pid 12, v2 pid 13)' line."""
    return [int(p) for p in re.findall(r"pid (\d+)", stderr_line)]


def assert_gone(pids: list[int]) -> None:
    """Every pid has exited (no orphan, no zombie)."""
    for pid in pids:
        assert wait_pid_gone(pid, ORPHAN_WAIT_S), f"agent process {pid} is still running"
        assert not pid_running(pid)
