"""``murkit compare`` reads Parquet runs (issue 17 build item 1: the columnar format "read by every murkit reader").

The reference is the CSV output of the same run: its cells are the shortest decimals that read back as the same
doubles (tests/results/test_csv_text.py), and pyarrow writes binary float64, so the two files of one run must
read as the same columns bit for bit, and ``murkit compare`` must score a Parquet run exactly as the CSV run.
Refusals keep the reader's rules (named file and column), with Parquet rows counted from 1.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.results import write_csv
from murkit.validation.readers import read_run_csv

pytest.importorskip("pyarrow")

MURKIT = str(Path(sys.executable).parent / "murkit")

SCENARIO = """\
murkit: 1
name: pq
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
inputs:
  A: {pwm: [1650, 1600, 1350, 1400, 1560, 1460]}
simulation: {duration: 4.0, dt: 0.005, output_every: 4, codegen: never, output_format: FORMAT}
"""


def _murkit(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MURKIT, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300)


def _simulate(tmp_path: Path, fmt: str) -> Path:
    (tmp_path / f"{fmt}.yaml").write_text(SCENARIO.replace("FORMAT", fmt))
    res = _murkit("simulate", f"{fmt}.yaml", "--out", fmt, "--no-figures", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    return tmp_path / fmt


def _parquet(path: Path, header: list[str], data: np.ndarray) -> None:
    import pyarrow
    import pyarrow.parquet

    table = pyarrow.table({h: data[:, k] for k, h in enumerate(header)})
    pyarrow.parquet.write_table(table, str(path))


def test_compare_scores_a_parquet_run_as_its_csv_run(tmp_path: Path) -> None:
    """The installed CLI, both formats of one run: same columns bit for bit, same comparison.json scores."""
    csv_run, pq_run = _simulate(tmp_path, "csv"), _simulate(tmp_path, "parquet")
    assert (pq_run / "trajectory.parquet").is_file() and not (pq_run / "trajectory.csv").exists()
    a, b = read_run_csv(csv_run / "trajectory.csv"), read_run_csv(pq_run / "trajectory.parquet")
    assert list(a) == list(b) and len(a["t"]) == 201
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # a tracker log: the CSV run's x, y, yaw with a 0.1 s lag, so the scores are not trivially perfect
    t = a["t"] + 0.1
    write_csv(tmp_path / "measured.csv", ["t", "A.x", "A.y", "A.yaw"], np.column_stack([t, a["A.x"], a["A.y"],
              a["A.yaw"]]))  # fmt: skip
    scores = {}
    for tag, sim in (
        ("csv", csv_run / "trajectory.csv"),
        ("pq", pq_run / "trajectory.csv"),
    ):  # .csv -> sibling
        res = _murkit("compare", sim, "measured.csv", "--signals", "A.x", "A.yaw", "--out", f"cmp-{tag}",
                      cwd=tmp_path)  # fmt: skip
        assert res.returncode == 0, res.stderr
        scores[tag] = json.loads((tmp_path / f"cmp-{tag}" / "comparison.json").read_text())["signals"]
    assert scores["csv"] == scores["pq"]
    assert scores["pq"]["A.x"]["pearson_r"] > 0.9


def test_parquet_refusals_name_file_and_column(tmp_path: Path) -> None:
    """A missing column, a NaN (row counted from 1), too few rows and a cut file are DataErrors, not tracebacks."""
    t = np.arange(5) * 0.1
    ok = tmp_path / "ok.parquet"
    _parquet(ok, ["t", "A.x"], np.column_stack([t, t]))
    with pytest.raises(DataError) as err:
        read_run_csv(ok, required=("A.y",))
    assert err.value.key == "A.y" and "ok.parquet" in str(err.value)
    nan = tmp_path / "nan.parquet"
    x = t.copy()
    x[3] = np.nan
    _parquet(nan, ["t", "A.x"], np.column_stack([t, x]))
    with pytest.raises(DataError, match="row 4: the value is missing") as err:
        read_run_csv(nan)
    assert err.value.key == "A.x"
    assert np.isnan(read_run_csv(nan, allow_nan=("A.x",))["A.x"][3])  # a dropout where it is allowed
    with pytest.raises(DataError, match="too few samples: 5"):
        read_run_csv(ok, min_points=6)
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(ok.read_bytes()[:-20])  # the footer gone, as after a kill -9 mid-run
    with pytest.raises(DataError, match="not a readable Parquet file") as err:
        read_run_csv(cut)
    assert "cut.parquet" in str(err.value)


WRENCH_PAIR = """\
murkit: 1
name: wrench-pair
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {wrench: [10, 0, 0, 0, 0, 1]}
  B: {wrench: [10, 0, 0, 0, 0, 0]}
simulation: {duration: 2.0, dt: 0.005, codegen: never, output_format: FORMAT}
"""


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_compare_reads_runs_whose_thruster_columns_are_empty(tmp_path: Path, fmt: str) -> None:
    """Spec 00: a module's pwm/thrust columns are filled where a PWM command is present; the issue's own
    scenario (two welded BlueROVs under body wrenches) leaves all 24 empty. Compared with itself through the
    installed CLI, every signal matches exactly (MSE 0, R 1: the same numbers on the same grid); naming an
    empty column is refused with the file and the signal named, not a traceback."""
    (tmp_path / "s.yaml").write_text(WRENCH_PAIR.replace("FORMAT", fmt))
    res = _murkit("simulate", "s.yaml", "--out", "run", "--no-figures", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    columns = read_run_csv(tmp_path / "run" / "trajectory.csv")
    assert np.isnan(columns["A.pwm1"]).all() and np.isnan(columns["B.thrust6"]).all()
    res = _murkit("compare", "run/trajectory.csv", "run/trajectory.csv", "--signals", "A.u", "B.yaw",
                  "--out", "cmp", cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr
    signals = json.loads((tmp_path / "cmp" / "comparison.json").read_text())["signals"]
    assert signals["A.u"]["mse"] == 0.0 and signals["B.yaw"]["mse"] == 0.0
    res = _murkit("compare", "run/trajectory.csv", "run/trajectory.csv", "--signals", "A.pwm1",
                  "--out", "cmp2", cwd=tmp_path)  # fmt: skip
    assert res.returncode == 2 and "A.pwm1" in res.stderr and "Traceback" not in res.stderr, res.stderr
