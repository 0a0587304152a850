"""CSV readers (spec 03: "the same code must accept a user's CSV files"): documented columns accepted,
malformed files refused with a DataError naming the file and the column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.sysid.data import MIN_SAMPLES, read_bollard_runs, read_decay_runs, read_tow_runs

HEADER = "run,t,speed,f_m1,f_m2,f_m3,phi_deg"


def _rows(n: int = 40, run: int = 1, t0: float = 0.0) -> list[str]:
    return [f"{run},{t0 + 0.05 * i:.3f},0.5,3,2,4,60" for i in range(n)]


def _write(tmp_path: Path, lines: list[str], name: str = "runs.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_tow_file_with_two_runs_and_a_comment_is_read_and_combined(tmp_path: Path) -> None:
    """Two runs split by the run column; f_D = 3 + 2 - 4 cos 60 deg = 3 N in every row (spec 03 step 3)."""
    path = _write(tmp_path, ["# a comment", HEADER, *_rows(40, 1), *_rows(30, 2)])
    runs = read_tow_runs(path)
    assert [r.label for r in runs] == [f"{path}#1", f"{path}#2"]
    assert [r.t.size for r in runs] == [40, 30]
    np.testing.assert_allclose(runs[0].force, 3.0)


def test_combined_force_column_is_accepted(tmp_path: Path) -> None:
    """f_total replaces the three sensors (a rotating rig's torque)."""
    path = _write(tmp_path, ["t,speed,f_total", *[f"{0.05 * i:.2f},0.4,0.12" for i in range(30)]])
    (run,) = read_tow_runs(path)
    np.testing.assert_allclose(run.force, 0.12)


@pytest.mark.parametrize(
    ("lines", "column", "fragment"),
    [
        (
            ["run,t,speed,f_m1,f_m2,phi_deg", *[r.rsplit(",", 2)[0] + ",60" for r in _rows()]],
            "f_m3",
            "missing column",
        ),
        ([HEADER, *_rows(5), "1,0.1,0.5,3,2,4,60", *_rows(40, t0=10.0)], "t", "not strictly increasing"),
        ([HEADER, *_rows(MIN_SAMPLES - 1)], "t", "samples"),
        ([HEADER, *_rows(10), "1,0.5,0.5,nan,2,4,60", *_rows(30, t0=1.0)], "f_m1", "NaN"),
        ([HEADER, *_rows(10), "1,0.5,0.5,3,,4,60", *_rows(30, t0=1.0)], "f_m2", "empty cell"),
        ([HEADER, *_rows(10), "1,0.5,fast,3,2,4,60", *_rows(30, t0=1.0)], "speed", "not a number"),
        ([HEADER, *_rows(10), *_rows(30, t0=5.0)], "t", "not uniform"),
    ],
    ids=["missing-column", "non-monotonic-time", "too-few-points", "nan", "empty-cell", "text", "gap"],
)
def test_malformed_tow_files_name_file_and_column(
    tmp_path: Path, lines: list[str], column: str, fragment: str
) -> None:
    """Each defect gives a DataError whose file and key are the file and the offending column."""
    path = _write(tmp_path, lines)
    with pytest.raises(DataError) as info:
        read_tow_runs(path)
    assert info.value.file == str(path) and info.value.key == column
    assert fragment in str(info.value) and str(path) in str(info.value)


def test_thruster_tows_need_pwm(tmp_path: Path) -> None:
    """require_pwm makes pwm_us a required column."""
    path = _write(tmp_path, [HEADER, *_rows()])
    with pytest.raises(DataError) as info:
        read_tow_runs(path, require_pwm=True)
    assert info.value.key == "pwm_us"


def test_missing_file_is_a_data_error(tmp_path: Path) -> None:
    """A path that does not exist is named in the error."""
    with pytest.raises(DataError) as info:
        read_tow_runs(tmp_path / "nope.csv")
    assert info.value.file == str(tmp_path / "nope.csv")


def test_bollard_and_decay_readers(tmp_path: Path) -> None:
    """Bollard: t, pwm_us, thrust (+ rpm). Decay: roll_deg converted to rad; missing roll named."""
    b = _write(tmp_path, ["t,pwm_us,thrust", *[f"{0.05 * i:.2f},1600,5" for i in range(30)]], "b.csv")
    (run,) = read_bollard_runs(b)
    assert run.rpm is None and run.thrust.size == 30
    d = _write(tmp_path, ["t,roll_deg", *[f"{0.05 * i:.2f},90" for i in range(30)]], "d.csv")
    (dec,) = read_decay_runs(d)
    np.testing.assert_allclose(dec.roll, np.pi / 2)
    bad = _write(tmp_path, ["t,pitch", *[f"{0.05 * i:.2f},1" for i in range(30)]], "bad.csv")
    with pytest.raises(DataError) as info:
        read_decay_runs(bad)
    assert info.value.key == "roll"


def test_decay_release_angle_column(tmp_path: Path) -> None:
    """roll0_deg gives the release angle (converted to rad) per run; without it the first sample is used; a
    release angle that changes within a run is refused naming the column."""
    lines = ["run,t,roll_deg,roll0_deg"]
    lines += [f"1,{0.1 * i:.1f},{10 - i:.1f},10.5" for i in range(25)]
    lines += [f"2,{0.1 * i:.1f},{-20 + i:.1f},-20" for i in range(25)]
    first, second = read_decay_runs(_write(tmp_path, lines, "d.csv"))
    assert first.release_roll == pytest.approx(np.radians(10.5))
    assert second.release_roll == pytest.approx(np.radians(-20.0))
    (plain,) = read_decay_runs(
        _write(tmp_path, ["t,roll", *[f"{0.1 * i:.1f},0.3" for i in range(25)]], "p.csv")
    )
    assert plain.roll0 is None and plain.release_roll == pytest.approx(0.3)
    bad = _write(tmp_path, ["t,roll,roll0", *[f"{0.1 * i:.1f},0.3,{0.3 if i else 0.2}" for i in range(25)]])
    with pytest.raises(DataError) as info:
        read_decay_runs(bad)
    assert info.value.key == "roll0" and "one value per run" in str(info.value)
