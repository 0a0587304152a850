"""``murkit report`` as a command: files written, and bad folders exit 2 with the file and key named."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader

from murkit.results import read_csv

MURKIT = [str(Path(sys.executable).with_name("murkit"))]  # the installed console script


def _murkit(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MURKIT, *args], capture_output=True, text=True, timeout=120, check=False)


def test_report_command_writes_html_figures_and_mcap(circle_result: Path) -> None:
    """Exit 0; report.html, the PNG figures and run.mcap exist; the MCAP holds one /tf message per CSV row."""
    result = _murkit("report", str(circle_result), "--mcap")
    assert result.returncode == 0, result.stderr
    assert "report.html" in result.stdout and "run.mcap" in result.stdout
    assert (circle_result / "report.html").stat().st_size > 1_000_000  # plotly.js alone is several MB
    assert len(list((circle_result / "figures").glob("*.png"))) == 6
    with (circle_result / "run.mcap").open("rb") as fh:
        tf = sum(1 for _ in make_reader(fh).iter_messages(topics=["/tf"]))
    assert tf == read_csv(circle_result / "trajectory.csv")["t"].size


def test_bad_folders_exit_2_without_traceback(circle_result: Path, tmp_path: Path) -> None:
    """A missing folder, and a trajectory lacking a column, give exit 2 and a message naming file and key."""
    missing = _murkit("report", str(tmp_path / "nope"), "--no-figures")
    assert missing.returncode == 2
    assert "does not exist" in missing.stderr and "Traceback" not in missing.stderr
    path = circle_result / "trajectory.csv"
    lines = path.read_text().splitlines()
    lines[0] = lines[0].replace("A.qx", "A.qX")
    path.write_text("\n".join(lines) + "\n")
    bad = _murkit("report", str(circle_result), "--no-figures")
    assert bad.returncode == 2
    assert "trajectory.csv" in bad.stderr and "A.qx" in bad.stderr and "Traceback" not in bad.stderr
