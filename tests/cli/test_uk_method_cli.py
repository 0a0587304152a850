"""``murkit simulate`` with ``simulation.uk_method: composite`` and the default (issue 17, item 2; decision 013).

Reference: the run of the same file with ``uk_method: udwadia-kalaba`` (the Udwadia–Kalaba projection). The composite rigid body has the
same accelerations (Gauss' principle on the welds' rigid motions), so over 0.3 s the written trajectories agree
to the files' 10 significant digits; a combination it cannot serve is a clear refusal (exit 2, the key named,
no traceback).
"""

from __future__ import annotations

import json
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


#: What ``summary.json`` says ran for each file (``constraint_method``, decision 013).
METHODS = {"ref": "udwadia-kalaba", "composite": "composite", "default": "composite"}


def test_composite_run_writes_the_reference_trajectory(tmp_path: Path) -> None:
    """The composite body by name and the default (the composite body since decision 013's amendment) write
    the trajectory of the Udwadia–Kalaba reference asked for by name, and summary.json says which ran."""
    extras = {"ref": ", uk_method: udwadia-kalaba", "composite": ", uk_method: composite", "default": ""}
    for name, extra in extras.items():
        run = murkit(
            "simulate", str(_write(tmp_path, name, extra)), "--out", str(tmp_path / name), "--no-figures"
        )
        assert run.returncode == 0, run.stderr
        summary = json.loads((tmp_path / name / "summary.json").read_text(encoding="utf-8"))
        assert summary["constraint_method"] == METHODS[name]
    a = read_csv(tmp_path / "ref" / "trajectory.csv")
    for name in ("composite", "default"):
        b = read_csv(tmp_path / name / "trajectory.csv")
        assert list(a) == list(b) and all(a[c].shape == (61,) for c in a)
        assert max(float(np.nanmax(np.abs(a[c] - b[c]), initial=0.0)) for c in a) < CSV_ATOL
        assert b["A.u"][-1] > 0.05  # the pair moved under the 10 N surge forces


def test_composite_with_the_ned_form_is_refused_naming_the_key(tmp_path: Path) -> None:
    path = _write(tmp_path, "ned", ", uk_method: composite, constraint_form: ned")
    run = murkit("simulate", str(path), "--out", str(tmp_path / "out"), "--no-figures")
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert "simulation.uk_method" in run.stderr and "constraint_form: ned" in run.stderr
