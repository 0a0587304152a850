"""A streamed run's trajectory rows reduced for display while they are written (issue 17, session 8).

Reference: :func:`murkit.results.decimate.read_decimated` of the finished ``trajectory.csv`` (the read-back
the figures used before, itself checked against a bucket-by-bucket reduction in
tests/report/test_report_scale.py): the reduction made by the writer thread must give the same table, value
for value (the files hold shortest round-trip decimals, so nothing is lost between the two), with the same
first empty row per column; and none at all where the run did not write the rows it announced.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.results import format_block, read_csv
from murkit.results.decimate import DecimatedTable, Decimation, is_pose_column, read_decimated
from murkit.sim import SimOptions, Simulation

DT = 0.01  # s, SimOptions' default step


def make(stream_to: Path | None = None, output_format: str = "csv") -> Simulation:
    """Two welded BlueROVs side by side, a row every second step; A commanded, B without PWM (empty cells)."""
    preset = load_preset("bluerov-tank")
    modules = tuple(Module(name=n, params=preset.params, thrusters=preset.thrusters) for n in ("A", "B"))
    X = np.array([state_vector((0, 0, 0)), state_vector((0, 0.5, 0))])
    weld = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], np.array([0, 0.25, 0]))
    options = SimOptions(codegen="never", output_every=2, output_format=output_format)
    sim = Simulation(
        Morphology(modules=modules, connections=(weld,)), X, options=options, stream_to=stream_to
    )
    sim.set_pwm("A", [1650, 1600, 1350, 1400, 1560, 1460])
    return sim


def _same(got: DecimatedTable | None, want: DecimatedTable) -> None:
    assert got is not None
    assert got.rows == want.rows
    assert got.nonfinite == want.nonfinite
    assert got.time_decreases_at == want.time_decreases_at
    assert list(got.columns) == list(want.columns)
    for name, values in want.columns.items():
        np.testing.assert_array_equal(got.columns[name], values, err_msg=name)


@pytest.mark.parametrize("max_rows", [40, 10_000])  # min/max buckets, and a table kept whole
@pytest.mark.parametrize("output_format", ["csv", "parquet"])
def test_the_writers_reduction_is_the_read_back_of_the_file(
    tmp_path: Path, max_rows: int, output_format: str
) -> None:
    """Two welded modules, one commanded and one without PWM (its thruster cells empty), a row every second
    step (make()): the table made while the rows were written equals the finished file's decimated read
    (CSV text or Parquet columns)."""
    if output_format == "parquet":
        pytest.importorskip("pyarrow")
    out = tmp_path / "run"
    sim = make(out, output_format)
    t_end = 150 * sim.options.dt
    assert sim.keep_display_rows(t_end, max_rows, is_pose_column)
    sim.run_until(t_end)
    sim.close()
    got = sim.display_rows()
    want = read_decimated(out / f"trajectory.{output_format}", max_rows, exact=is_pose_column)
    assert want.rows == 76  # the initial row and every second of 150 steps
    assert (want.rows > max_rows) == (max_rows == 40)
    assert "B.pwm1" in want.nonfinite  # empty cells reached the reduction as they reach the file
    _same(got, want)


def test_a_run_that_stops_elsewhere_gives_no_table(tmp_path: Path) -> None:
    """Fewer rows than announced (a run cut short): the buckets are not the file's, so nothing is given and
    the figures read the file back; more rows (stepped on past the announced end) likewise."""
    short = make(tmp_path / "short")
    short.keep_display_rows(200 * DT, 20, is_pose_column)
    short.run_until(100 * DT)
    short.close()
    assert short.display_rows() is None
    longer = make(tmp_path / "longer")
    longer.keep_display_rows(100 * DT, 20, is_pose_column)
    longer.run_until(100 * DT)
    longer.run_until(140 * DT)
    longer.close()
    assert longer.display_rows() is None


def test_asking_after_rows_were_written_is_refused(tmp_path: Path) -> None:
    """The reduction must see every row: asked for once rows went to the writer, it is refused."""
    sim = make(tmp_path / "run")
    sim.run_until(600 * DT)  # past one block of samples: rows handed to the writer
    with pytest.raises(ValueError, match="before the first row"):
        sim.keep_display_rows(700 * DT, 20, is_pose_column)
    sim.close()


def test_a_run_in_memory_asks_for_nothing() -> None:
    sim = make()
    assert sim.keep_display_rows(1.0, 20, is_pose_column) is False
    assert sim.display_rows() is None


def test_infinite_values_are_taken_as_the_files_store_them(tmp_path: Path) -> None:
    """+-inf is written as an empty cell (format_block) and read back as NaN: the reduction of the rows as
    made, with ``nonfinite_as_nan``, equals the read of the file they were written to."""
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(500, 4))
    rows[:, 0] = np.arange(500) * 0.5
    rows[rng.random((500, 4)) < 0.05] = np.inf
    rows[rng.random((500, 4)) < 0.05] = -np.inf
    rows[:, 0] = np.arange(500) * 0.5
    header = ["t", "A.x", "A.u", "A.v"]
    path = tmp_path / "table.csv"
    path.write_bytes((",".join(header) + "\n").encode() + format_block(rows))
    assert np.isnan(read_csv(path)["A.u"]).any()
    reduction = Decimation(header, 500, 30, is_pose_column)
    for start in range(0, 500, 77):
        reduction.add(rows[start : start + 77], nonfinite_as_nan=True)
    _same(reduction.table(), read_decimated(path, 30, exact=is_pose_column))


def test_a_failing_reduction_costs_the_figures_their_shortcut_never_the_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The reduction is an extra: if it raises (MemoryError on a wide table), the three files are still
    written whole and alike (spec 00: the same rows in each), and no table is given (the figures read back)."""
    from murkit.results import decimate

    def fail(self: Decimation, block: np.ndarray, *, nonfinite_as_nan: bool = False) -> None:
        raise MemoryError("no room for the reduction")

    monkeypatch.setattr(decimate.Decimation, "add", fail)
    out = tmp_path / "run"
    sim = make(out)
    t_end = 1500 * sim.options.dt
    sim.keep_display_rows(t_end, 40, is_pose_column)
    sim.run_until(t_end)
    sim.close()
    assert sim.display_rows() is None
    rows = [
        read_csv(out / name)["t"].size
        for name in ("trajectory.csv", "residuals.csv", "constraint_forces.csv")
    ]
    assert rows == [751, 751, 751]  # the initial row and every second of 1500 steps


def test_infinite_values_reach_the_reduction_as_the_file_has_them(tmp_path: Path) -> None:
    """Through the writer thread (StreamWriter, as a run uses it): rows with +-inf folded in as written equal
    the decimated read of the file, where those cells are empty (NaN)."""
    from murkit.sim.recorder import StreamWriter

    rng = np.random.default_rng(5)
    headers = [["t", "A.x", "A.u"], ["t", "r"], ["t", "f"]]
    writer = StreamWriter(tmp_path / "run", headers)
    writer.keep_display_rows(3000, 50, is_pose_column)
    for start in range(0, 3000, 600):
        block = rng.normal(size=(600, 3))
        block[:, 0] = (start + np.arange(600)) * 0.01
        block[rng.random(600) < 0.05, 2] = np.inf
        block[rng.random(600) < 0.05, 1] = -np.inf
        writer.append([block, block[:, :2].copy(), block[:, :2].copy()])
    writer.close()
    got = writer.display_rows()
    want = read_decimated(tmp_path / "run" / "trajectory.csv", 50, exact=is_pose_column)
    assert "A.u" in want.nonfinite and np.isnan(read_csv(tmp_path / "run" / "trajectory.csv")["A.u"]).any()
    _same(got, want)
