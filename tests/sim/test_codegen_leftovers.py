"""The code generator leaves no temporary files behind (issue 15, item 13) and its compiler is stoppable (item 8).

The compiler runs in a private build folder inside the cache folder with ``TMPDIR`` pointed there; the folder
goes whatever the outcome. Each test points ``TMPDIR`` at a folder of its own and checks that it, and the
cache folder, hold nothing new afterwards but the library, its hash record and the record of compile times:
after a real compile, after a compiler that fails, after a compiler stopped while it runs (its whole process
group killed: the stand-in compiler's own child, ``sleep``, is gone too), and after a full `murkit simulate`
with ``codegen: always``.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from murkit.sim.codegen import cache
from murkit.sim.codegen.cache import CompileInterrupted, compile_library

SOURCE = "double murkit_advance(void) { return 0.0; }\nint murkit_outputs(void) { return 0; }\n"
compiler = cache.find_compiler()

#: Wall time allowed for a stand-in compiler to start, s (far above the idle ~10 ms).
START_TIMEOUT_S = 60.0

FAILING_CC = """\
#!/bin/sh
if [ "$1" = "--version" ]; then echo "failcc 1.0"; exit 0; fi
touch "${TMPDIR:-/tmp}/ccLEFT.s" ./work.o
echo "murkit.c:1: error: no" >&2
exit 1
"""

HANGING_CC = """\
#!/bin/sh
if [ "$1" = "--version" ]; then echo "hangcc 1.0"; exit 0; fi
touch "${TMPDIR:-/tmp}/ccLEFT.s"
sleep 600 &
echo $! > "$HANGCC_PID"
wait
"""


@pytest.fixture
def tmpdir_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def _script(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def _folder(tmp_path: Path) -> Path:
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    return folder


@pytest.mark.skipif(compiler is None, reason="needs a C compiler")
def test_a_real_compile_leaves_the_library_only(tmp_path: Path, tmpdir_env: Path) -> None:
    folder = _folder(tmp_path)
    assert compiler is not None
    lib, seconds = compile_library(SOURCE, compiler, folder)
    assert seconds > 0.0 and lib.is_file()
    assert sorted(p.name for p in folder.iterdir()) == sorted([lib.name, lib.with_suffix(".sha256").name])
    assert list(tmpdir_env.iterdir()) == []


def test_a_failing_compiler_leaves_nothing(tmp_path: Path, tmpdir_env: Path) -> None:
    folder = _folder(tmp_path)
    cc = _script(tmp_path, "failcc", FAILING_CC)
    with pytest.raises(subprocess.CalledProcessError) as err:
        compile_library(SOURCE, cc, folder)
    assert "error: no" in str(err.value.output)  # the compiler's message is kept for the warning
    assert list(folder.iterdir()) == [] and list(tmpdir_env.iterdir()) == []


def test_a_stopped_compiler_is_killed_with_its_children_and_leaves_nothing(
    tmp_path: Path, tmpdir_env: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``stop`` turns True once the compiler's child runs: the call returns at once (not after 600 s) with
    CompileInterrupted, and the process group is gone."""
    folder = _folder(tmp_path)
    pid_file = tmp_path / "child.pid"
    monkeypatch.setenv("HANGCC_PID", str(pid_file))
    cc = _script(tmp_path, "hangcc", HANGING_CC)
    deadline = time.monotonic() + START_TIMEOUT_S

    def stop() -> bool:
        assert time.monotonic() < deadline, "the stand-in compiler did not start"
        return pid_file.exists() and bool(pid_file.read_text().strip())

    with pytest.raises(CompileInterrupted):
        compile_library(SOURCE, cc, folder, stop=stop)
    child = int(pid_file.read_text())
    while not _gone(child):  # killed with its group; reaped by init (or a zombie where init does not reap)
        assert time.monotonic() < deadline, "the compiler's child outlived the stop"
        time.sleep(0.01)
    assert list(folder.iterdir()) == [] and list(tmpdir_env.iterdir()) == []


def _gone(pid: int) -> bool:
    """Whether a process has ended: no such process, or a zombie (dead, not yet reaped)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        return True
    return fields[0] in ("Z", "X")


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
simulation: {duration: 1.0, dt: 0.005, codegen: always}
"""


@pytest.mark.skipif(compiler is None, reason="needs a C compiler")
def test_a_compiled_cli_run_leaves_nothing_in_the_temporary_folder(tmp_path: Path, tmpdir_env: Path) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    env = {**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache"), "TMPDIR": str(tmpdir_env)}
    cmd = [sys.executable, "-m", "murkit.cli", "simulate", str(scenario), "--out", str(tmp_path / "out"),
           "--no-figures"]  # fmt: skip
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["engine"] == "c" and summary["compile_cache_hit"] is False
    names = {p.suffix for p in (tmp_path / "cache").iterdir()}
    assert names == {".so", ".sha256", ".json"}  # library, hash record, record of compile times
    assert list(tmpdir_env.iterdir()) == []
