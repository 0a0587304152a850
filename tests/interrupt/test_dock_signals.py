"""Interrupting `murkit dock` (issue 9, item 3) with real signals sent to a real process: the sample in progress
is finished, and the result folder holds the samples done so far in every file (complete rows, one row per
sample in each table, the same clock), ``summary.json`` says ``"interrupted"`` with the time reached, no figures
are drawn, the exit status is 128 + N (the shell convention: 130 SIGINT, 143 SIGTERM) and there is no traceback.
While the run is under way the summary says ``"running"`` (a SIGKILLed folder is recognisable).

Reference: spec 00's result-folder contract and the shell's exit-status convention."""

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
P7 = ROOT / "examples" / "docking-p7.yaml"

#: Wall time allowed for the controller to be built and the run to start, and for the folder after the signal, s.
START_TIMEOUT_S = 120.0
EXIT_TIMEOUT_S = 60.0
#: Wall time the run is left to go before the signal, s (a P7 sample takes ~0.1-0.3 s here: tens of samples, and
#: at least one on a machine several times slower).
RUN_FOR_S = 5.0


def _start(tmp_path: Path) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "murkit.cli", "dock", str(P7), "--out", str(out)], cwd=ROOT,
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        assert line, f"murkit dock ended before it started: {proc.communicate()}"
        if "running 800 samples" in line:
            summary = json.loads((out / "summary.json").read_text())
            assert summary["status"] == "running" and summary["kind"] == "dock"
            return proc, out
    proc.kill()
    raise AssertionError("murkit dock did not start in time")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_a_docking_run_keeps_the_samples_done(tmp_path: Path, sig: signal.Signals) -> None:
    """Table P7 (800 samples, 40 s) interrupted a few seconds in: every table holds the same complete samples."""
    proc, out = _start(tmp_path)
    time.sleep(RUN_FOR_S)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == 128 + sig, stderr
    assert "Traceback" not in stderr and "interrupted at t = " in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    n = summary["steps"]
    assert 1 <= n < 800
    assert summary["t_reached"] == pytest.approx(n * 0.05)
    for name, rows in (
        ("trajectory.csv", n + 1),
        ("bearings.csv", n + 1),
        ("inputs.csv", n),
        ("solver.csv", n),
    ):
        text = (out / name).read_text()
        lines = text.splitlines()
        assert text.endswith("\n") and len({line.count(",") for line in lines}) == 1, name
        t = read_csv(out / name)["t"]
        assert t.size == rows, name
        np.testing.assert_allclose(t, 0.05 * np.arange(rows), atol=1e-12)
    assert not list(out.glob("*.png"))  # no figures for a cut run
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary files


#: Samples to wait for before the SIGKILL (each is appended as it finishes).
KILL_AFTER_SAMPLES = 3


def test_sigkill_keeps_the_samples_done(tmp_path: Path) -> None:
    """``kill -9`` (no handler runs) a few samples into Table P7: trajectory.csv, bearings.csv and inputs.csv
    already hold one complete row per finished sample on the 0.05 s clock (a row cut by the kill is dropped by
    read_csv), at most one sample apart, and the summary still says ``"running"``."""
    proc, out = _start(tmp_path)
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            path = out / "inputs.csv"
            if path.exists() and path.read_bytes().count(b"\n") > KILL_AFTER_SAMPLES:
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == -signal.SIGKILL
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    counts = {}
    for name in ("trajectory.csv", "bearings.csv", "inputs.csv"):
        t = read_csv(out / name)["t"]
        counts[name] = t.size
        np.testing.assert_allclose(t, 0.05 * np.arange(t.size), atol=1e-12)
    assert min(counts.values()) >= KILL_AFTER_SAMPLES and max(counts.values()) - min(counts.values()) <= 1, (
        counts
    )
