"""Result folders murkit can be trusted with (issue 15, items 1 and 2; issue 14's one run lifecycle).

Each test runs the real ``murkit`` command (a subprocess, with this checkout's sources) on a real folder and
checks what the README promises: nothing of the user's is removed, ``--force`` replaces only a folder murkit
marked as its own, a folder in use by a live run is refused, and every refusal is one paragraph with exit
status 2 and no traceback.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from murkit.errors import MurkitInputError

ROOT = Path(__file__).resolve().parents[2]
MURKIT = [sys.executable, "-m", "murkit.cli"]
SCENARIO = ROOT / "examples" / "case-a.yaml"
#: Hang guards, far above the few seconds these runs take on an idle machine.
RUN_TIMEOUT_S = 300.0
START_TIMEOUT_S = 120.0

LONG_SCENARIO = """\
murkit: 1
name: long
modules:
  A: {preset: test-module, position: [0, 0, 0]}
simulation: {duration: 360000.0, dt: 0.01, output_every: 100}
"""


MARKER = ".murkit-run.json"


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The folder's marker document (read as any tool would), or None."""
    path = folder / MARKER
    return json.loads(path.read_text()) if path.is_file() else None


def murkit(
    *args: str | Path, cwd: Path, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MURKIT, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, env=env)  # fmt: skip


def simulate(
    out: Path | str, *extra: str, cwd: Path, scenario: Path = SCENARIO
) -> subprocess.CompletedProcess[str]:
    return murkit("simulate", scenario, "--out", out, "--no-figures", *extra, cwd=cwd)


