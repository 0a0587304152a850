"""Error messages as they reach the terminal (issue 15, item 13, the ``murkit compare`` part).

A message quoting numbers shows them as a person writes them (``5.05``, not ``np.float64(5.05)``); a message
about runs that do not overlap names both files and their time spans; a cell of a user's CSV holding control
bytes (an ANSI escape, a bell) is shown escaped (``\\x1b``), never sent raw to the terminal.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

MURKIT = [sys.executable, "-m", "murkit.cli"]
RUN_TIMEOUT_S = 300.0
T = np.arange(0.0, 10.0, 0.05)


def _write(path: Path, t: np.ndarray, cells: dict[int, str] | None = None) -> Path:
    rows = [f"{x:.10g},{0.1 * np.sin(x):.6g},0" for x in t]
    for k, text in (cells or {}).items():
        rows[k] = text
    path.write_text("t,A.u,A.yaw\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def compare(tmp_path: Path, measured: Path) -> subprocess.CompletedProcess[str]:
    sim = _write(tmp_path / "sim.csv", T)
    args = ["compare", str(sim), str(measured), "--signals", "A.u", "--out", str(tmp_path / "cmp")]
    proc = subprocess.run(
        [*MURKIT, *args], capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=tmp_path
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "cmp").exists()
    return proc


def test_numbers_are_printed_plainly(tmp_path: Path) -> None:
    """A repeated time stamp 5.05 s: the message says ``5.05 s then 5.05 s``."""
    t = T.copy()
    t[102] = t[101]
    proc = compare(tmp_path, _write(tmp_path / "measured.csv", t))
    assert "np.float64" not in proc.stderr and "(5.05 s then 5.05 s)" in proc.stderr, proc.stderr


def test_runs_that_do_not_overlap_name_both_files(tmp_path: Path) -> None:
    """Measured 100 s later than simulated: both file names and both spans are in the message."""
    measured = _write(tmp_path / "late.csv", T + 100.0)
    proc = compare(tmp_path, measured)
    assert "sim.csv" in proc.stderr and "late.csv" in proc.stderr, proc.stderr
    assert "t from 0 to 9.95 s" in proc.stderr and "t from 100 to 109.95 s" in proc.stderr


@pytest.mark.parametrize("raw", ["\x1b[31mred", "bell\x07", "back\x08space", "csi\x9b2J"])
def test_control_bytes_from_a_cell_are_escaped(tmp_path: Path, raw: str) -> None:
    """A cell with an escape sequence or other control byte: stderr holds none of them, but their escaped
    form, so the user sees what is in the file and the terminal is not steered."""
    measured = _write(tmp_path / "ctrl.csv", T, {5: f"0.25,{raw},0"})
    proc = compare(tmp_path, measured)
    assert not any(ch in proc.stderr for ch in "\x1b\x07\x08\x9b"), repr(proc.stderr)
    assert repr(raw)[1:-1] in proc.stderr, proc.stderr
