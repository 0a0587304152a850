"""SIGINT and SIGTERM in every phase of `murkit simulate` (issue 15, item 8), sent to the installed command.

Each test starts the console script with the test hook ``MURKIT_TEST_PAUSE_AT=<phase>``
(:data:`murkit.interrupt.PAUSE_ENV`): the process pauses at the start of that phase and says so on stderr, the
test sends the signal then, and the phase goes on with the signal received (in CasADi's build and C
generation it is only remembered, as a handler's exception could be swallowed there). The compile phase
uses a stand-in compiler that never finishes (``CC``), so the test shows the child is stopped: the run would
otherwise wait 600 s, ten times the test's timeout.

What every phase must give (reference: the shell convention ``128 + N`` for a process ended by signal N, and
the result-folder contract of spec 00 and decision 010): exit status 130 / 143, no traceback, and either no
result folder (while loading: nothing was written) or a summary that is not "running" whose ``exit_status``
is the process's. The build phases say "interrupted" with ``interrupted_phase`` and no step taken; a signal
while the results or figures of a completed run are written leaves "completed" (the results are whole) with
``"figures": "interrupted"``.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from murkit.interrupt import PAUSE_ENV

MURKIT = Path(sys.executable).with_name("murkit")
pytestmark = pytest.mark.skipif(not MURKIT.exists(), reason="needs the installed murkit console script")

#: Wall time allowed for the process to reach the paused phase, and to end after the signal, s (far above
#: the idle times, ~2 s and well under 1 s; far below the stand-in compiler's 600 s).
START_TIMEOUT_S = 120.0
EXIT_TIMEOUT_S = 60.0

SCENARIO = """\
murkit: 1
name: tank-pair
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {wrench: [10, 0, 0, 0, 0, 1]}
  B: {wrench: [10, 0, 0, 0, 0, 0]}
simulation: {duration: DURATION, dt: 0.005, output_every: 20CODEGEN}
"""

FAKE_CC = """\
#!/bin/sh
# a compiler that answers --version and then never finishes a compile (it leaves a working file first)
if [ "$1" = "--version" ]; then echo "fakecc 1.0"; exit 0; fi
echo $$ > "$FAKECC_PID"
touch "${TMPDIR:-/tmp}/ccFAKE.o"
exec sleep 600
"""


def _scenario(tmp_path: Path, duration: float, codegen: str | None = None) -> Path:
    text = SCENARIO.replace("DURATION", repr(duration))
    text = text.replace("CODEGEN", f", codegen: {codegen}" if codegen else "")
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    return path


def _fake_cc(tmp_path: Path) -> Path:
    path = tmp_path / "fakecc"
    path.write_text(FAKE_CC)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def _env(tmp_path: Path, **extra: str) -> dict[str, str]:
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache"), "TMPDIR": str(tmp)}
    return env | extra


def _start(scenario: Path, out: Path, env: dict[str, str], *flags: str) -> subprocess.Popen[str]:
    cmd = [str(MURKIT), "simulate", str(scenario), "--out", str(out), "--verbose", *flags]
    return subprocess.Popen(cmd, env=env, cwd=scenario.parent, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


def _wait_for(proc: subprocess.Popen[str], line: str) -> list[str]:
    """Read stderr until a line containing ``line``; returns the lines read."""
    assert proc.stderr is not None
    seen: list[str] = []
    while True:
        got = proc.stderr.readline()
        if not got:
            proc.kill()
            out, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
            pytest.fail(f"the process ended before {line!r}: {seen} {out} {err}")
        seen.append(got)
        if line in got:
            return seen


def _signal_at(
    tmp_path: Path, phase: str, sig: signal.Signals, *, duration: float = 2.0, flags: tuple[str, ...] = ()
) -> tuple[int, str, Path]:
    scenario = _scenario(tmp_path, duration)
    out = tmp_path / "out"
    proc = _start(scenario, out, _env(tmp_path, **{PAUSE_ENV: phase}), *flags)
    _wait_for(proc, f"paused at phase {phase}")
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    return proc.returncode, stderr, out


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


SIGNALS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["INT", "TERM"])


@SIGNALS
def test_signal_while_loading_writes_nothing(tmp_path: Path, sig: signal.Signals) -> None:
    code, stderr, out = _signal_at(tmp_path, "load", sig)
    assert code == 128 + sig, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr and "loading the scenario" in stderr
    assert not out.exists()


@SIGNALS
@pytest.mark.parametrize("phase", ["build", "graphs", "codegen"])
def test_signal_while_building_says_interrupted_before_any_step(
    tmp_path: Path, sig: signal.Signals, phase: str
) -> None:
    """In the CLI's build, inside CasADi's graph building (the signal only remembered there) and inside the
    C generation of a cache lookup: "interrupted" in that phase, no step, the process's exit status."""
    code, stderr, out = _signal_at(tmp_path, phase, sig)
    assert code == 128 + sig, stderr
    assert "Traceback" not in stderr and "no step was taken" in stderr
    summary = _summary(out)
    assert summary["status"] == "interrupted" and summary["exit_status"] == code
    assert summary["interrupted_phase"] == phase and summary["t_reached"] == 0.0
    assert sig.name in summary["message"]


