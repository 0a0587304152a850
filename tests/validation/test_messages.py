"""Issue 15 item 13: error messages show plain numbers with units, name the file, and never echo control bytes.

Checked on the messages themselves (``str`` of the error, what any caller prints), not only after the command
line's last-resort filter: no ``np.float64(...)``, no character that a terminal would execute.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.report.result_data import load_result
from murkit.validation.align import align_commands_and_poses, check_time
from murkit.validation.compare import compare_runs
from murkit.validation.kalman import KinematicNoise
from murkit.validation.messages import number
from murkit.validation.readers import read_run_csv

HOSTILE = "\x1b[31mRED\x1b]0;pwned\x07\u202e"
"""A cell that would recolour the terminal, retitle its window and reverse the text after it."""


def _assert_terminal_safe(text: str) -> None:
    assert text.isprintable(), repr(text)
    assert "np." not in text, text


def test_numbers_are_plain_with_units() -> None:
    """The shortest text that reads back as the same double, then the unit."""
    assert number(np.float64(5.05), "s") == "5.05 s"
    assert number(np.float32(0.5)) == "0.5"
    assert number(np.int64(3), "samples") == "3 samples"
    assert float(number(np.float64(1 / 3))) == 1 / 3
    with pytest.raises(DataError) as err:
        check_time(np.array([0.0, 5.05, 5.0]), file="run.csv")
    assert "(5.05 s then 5 s)" in str(err.value)
    _assert_terminal_safe(str(err.value))
    with pytest.raises(DataError) as err:
        KinematicNoise(measurement_std=np.float64(-0.5), accel_psd=1.0)
    assert "got -0.5" in str(err.value)
    _assert_terminal_safe(str(err.value))


def test_a_cell_with_control_bytes_is_escaped(tmp_path: Path) -> None:
    path = tmp_path / "measured.csv"
    path.write_text(f"t,A.yaw\n0,0\n0.1,{HOSTILE}\n0.2,0\n", encoding="utf-8")
    with pytest.raises(DataError) as err:
        read_run_csv(path)
    text = str(err.value)
    _assert_terminal_safe(text)
    assert "\\x1b[31mRED\\x1b]0;pwned\\x07\\u202e" in text and "measured.csv" in text and "A.yaw" in text


def test_a_column_name_with_control_bytes_is_refused_escaped(tmp_path: Path) -> None:
    path = tmp_path / "measured.csv"
    path.write_text(f"t,A.{HOSTILE}\n0,0\n0.1,0\n0.2,0\n", encoding="utf-8")
    with pytest.raises(DataError) as err:
        read_run_csv(path)
    _assert_terminal_safe(str(err.value))
    assert "column 2" in str(err.value)
    run = tmp_path / "run"
    run.mkdir()
    (run / "trajectory.csv").write_text(f"t,{HOSTILE}.x\n0,0\n", encoding="utf-8")
    with pytest.raises(DataError) as err:
        load_result(run)
    _assert_terminal_safe(str(err.value))
    assert "trajectory.csv" in str(err.value)


def test_overlap_errors_name_the_file() -> None:
    """Streams that do not overlap: the error names the log they came from (bags) or both runs (compare)."""
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(DataError) as err:
        align_commands_and_poses(t, {"A.pwm1": t}, t + 5.0, {"A.x": t}, file="tank.bag")
    assert err.value.file == "tank.bag" and err.value.key == "t"
    sim = {"t": t, "A.yaw": np.sin(t)}
    measured = {"t": t + 5.0, "A.yaw": np.sin(t)}
    with pytest.raises(DataError) as err:
        compare_runs(sim, measured, ["A.yaw"], sim_file="sim.csv", measured_file="measured.csv")
    text = str(err.value)
    assert err.value.file == "measured.csv" and "sim.csv" in text
    _assert_terminal_safe(text)
