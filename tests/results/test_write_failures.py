"""Results that cannot be written (issue 15, item 3): a parent that is a file, a read-only file system, a full
disk. Each gives one paragraph naming the path and the cause, exit status 74 (``WRITE_FAILURE_STATUS``: not 1,
which means a numerical failure), no traceback; where the summary can still be written it says ``"failed"``,
and the streamed tables end at the same complete row.

The read-only and full file systems are real: small ``tmpfs`` mounts (root with CAP_SYS_ADMIN; skipped with
the reason elsewhere). The full disk is also reproduced everywhere by an ``OSError(ENOSPC)`` injected into the
simulator's stream writer (``StreamWriter.flush``), in process.
"""

from __future__ import annotations

import errno
import json
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MURKIT = [sys.executable, "-m", "murkit.cli"]
WRITE_FAILURE_STATUS = 74
RUN_TIMEOUT_S = 300.0
STREAMED = ("trajectory.csv", "residuals.csv", "constraint_forces.csv")

#: One module, a row every step: about 0.5 MB of rows, more than the 256 KiB file system below holds.
SCENARIO = """\
murkit: 1
name: fill
modules:
  A: {preset: test-module, position: [0, 0, 0], velocity: [0.1, 0, 0, 0, 0, 0.1]}
simulation: {duration: 20.0, dt: 0.01, output_every: 1}
"""


def murkit(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MURKIT, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S)  # fmt: skip


def one_paragraph(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    assert proc.returncode == WRITE_FAILURE_STATUS, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    for word in words:
        assert word in proc.stderr, (word, proc.stderr)


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "fill.yaml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture
def mount(tmp_path: Path) -> Iterator[object]:
    """``mount(options)``: a fresh tmpfs under tmp_path, unmounted at the end (skips where mounting fails)."""
    points: list[Path] = []

    def make(options: str) -> Path:
        point = tmp_path / f"fs-{uuid.uuid4().hex[:6]}"
        point.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True,
                           text=True)  # fmt: skip
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here (needs root with CAP_SYS_ADMIN): {r.stderr.strip()}")
        points.append(point)
        return point

    yield make
    for point in points:
        subprocess.run(["umount", str(point)], capture_output=True)


def complete_rows(path: Path) -> int:
    data = path.read_bytes()
    assert data.endswith(b"\n"), f"{path.name} ends in a partial row"
    return data.count(b"\n") - 1


def test_a_parent_that_is_a_file(tmp_path: Path, scenario: Path) -> None:
    """``--out notes.txt/run``: the paragraph names ``notes.txt`` and says it is a file; nothing written."""
    (tmp_path / "notes.txt").write_text("mine")
    proc = murkit("simulate", scenario, "--out", "notes.txt/run", "--no-figures", cwd=tmp_path)
    one_paragraph(proc, "notes.txt", "is a file")
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_a_read_only_file_system(tmp_path: Path, scenario: Path, mount: object) -> None:
    """``--out`` on a read-only tmpfs: the paragraph names the folder and says the file system is read-only."""
    ro = mount("size=1m,ro")  # type: ignore[operator]
    proc = murkit("simulate", scenario, "--out", ro / "run", "--no-figures", cwd=tmp_path)
    one_paragraph(proc, str(ro / "run"), "read-only")


def test_a_full_disk(tmp_path: Path, scenario: Path, mount: object) -> None:
    """A 256 KiB tmpfs fills during the run: exit 74 naming the folder and "disk is full", the summary says
    ``"failed"`` with exit status 74, and the three streamed tables hold the same number of complete rows."""
    fs = mount("size=256k")  # type: ignore[operator]
    out = fs / "run"
    proc = murkit("simulate", scenario, "--out", out, "--no-figures", cwd=tmp_path)
    one_paragraph(proc, str(out), "disk is full")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["exit_status"] == WRITE_FAILURE_STATUS
    rows = {name: complete_rows(out / name) for name in STREAMED}
    assert len(set(rows.values())) == 1, rows


def test_a_full_disk_injected_at_the_writer(
    tmp_path: Path, scenario: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The stream writer's write fails with ENOSPC (injected; every machine): ``murkit simulate`` returns 74
    with one paragraph naming the folder and the cause, and the summary says ``"failed"``."""
    from murkit.cli import main
    from murkit.sim import recorder

    def full(self: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(recorder.StreamWriter, "flush", full)
    out = tmp_path / "run"
    code = main(["simulate", str(scenario), "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert code == WRITE_FAILURE_STATUS, err
    assert "disk is full" in err and str(out) in err and len(err.strip().splitlines()) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["exit_status"] == WRITE_FAILURE_STATUS