@SIGNALS
def test_signal_while_stepping_keeps_the_rows(tmp_path: Path, sig: signal.Signals) -> None:
    code, stderr, out = _signal_at(tmp_path, "stepping", sig, duration=36000.0)
    assert code == 128 + sig, stderr
    summary = _summary(out)
    assert summary["status"] == "interrupted" and summary["exit_status"] == code
    assert summary["interrupted_phase"] == "stepping" and summary["t_reached"] < 36000.0


@SIGNALS
@pytest.mark.parametrize("phase", ["results", "figures"])
def test_signal_after_a_completed_run_records_the_figures_interrupted(
    tmp_path: Path, sig: signal.Signals, phase: str
) -> None:
    """The results of the completed run are whole (written to the end inside their deferred block); the
    figures are not drawn; the summary says so and carries the process's exit status."""
    code, stderr, out = _signal_at(tmp_path, phase, sig)
    assert code == 128 + sig, stderr
    assert "Traceback" not in stderr and "figures interrupted" in stderr
    summary = _summary(out)
    assert summary["status"] == "completed" and summary["exit_status"] == code
    assert summary["figures"] == "interrupted" and summary["t_reached"] == pytest.approx(2.0)
    assert not list(out.glob("*.png"))
    assert (out / "trajectory.csv").read_text().count("\n") == 1 + 1 + 400 // 20


def _compile_interrupted(tmp_path: Path, sig: signal.Signals, codegen: str, duration: float) -> dict:
    """Signal a run whose compiler never finishes once it runs: the child is gone and nothing is left."""
    scenario = _scenario(tmp_path, duration, codegen)
    pid_file = tmp_path / "fakecc.pid"
    env = _env(tmp_path, CC=str(_fake_cc(tmp_path)), FAKECC_PID=str(pid_file))
    out = tmp_path / "out"
    proc = _start(scenario, out, env, "--no-figures")
    _wait_for(proc, "phase compile")
    deadline = time.monotonic() + START_TIMEOUT_S
    while not pid_file.exists() or not pid_file.read_text().strip():  # the compiler child is running
        assert proc.poll() is None and time.monotonic() < deadline, "the compiler did not start"
        time.sleep(0.01)
    pid = int(pid_file.read_text())
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)  # the compiler would sleep 600 s
    assert proc.returncode == 128 + sig, stderr
    assert "Traceback" not in stderr
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert list((tmp_path / "tmp").iterdir()) == []  # the compiler's working file went with its folder
    assert [p.name for p in (tmp_path / "cache").iterdir()] == []
    summary = _summary(out)
    assert summary["status"] == "interrupted" and summary["exit_status"] == proc.returncode
    assert summary["interrupted_phase"] == "compile"
    return summary


@SIGNALS
def test_signal_while_compiling_at_build_stops_the_compiler(tmp_path: Path, sig: signal.Signals) -> None:
    """``codegen: always`` compiles while the model is built (outside the deferred chunks)."""
    summary = _compile_interrupted(tmp_path, sig, "always", 2.0)
    assert summary["t_reached"] == 0.0


@SIGNALS
def test_signal_while_compiling_mid_run_stops_the_compiler(tmp_path: Path, sig: signal.Signals) -> None:
    """``codegen: auto`` on a 10-hour run compiles after its first measured steps, inside a chunk that a
    signal may not cut: the compiler is stopped at once, the chunk ends in the virtual machine, and the run
    ends there with its rows."""
    summary = _compile_interrupted(tmp_path, sig, "auto", 36000.0)
    assert 0.0 < summary["t_reached"] < 36000.0 and summary["engine"] == "vm"
    assert summary["compile_cache_hit"] is None


P7 = Path(__file__).resolve().parents[2] / "examples" / "docking-p7.yaml"


def _dock_at(tmp_path: Path, phase: str, sig: signal.Signals) -> tuple[int, str, Path]:
    out = tmp_path / "out"
    cmd = [str(MURKIT), "dock", str(P7), "--samples", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, env=_env(tmp_path, **{PAUSE_ENV: phase}), cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    _wait_for(proc, f"paused at phase {phase}")
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=EXIT_TIMEOUT_S)
    return proc.returncode, stderr, out


@SIGNALS
def test_dock_signal_while_loading_or_building(tmp_path: Path, sig: signal.Signals) -> None:
    """`murkit dock` in-process: while loading nothing is written; while the controllers' CasADi problems
    are built (the signal only remembered there) the summary says "interrupted" before the first sample."""
    (tmp_path / "load").mkdir()
    code, stderr, out = _dock_at(tmp_path / "load", "load", sig)
    assert code == 128 + sig and "Traceback" not in stderr and not out.exists()
    (tmp_path / "build").mkdir()
    code, stderr, out = _dock_at(tmp_path / "build", "build", sig)
    assert code == 128 + sig and "Traceback" not in stderr, stderr
    summary = _summary(out)
    assert summary["status"] == "interrupted" and summary["exit_status"] == code
    assert summary["t_reached"] == 0.0


@SIGNALS
def test_dock_signal_while_drawing_the_figures(tmp_path: Path, sig: signal.Signals) -> None:
    code, stderr, out = _dock_at(tmp_path, "figures", sig)
    assert code == 128 + sig and "Traceback" not in stderr and "figures interrupted" in stderr, stderr
    summary = _summary(out)
    assert summary["status"] == "completed" and summary["exit_status"] == code
    assert summary["figures"] == "interrupted" and summary["steps"] == 2
    assert not list(out.glob("*.png"))
