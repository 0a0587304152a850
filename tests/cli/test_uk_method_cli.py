"""``murkit simulate`` with ``simulation.uk_method: composite`` (issue 17, build item 2; decision 013).

Reference: the default run of the same file (the Udwadia–Kalaba projection). The composite rigid body has the
same accelerations (Gauss' principle on the welds' rigid motions), so over 0.3 s the written trajectories agree
to the files' 10 significant digits; a combination it cannot serve is a clear refusal (exit 2, the key named,
no traceback).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from cli_helpers import murkit

from murkit.results import read_csv

PAIR = """murkit: 1
name: tank-pair
modules:
  A: {{preset: bluerov-tank, position: [0, 0, 0.5]}}
  B: {{preset: bluerov-tank, position: [0, 0.338, 0.5]}}
connections:
  - {{between: [A, B], ports: [starboard, port]}}
inputs:
  A: {{wrench: [10, 0, 2, 0, 0, 1]}}
  B: {{wrench: [10, 1, 0, 0.3, 0, 0]}}
simulation: {{duration: 0.3, dt: 0.005, codegen: never{extra}}}
"""

#: %.10g cells of values of order 0.01-1 (m, m/s, rad): 10 significant digits and the 1e-9 agreement of the
#: engines (tests/sim/test_composite.py).
CSV_ATOL = 1e-8


def _write(tmp_path: Path, name: str, extra: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(PAIR.format(extra=extra), encoding="utf-8")
    return path


def test_composite_run_writes_the_reference_trajectory(tmp_path: Path) -> None:
    for name, extra in (("ref", ""), ("composite", ", uk_method: composite")):
        run = murkit(
            "simulate", str(_write(tmp_path, name, extra)), "--out", str(tmp_path / name), "--no-figures"
        )
        assert run.returncode == 0, run.stderr
    a = read_csv(tmp_path / "ref" / "trajectory.csv")
    b = read_csv(tmp_path / "composite" / "trajectory.csv")
    assert list(a) == list(b) and all(a[c].shape == (61,) for c in a)
    assert max(float(np.nanmax(np.abs(a[c] - b[c]), initial=0.0)) for c in a) < CSV_ATOL
    assert b["A.u"][-1] > 0.05  # the pair moved under the 10 N surge forces


def test_composite_with_the_ned_form_is_refused_naming_the_key(tmp_path: Path) -> None:
    path = _write(tmp_path, "ned", ", uk_method: composite, constraint_form: ned")
    run = murkit("simulate", str(path), "--out", str(tmp_path / "out"), "--no-figures")
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert "simulation.uk_method" in run.stderr and "constraint_form: ned" in run.stderr
