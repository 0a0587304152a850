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

import numpy as np
from PIL import Image

from murkit.report.figures import write_figures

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
