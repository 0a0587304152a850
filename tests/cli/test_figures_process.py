"""``murkit simulate`` draws its figures in a second process (issue 17, session 6; decision 020).

Structural, not timed: a fresh interpreter runs ``murkit.cli.main`` on a short run of two welded modules and
then lists what it imported. The figures must be there, under the names of spec 00, the summary must say
``"figures": "written"``, and the command's own process must not have imported matplotlib (the child did,
while the run went on). Reference for the pictures: ``write_figures`` of the same folder in this process,
pixel for pixel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from murkit.report.figures import FIGURE_MAX_ROWS, write_figures
from murkit.results.decimate import is_pose_column, read_decimated

SCENARIO = """\
murkit: 1
name: tank-pair
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {wrench: [10, 0, 0, 0, 0, 1]}
  B: {wrench: [10, 0, 0, 0, 0, 0]}
simulation: {duration: 1.0, dt: 0.005, codegen: never}
"""

PROBE = """
import json, sys
import murkit.cli
code = murkit.cli.main({argv!r})
print(json.dumps({{"code": code, "modules": sorted(sys.modules)}}), file=sys.stderr)
"""

TIMEOUT_S = 300.0  # generous: the machine may be busy; nothing here is timed

FIGURES = ["attitude.png", "north_east.png", "positions.png", "velocities.png"]


def test_simulate_draws_the_figures_in_a_second_process(tmp_path: Path) -> None:
    scenario = tmp_path / "pair.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "out"
    argv = ["simulate", str(scenario), "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-c", PROBE.format(argv=argv)], capture_output=True, text=True, timeout=TIMEOUT_S,
        env={**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache")},
    )  # fmt: skip
    report = json.loads(proc.stderr.strip().splitlines()[-1])
    assert report["code"] == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not [m for m in report["modules"] if m == "matplotlib" or m.startswith("matplotlib.")]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["figures"] == "written"
    assert sorted(p.name for p in (out / "figures").iterdir()) == FIGURES
    here = tmp_path / "here"
    shutil.copytree(out, here, ignore=shutil.ignore_patterns("figures", ".murkit-run.lock"))
    for path in write_figures(here):
        drawn = np.asarray(Image.open(out / "figures" / path.name).convert("RGBA"))
        np.testing.assert_array_equal(drawn, np.asarray(Image.open(path).convert("RGBA")), err_msg=path.name)


def test_simulate_hands_the_figures_the_rows_it_wrote(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The figures get the trajectory reduced while it was written (no read-back of trajectory.csv): for a run
    of 2401 rows, over the figures' 2000, the table handed to draw_figures equals the decimated read of the
    finished file (murkit.results.decimate.read_decimated, the reader the figures used before), and the PNGs
    equal write_figures' of the folder."""
    import murkit.cli
    import murkit.report.figure_worker as figure_worker

    handed: list[Any] = []
    draw = figure_worker.draw_figures

    def recording(folder: Any, worker: Any, trajectory: Any = None) -> list[Path]:
        handed.append(trajectory)
        return draw(folder, worker, trajectory)

    monkeypatch.setattr(figure_worker, "draw_figures", recording)
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))
    scenario = tmp_path / "pair.yaml"
    scenario.write_text(SCENARIO.replace("duration: 1.0", "duration: 12.0"))
    out = tmp_path / "out"
    assert murkit.cli.main(["simulate", str(scenario), "--out", str(out)]) == 0
    want = read_decimated(out / "trajectory.csv", FIGURE_MAX_ROWS, exact=is_pose_column)
    (got,) = handed
    assert got is not None and got.rows == want.rows == 2401
    assert got.nonfinite == want.nonfinite and list(got.columns) == list(want.columns)
    for name, values in want.columns.items():
        np.testing.assert_array_equal(got.columns[name], values, err_msg=name)
    here = (
        tmp_path / "here"
    )  # and the figures drawn from it are those of the folder read back, pixel for pixel
    shutil.copytree(out, here, ignore=shutil.ignore_patterns("figures", ".murkit-run.lock"))
    for path in write_figures(here):
        drawn = np.asarray(Image.open(out / "figures" / path.name).convert("RGBA"))
        np.testing.assert_array_equal(drawn, np.asarray(Image.open(path).convert("RGBA")), err_msg=path.name)
