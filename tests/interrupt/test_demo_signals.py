"""Interrupting `murkit demo` (issue 9, item 3) with real signals: during the docking phase (SIGINT) and during
the docked pair's flight (SIGTERM) the result folder is written for what was reached (trajectory.csv of
complete rows on one clock, the docking sub-folder, summary "interrupted" with the time reached) and the exit
status is 128 + N (the shell convention), without a traceback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from murkit.results import read_csv

ROOT = Path(__file__).resolve().parents[2]

#: Wall time allowed for a phase to start and for the folder to be written after the signal, s.
PHASE_TIMEOUT_S = 300.0
EXIT_TIMEOUT_S = 120.0


def run_until_line(tmp_path: Path, marker: str, samples: int) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "demo"
    env = {**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen([sys.executable, "-m", "murkit.cli", "demo", "--out", str(out), "--docking-samples",
                             str(samples)], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    assert proc.stdout is not None
    deadline = time.monotonic() + PHASE_TIMEOUT_S
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        assert line, f"the demo ended before '{marker}': {proc.communicate()}"
        if line.startswith(marker):
            return proc, out
    proc.kill()
    raise AssertionError(f"no '{marker}' in time")


def check_folder(out: Path) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["kind"] == "demo"
    text = (out / "trajectory.csv").read_text()
    lines = text.splitlines()
    assert text.endswith("\n") and len({line.count(",") for line in lines}) == 1
    t = read_csv(out / "trajectory.csv")["t"]
    assert t.size >= 2 and np.all(np.diff(t) > 0)
    assert t[-1] <= summary["t_reached"] + 1e-9
    if "docking_results_error" not in summary:  # the docking writer's own failure is reported, not fatal
        for name in ("docking/summary.json", "docking/trajectory.csv", "bearings.csv"):
            assert (out / name).exists(), name
    return summary


def test_sigint_during_docking(tmp_path):
    """Ctrl-C one second into the distributed MPC: exit 130; the docking rows so far are the trajectory."""
    proc, out = run_until_line(tmp_path, "phase 1/4", samples=400)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = check_folder(out)
    assert [p["name"] for p in summary["phases"]] == ["docking"]
    assert 0.0 < summary["t_reached"] < 400 * 0.05
    assert not (out / "control.csv").exists()


def test_sigterm_while_the_docked_pair_flies(tmp_path):
    """SIGTERM as the welded pair starts holding station: exit 143; the trajectory runs on past the capture
    (morphology rows appended on the same clock) and control.csv holds the controller's log so far."""
    proc, out = run_until_line(tmp_path, "phase 2/4", samples=20)
    time.sleep(0.3)  # into the flight (the three morphology phases take seconds of wall time)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr
    summary = check_folder(out)
    assert [p["name"] for p in summary["phases"]][:2] == ["docking", "hold"]
    t_capture = summary["phases"][0]["t1"]
    assert summary["t_reached"] > t_capture
    t = read_csv(out / "trajectory.csv")["t"]
    assert t[-1] > t_capture
    control = read_csv(out / "control.csv")
    assert control["t"].size >= 1 and control["t"][-1] <= summary["t_reached"] + 1e-9
