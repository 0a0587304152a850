"""``murkit identify drag`` refuses fits that cannot be physical, naming the likely cause (issue 16 item 6,
issue 15 item 7).

Reference: the world's units. The files are the shipped towing data (``tow_surge.csv``, ``tow_pitch.csv``,
synthetic, made by murkit's generator from table P4) with one column converted the way a user's logger would
have written it: forces in kilogram-force (divided by g = 9.80665 N/kgf), speeds in cm/s (times 100), pitch
rates in deg/s. The conversion is done here, in the test, from the published definitions of the units; what
is checked is that the command exits 2 with the diagnosis, names the unit mistake, the file and the column,
and writes nothing (no preset tagged "measured"). On murkit 499f2c6 each of these exited 0 with both
coefficients 0 and wrote the preset.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

from murkit.sysid import synthetic as S

DATA = Path(S.__file__).parent / "data"
KGF_N = 9.80665
"""One kilogram-force in newtons (standard gravity, CGPM 1901)."""


def murkit(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, timeout=600
    )


def converted(src: Path, dst: Path, columns: tuple[str, ...], factor: float) -> Path:
    """``src`` with ``columns`` multiplied by ``factor`` (comment lines dropped)."""
    with src.open(newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header = rows[0]
    cols = [header.index(c) for c in columns]
    with dst.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows[1:]:
            w.writerow([repr(float(v) * factor) if i in cols else v for i, v in enumerate(r)])
    return dst


CASES = [
    # (name, source, axis, converted columns, factor, words the cause is named with, column named)
    ("kgf", "tow_surge.csv", "surge", ("f_m1", "f_m2", "f_m3"), 1.0 / KGF_N, "kilogram-force", "f_m1"),
    ("cm_per_s", "tow_surge.csv", "surge", ("speed",), 100.0, "cm/s", "speed"),
    ("deg_per_s", "tow_pitch.csv", "pitch", ("speed",), 180.0 / math.pi, "deg/s", "speed"),
]


@pytest.mark.parametrize(("name", "source", "axis", "columns", "factor", "cause", "column"), CASES)
def test_unit_mistake_refused_with_the_cause_file_and_column_named(
    tmp_path: Path,
    name: str,
    source: str,
    axis: str,
    columns: tuple[str, ...],
    factor: float,
    cause: str,
    column: str,
) -> None:
    """Exit 2, the diagnosis and the unit mistake named with file and column; the output folder not made."""
    data = converted(DATA / source, tmp_path / f"{name}.csv", columns, factor)
    out = tmp_path / "out"
    proc = murkit("identify", "drag", f"{axis}={data}", "--out", str(out))
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "cannot be physical" in proc.stderr and cause in proc.stderr, proc.stderr
    assert f"{name}.csv" in proc.stderr and column in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_drag_below_the_bracket_refused_naming_the_bracket(tmp_path: Path) -> None:
    """A bracket drag larger than the measured force (here 4x table P6) leaves every fused point negative: exit 2
    naming the opposing points and the bracket drag that exceeds them (the data alone cannot tell this from
    forces in kgf: both are named)."""
    out = tmp_path / "out"
    proc = murkit(
        "identify", "drag", f"surge={DATA / 'tow_surge.csv'}", "--bracket", "100", "16", "--out", str(out)
    )
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "oppose their speed" in proc.stderr and "100 |u| u + 16 u, exceeds them" in proc.stderr, (
        proc.stderr
    )
    assert not out.exists()


def test_r2_floor_refuses_a_fit_that_does_not_follow_the_law(tmp_path: Path) -> None:
    """Shipped surge data with ``--min-r2 0.99999`` (above the R^2 the 1 % run-to-run scatter allows): refused
    naming R^2 and the floor; the default floor accepts the same file (the shipped data follow the law)."""
    proc = murkit(
        "identify",
        "drag",
        f"surge={DATA / 'tow_surge.csv'}",
        "--min-r2",
        "0.99999",
        "--out",
        str(tmp_path / "a"),
    )
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "below the floor 0.99999" in proc.stderr, proc.stderr
    ok = murkit("identify", "drag", f"surge={DATA / 'tow_surge.csv'}", "--out", str(tmp_path / "b"))
    assert ok.returncode == 0, ok.stderr


def test_reversed_sign_refused_with_no_unit_mistake_claimed(tmp_path: Path) -> None:
    """Forces logged with the opposite sign (drag negative): no unit conversion makes the fit physical, so
    exit 2 with the diagnosis and the other causes (sign convention, bracket), no unit mistake claimed."""
    data = converted(DATA / "tow_surge.csv", tmp_path / "sign.csv", ("f_m1", "f_m2", "f_m3"), -1.0)
    out = tmp_path / "out"
    proc = murkit("identify", "drag", f"surge={data}", "--out", str(out))
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "oppose their speed" in proc.stderr and "sign convention" in proc.stderr, proc.stderr
    assert "Likely cause" not in proc.stderr and "sign.csv" in proc.stderr
    assert not out.exists()
