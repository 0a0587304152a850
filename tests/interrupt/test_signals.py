"""Interruptions and failures of `murkit simulate` (issue 9, items 2 and 3), with real signals sent to a real
process: Ctrl-C (SIGINT) or SIGTERM leaves a consistent result folder (complete rows in every file, the same
rows in the three streamed tables, summary "interrupted" with the time reached, exit 130 / 143, no traceback);
kill -9 leaves complete rows (read_csv drops a partial one) and a summary saying "running"; a numerical fault
ends with exit 1, one paragraph on stderr and a "failed" summary naming time, module and term.

Reference: the shell convention for a process ended by signal N (exit status 128 + N) and spec 00's result
folder contract."""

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

from murkit.results import read_csv

ROOT = Path(__file__).resolve().parents[2]
MURKIT = [sys.executable, "-m", "murkit.cli"]

#: Wall time allowed for the process to start streaming rows, and to write its folder after a signal, s.
START_TIMEOUT_S = 120.0
EXIT_TIMEOUT_S = 60.0

LONG_SCENARIO = """\
murkit: 1
name: pair-long
modules:
  port_rov: {preset: bluerov-tank, position: [0, 0, 0]}
  bracket: {preset: bluerov-bracket, position: [0, 0.391, 0]}
  starboard_rov: {preset: bluerov-tank, position: [0, 0.782, 0]}
connections:
  - {between: [port_rov, bracket], ports: [starboard, port]}
  - {between: [bracket, starboard_rov], ports: [starboard, port]}
inputs:
  port_rov: {pwm: [1700, 1700, 1300, 1300, 1500, 1500]}
  starboard_rov: {pwm: [1700, 1700, 1300, 1300, 1500, 1500]}
simulation: {duration: 36000.0, dt: 0.005, output_every: 1}
"""

FILES = ("trajectory.csv", "residuals.csv", "constraint_forces.csv")


def start(tmp_path: Path, text: str) -> tuple[subprocess.Popen[str], Path]:
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(text)
    out = tmp_path / "out"
    env = {**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen([*MURKIT, "simulate", str(scenario), "--out", str(out), "--no-figures"], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    return proc, out


def wait_for_rows(proc: subprocess.Popen[str], path: Path, rows: int = 2) -> None:
    """Wait until the streamed file holds at least ``rows`` lines after its header (the run is under way)."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if path.exists() and path.read_bytes().count(b"\n") > rows:
            return
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the run did not stream rows in time")


def complete_lines(path: Path, n_cols: int) -> int:
    """Every line of the file has ``n_cols`` fields and ends with a newline; returns the rows."""
    text = path.read_text()
    assert text.endswith("\n"), path
    lines = text.splitlines()
    assert all(line.count(",") == n_cols - 1 for line in lines), path
    return len(lines) - 1


@pytest.mark.parametrize(
    ("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)
def test_signal_leaves_a_consistent_folder(tmp_path, sig, status):
    """Signal a 10-hour run once rows stream: exit 128 + N, no traceback, every file complete lines with the
    same rows (the samples buffered at the signal are flushed), strictly increasing time, the summary
    "interrupted" with the time reached (the last row: output_every = 1), the energy balance of the partial run."""
    proc, out = start(tmp_path, LONG_SCENARIO)
    wait_for_rows(proc, out / "trajectory.csv")
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and signal.Signals(sig).name in summary["message"]
    header = (out / "trajectory.csv").read_text().split("\n", 1)[0].split(",")
    n = complete_lines(out / "trajectory.csv", len(header))
    assert complete_lines(out / "residuals.csv", 5) == n
    assert complete_lines(out / "constraint_forces.csv", 1 + 6 * 3) == n
    t = read_csv(out / "trajectory.csv")["t"]
    assert t.size == n and np.all(np.diff(t) > 0)
    assert 0.0 < summary["t_reached"] < 36000.0
    assert t[-1] == pytest.approx(summary["t_reached"]) == pytest.approx(summary["duration"])
    assert summary["energy"]["relative_error"] < 1e-8 and summary["energy"]["t"] == summary["t_reached"]


def test_kill_9_leaves_complete_rows_and_a_running_summary(tmp_path):
    """SIGKILL cannot be handled: the summary still says "running" (so the folder is recognisably unfinished)
    and the streamed files hold whole lines (each block is one write); a partial last line, which a kill in the
    middle of a write could leave, is dropped by read_csv (tested by cutting a line here)."""
    proc, out = start(tmp_path, LONG_SCENARIO)
    wait_for_rows(proc, out / "trajectory.csv")
    proc.kill()
    proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == -signal.SIGKILL
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    path = out / "trajectory.csv"
    full = read_csv(path)
    rows = full["t"].size
    assert rows >= 2 and np.all(np.diff(full["t"]) > 0)
    text = path.read_text()
    if not text.endswith("\n"):  # the kill landed inside a write: read_csv already dropped the partial row
        text = text[: text.rfind("\n") + 1]
    path.write_text(text + text.splitlines()[-1][:25])  # a partial row, as a kill inside a write leaves
    again = read_csv(path)
    assert again["t"].size == rows and np.array_equal(again["t"], full["t"])


FAULT_SCENARIO = """\
murkit: 1
name: absurd-force
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 2, 0]}
inputs:
  B: {wrench: [1.0e6, 0, 0, 0, 0, 0]}
simulation: {duration: 10.0, dt: 0.005, output_every: 1}
"""


def test_numerical_fault_exits_1_with_one_paragraph_and_a_failed_summary(tmp_path):
    """A 1e6 N surge force (within the scenario limits) makes RK4 blow up within steps (tests/sim): exit 1,
    stderr one paragraph naming time and module (no traceback), summary "failed" with the fault's time, module
    and terms, the rows before the fault kept, all finite."""
    proc, out = start(tmp_path, FAULT_SCENARIO)
    _, stderr = proc.communicate(timeout=START_TIMEOUT_S)
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr
    paragraph = [line for line in stderr.splitlines() if line.strip()]
    assert paragraph[0].startswith("murkit simulate: failed: numerical fault at t =")
    assert "module 'B'" in " ".join(paragraph) and "\n\n" not in stderr.strip()
    summary = json.loads((out / "summary.json").read_text())
    fault = summary["fault"]
    assert summary["status"] == "failed" and fault["kind"] == "non-finite state" and fault["module"] == "B"
    assert "numerical fault" in summary["message"] and fault["terms"]
    data = read_csv(out / "trajectory.csv")
    assert data["t"][-1] == pytest.approx(fault["t_last_good"]) and fault["t_last_good"] < fault["t"]
    assert all(np.isfinite(data[f"B.{c}"]).all() for c in ("x", "u", "qw"))
