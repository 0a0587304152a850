"""Parquet row files (``simulation.output_format: parquet``, decision 020), read by every murkit reader.

The reference is the CSV output of the same run: its cells are the shortest decimals that read back as the
same doubles (tests/results/test_csv_text.py), so the Parquet tables (binary float64, no text) must hold
exactly the same numbers, NaN where the CSV cell is empty, and the readers (``read_csv``,
``load_result`` of the report) must give the same columns from either folder.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.report.result_data import load_result
from murkit.results import read_csv
from murkit.results.parquet import check_output_format, table_file
from murkit.scenario.morphology import load_scenario
from murkit.sim import SimOptions, Simulation
from murkit.sim.rows import RESULT_FILES

pytest.importorskip("pyarrow")

SCENARIO = """\
murkit: 1
name: pq
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {pwm: [1650, 1600, 1350, 1400, 1560, 1460]}
  B: {wrench: [10, 0, 0, 0, 0, 0]}
simulation: {duration: 6.0, dt: 0.005, codegen: never, output_format: FORMAT}
"""


def _run(tmp_path: Path, fmt: str) -> Path:
    path = tmp_path / f"{fmt}.yaml"
    path.write_text(SCENARIO.replace("FORMAT", fmt))
    sc = load_scenario(path)
    assert sc.options.output_format == fmt
    out = tmp_path / fmt
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, inputs=sc.inputs, options=sc.options, stream_to=out)
    sim.run_until(sc.duration)
    sim.trajectory("pq")
    sim.close()
    return out


def test_parquet_tables_hold_the_numbers_of_the_csv_tables(tmp_path: Path) -> None:
    """Every cell of the three tables equals the CSV run's, bit for bit (4096-row blocks and a partial one)."""
    csv, pq = _run(tmp_path, "csv"), _run(tmp_path, "parquet")
    for name in RESULT_FILES:
        assert not (pq / name).exists() and (pq / name).with_suffix(".parquet").is_file()
        assert table_file(pq / name) == (pq / name).with_suffix(".parquet")
        a, b = read_csv(csv / name), read_csv(pq / name)  # the CSV name finds the Parquet sibling
        assert list(a) == list(b)
        assert a["t"].size == 1201
        for column in a:
            np.testing.assert_array_equal(b[column], a[column], err_msg=f"{name}:{column}")
    assert np.isnan(read_csv(pq / "trajectory.csv")["B.pwm1"]).all()  # B has no PWM: empty, as in the CSV


def test_the_report_reads_a_parquet_folder_as_a_csv_folder(tmp_path: Path) -> None:
    csv, pq = _run(tmp_path, "csv"), _run(tmp_path, "parquet")
    for folder in (csv, pq):
        (folder / "summary.json").write_text(json.dumps({"kind": "simulate", "status": "completed"}))
    a, b = load_result(csv, max_rows=200), load_result(pq, max_rows=200)
    assert a.trajectory_rows == b.trajectory_rows == 1201 and a.t.size <= 200
    np.testing.assert_array_equal(a.t, b.t)
    for ma, mb in zip(a.modules, b.modules, strict=True):
        np.testing.assert_array_equal(ma.p_nb_n, mb.p_nb_n)
        np.testing.assert_array_equal(ma.thrust, mb.thrust)


def test_an_unknown_format_and_parquet_without_pyarrow_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(SCENARIO.replace("FORMAT", "hdf5"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert "output_format" in str(err.value) or err.value.key == "simulation.output_format"
    with pytest.raises(ScenarioError) as err:
        SimOptions(output_format="feather")
    assert err.value.key == "simulation.output_format"
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now raises ImportError
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ScenarioError, match=r"murkit\[parquet\]") as err:
        check_output_format("parquet")
    assert err.value.key == "simulation.output_format"
    path.write_text(SCENARIO.replace("FORMAT", "parquet"))
    with pytest.raises(ScenarioError, match=r"murkit\[parquet\]") as err:
        load_scenario(path)  # the file that asked for Parquet is named, as for every other scenario error
    assert err.value.file == str(path) and err.value.key == "simulation.output_format"
