"""Streaming results to disk (issue 7, memory): the files hold complete rows at any time and the same numbers
as the in-memory trajectory written by write_csv (the reference writer of spec 00's result files)."""

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.errors import ScenarioError
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.results import read_csv
from murkit.sim import SimOptions, Simulation
from murkit.sim import recorder as recorder_module
from murkit.sim.rows import RESULT_FILES

#: write_csv keeps 10 significant digits: relative agreement of a re-read value.
CSV_RTOL = 1e-9


def pair():
    p = load_preset("bluerov-tank")
    mods = tuple(Module(name=n, params=p.params, thrusters=p.thrusters) for n in ("A", "B"))
    X = np.array([state_vector((0, 0, 0)), state_vector((0, 0.5, 0))])
    conn = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], np.array([0, 0.25, 0]))
    return Morphology(modules=mods, connections=(conn,)), X


def make(stream_to=None):
    mor, X = pair()
    sim = Simulation(mor, X, options=SimOptions(codegen="never", output_every=2), stream_to=stream_to)
    sim.set_pwm("A", [1650, 1600, 1350, 1400, 1560, 1460])  # B has no command: its PWM/thrust cells are empty
    return sim


def lines_complete(path, n_cols):
    text = path.read_text()
    assert text.endswith("\n")
    lines = text.splitlines()
    assert all(line.count(",") == n_cols - 1 for line in lines)
    return len(lines) - 1


def test_streamed_files_hold_complete_rows_equal_to_the_in_memory_run(tmp_path, monkeypatch):
    """While running (rows written every few samples) every line of the three files is complete; at the end
    the files equal the in-memory trajectory written by Trajectory.write (write_csv), empty cells included;
    the streamed Trajectory keeps only its last row and writes nothing over its own files."""
    real = recorder_module.StreamWriter.__init__

    def eager(self, folder, headers, flush_every=1.0, **options):
        real(self, folder, headers, flush_every=0.0, **options)  # write on every block

    monkeypatch.setattr(recorder_module.StreamWriter, "__init__", eager)
    monkeypatch.setattr("murkit.sim.simulation.SAMPLE_BLOCK", 7)  # many small blocks
    out = tmp_path / "run"
    streamed = make(out)
    ref = make()
    ncols = len(ref.trajectory().columns())
    for _ in range(5):
        streamed.step(37)
        ref.step(37)
        rows = lines_complete(out / "trajectory.csv", ncols)
        assert 0 < rows <= ref.trajectory().rows
        assert lines_complete(out / "residuals.csv", 5) == rows
    tr = streamed.trajectory()
    streamed.close()
    mem = ref.trajectory()
    assert tr.streamed_to == out and tr.rows == mem.rows == mem.data.shape[0] and tr.data.shape[0] == 1
    assert np.allclose(tr.data, mem.data[-1:], equal_nan=True)
    before = {name: (out / name).read_text() for name in RESULT_FILES}
    tr.write(out)  # its own folder: untouched
    assert before == {name: (out / name).read_text() for name in RESULT_FILES}
    (tmp_path / "mem").mkdir()
    mem.write(tmp_path / "mem")
    for name in RESULT_FILES:
        assert (out / name).read_text() == (tmp_path / "mem" / name).read_text(), name
    got = read_csv(out / "trajectory.csv")
    # row 0 is recorded at construction, before A got its command
    assert np.isnan(got["B.pwm1"]).all() and np.isfinite(got["A.thrust1"][1:]).all()
    assert np.allclose(got["A.x"], mem.column("A.x"), rtol=CSV_RTOL, atol=1e-12)
    copy = tmp_path / "copy"
    copy.mkdir()
    tr.write(copy)  # another folder: copied
    assert (copy / "trajectory.csv").read_text() == before["trajectory.csv"]


def test_streaming_refuses_to_overwrite_existing_results(tmp_path):
    """A folder that already holds a trajectory.csv is not streamed over (results are never clobbered)."""
    (tmp_path / "trajectory.csv").write_text("t\n0\n")
    with pytest.raises(ScenarioError, match="refusing"):
        make(tmp_path)
    assert (tmp_path / "trajectory.csv").read_text() == "t\n0\n"


def test_csv_formatter_is_imported_while_the_model_is_built_not_while_stepping(tmp_path):
    """summary.json's real_time_factor times the stepping (spec 00): the CSV formatter's import (~0.2 s, polars)
    is start-up, as pyarrow's is for Parquet. In a fresh interpreter polars is absent after the model's build
    without a result folder and present once a simulation streaming CSV is constructed, before any step."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from tests.sim.test_streaming import make\n"
        "make()\n"
        "assert 'polars' not in sys.modules, 'imported without a CSV to write'\n"
        f"sim = make({str(tmp_path / 'run')!r})\n"
        "assert sim.steps == 0 and 'polars' in sys.modules, 'not imported before the first step'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