def refused(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    """Exit 2, one paragraph naming ``words``, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    for word in words:
        assert word in proc.stderr, (word, proc.stderr)


def test_a_result_folder_is_marked_and_its_summary_records_the_run(tmp_path: Path) -> None:
    """The folder made by ``murkit simulate`` carries the marker (command, run id, pid) and the summary ends
    with the same run id, the status and the exit status; the marker lists the files murkit wrote."""
    proc = simulate("out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    marker = read_marker(tmp_path / "out")
    assert marker is not None and marker["command"] == "simulate" and len(marker["run_id"]) == 32
    assert isinstance(marker["pid"], int) and marker["status"] == "completed" and marker["exit_status"] == 0
    assert set(marker["files"]) == {
        "trajectory.csv",
        "residuals.csv",
        "constraint_forces.csv",
        "summary.json",
    }
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["run_id"] == marker["run_id"] and summary["status"] == "completed"
    assert summary["exit_status"] == 0


def test_force_keeps_the_scenario_and_the_users_files_inside_the_folder(tmp_path: Path) -> None:
    """The scenario being run, kept inside ``--out``, and a note the user added survive ``--force``; murkit's
    own files are replaced by the new run's."""
    out = tmp_path / "out"
    assert simulate(out, cwd=tmp_path).returncode == 0
    first = json.loads((out / "summary.json").read_text()).get("run_id")
    scenario = out / "case.yaml"
    scenario.write_text(SCENARIO.read_text())
    (out / "notes.txt").write_text("mine")
    proc = simulate(out, "--force", cwd=tmp_path, scenario=scenario)
    assert proc.returncode == 0, proc.stderr
    assert scenario.is_file() and (out / "notes.txt").is_file(), "--force removed the user's files"
    assert scenario.read_text() == SCENARIO.read_text() and (out / "notes.txt").read_text() == "mine"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run_id"] != first and summary["status"] == "completed"
    marker = read_marker(out)
    assert marker is not None and sorted(marker["kept"]) == ["case.yaml", "notes.txt"]


def test_force_refuses_a_folder_murkit_did_not_mark(tmp_path: Path) -> None:
    """A project folder with ``.git/``, ``src/`` and a stray ``summary.json`` is not murkit's: ``--force`` is
    refused and every file stays."""
    out = tmp_path / "project"
    (out / ".git").mkdir(parents=True)
    (out / "src").mkdir()
    (out / "src" / "main.c").write_text("int main(void) { return 0; }\n")
    (out / "summary.json").write_text("{}\n")
    refused(simulate(out, "--force", cwd=tmp_path), str(out), "refusing")
    assert (out / "src" / "main.c").is_file() and (out / ".git").is_dir() and (out / "summary.json").is_file()


@pytest.mark.parametrize("case", ["dot", "home", "git"])
def test_force_never_clears_the_working_folder_the_home_folder_or_a_repository(
    tmp_path: Path, case: str
) -> None:
    """Even a folder murkit marked is not cleared by ``--force`` when it is ``.``, the home folder or holds
    ``.git``: exit 2 naming the reason; the files stay."""
    work = tmp_path / "work"
    work.mkdir()
    assert simulate(".", cwd=work).returncode == 0  # an empty working folder may receive results
    (work / "mine.txt").write_text("keep")
    env = dict(os.environ)
    out, reason = {"dot": (".", "working folder"), "home": (str(work), "home folder"), "git": (".", ".git")}[
        case
    ]
    if case == "home":
        env["HOME"] = str(work)
    if case == "git":
        (work / ".git").mkdir()
        out, cwd = str(work), tmp_path
    else:
        cwd = work
    proc = murkit("simulate", SCENARIO, "--out", out, "--no-figures", "--force", cwd=cwd, env=env)
    refused(proc, reason)
    assert (work / "mine.txt").read_text() == "keep" and (work / "trajectory.csv").is_file()


def test_root_is_never_cleared() -> None:
    """``/`` is refused by ``--force`` whatever it holds (checked without touching it)."""
    from murkit.results import check_out_dir

    with pytest.raises(MurkitInputError, match="root folder"):
        check_out_dir("/", force=True)


def test_a_symbolic_link_as_out_is_refused_with_its_target(tmp_path: Path) -> None:
    """``--out`` naming a link to a result folder: one paragraph naming the link and its target, exit 2, the
    folder behind it untouched."""
    assert simulate("real", cwd=tmp_path).returncode == 0
    before = sorted(p.name for p in (tmp_path / "real").iterdir())
    (tmp_path / "link").symlink_to("real")
    refused(simulate("link", "--force", cwd=tmp_path), "symbolic link", "real")
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == before


def _wait_running(out: Path, proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            if json.loads((out / "summary.json").read_text()).get("status") == "running":
                if (out / "trajectory.csv").exists():
                    return
        except (OSError, ValueError):
            pass
        time.sleep(0.1)
    raise AssertionError("the first run never started")


def test_a_folder_in_use_by_a_live_run_is_refused(tmp_path: Path) -> None:
    """While one ``murkit simulate`` runs into a folder, a second one on it (with ``--force``) is refused with
    the first run's command and pid named, and the first run's files are left alone; once the first has
    ended (SIGTERM), ``--force`` may replace the folder."""
    scenario = tmp_path / "long.yaml"
    scenario.write_text(LONG_SCENARIO)
    out = tmp_path / "out"
    first = subprocess.Popen([*MURKIT, "simulate", str(scenario), "--out", str(out), "--no-figures"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        _wait_running(out, first)
        run_id = json.loads((out / "summary.json").read_text()).get("run_id")
        second = simulate(out, "--force", cwd=tmp_path)
        refused(second, "in use", "simulate", f"pid {first.pid}")
        assert json.loads((out / "summary.json").read_text()).get("run_id") == run_id
        assert (out / "trajectory.csv").is_file()
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=RUN_TIMEOUT_S)
    assert first.returncode == 143
    assert simulate(out, "--force", cwd=tmp_path).returncode == 0


def test_run_folder_lock_is_exclusive_within_the_api(tmp_path: Path) -> None:
    """Two :class:`RunFolder` on one path: the second is refused while the first holds it, and the lock file
    stays when the first is released (its inode is the lock)."""
    from murkit.results import LOCK_NAME, MARKER_NAME, RunFolder

    with RunFolder.create(tmp_path / "out", command="simulate") as folder:
        folder.write_running("x")
        with pytest.raises(MurkitInputError, match="in use"):
            RunFolder.create(tmp_path / "out", command="simulate", force=True)
        folder.finish("completed", 0)
    assert (tmp_path / "out" / LOCK_NAME).exists() and (tmp_path / "out" / MARKER_NAME).exists()
    with RunFolder.create(tmp_path / "out", command="simulate", force=True) as again:
        assert again.run_id != folder.run_id
