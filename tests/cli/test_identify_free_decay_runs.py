"""``murkit identify free-decay`` over several runs, through the installed command (issue 16, item 5).

Reference: the Student-t interval on the scatter of the runs' estimates, ``mean +- t_{0.975, k-1} s / sqrt(k)``
computed here with SciPy from the per-run estimates the command reports. The runs are made by murkit's own
generator (:func:`murkit.sysid.synthetic.decay_dataset`: the sphere-pair rig simulated by murkit, with tracker
noise), so this shows the statistics of the combination and the command's plumbing (files repeated or globbed,
every run fitted, the preset carrying the combined values), not that the rig model is right (the shipped-data
test and ``tests/sysid/test_sysid_decay_rig.py`` check the model; ``tests/sysid/test_sysid_decay_coverage.py``
the coverage of the interval).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from murkit.params.preset import load_preset
from murkit.sysid.synthetic import decay_dataset, write_table

NAMES = ("r_b_y", "r_b_z", "D_vabsv", "D_v")
DURATION_S = 20.0
"""Record length, s: over two small-angle periods of the rig, short enough to keep the fits quick."""
STAT_RTOL = 1e-9
"""The interval is arithmetic on the reported estimates: it agrees to round-off (JSON keeps 17 digits)."""


def installed(*args: str) -> subprocess.CompletedProcess[str]:
    """The ``murkit`` console script of this interpreter's environment (else ``python -m murkit.cli``)."""
    script = Path(sys.executable).with_name("murkit")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "murkit.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def _write_runs(folder: Path) -> list[Path]:
    """Two files of murkit-generated decays: two runs (10 and 25 deg releases) and one run (-40 deg)."""
    folder.mkdir()
    out = []
    for name, seed, releases in (("a.csv", 11, (10.0, 25.0)), ("b.csv", 12, (-40.0,))):
        path = folder / name
        write_table(path, decay_dataset(seed=seed, releases_deg=releases, duration=DURATION_S))
        out.append(path)
    return out


def test_a_glob_of_run_files_gives_the_student_t_interval_over_every_run(tmp_path: Path) -> None:
    """Three runs in two files, given as a quoted glob: every run is fitted, the reported parameters are the
    mean of the three estimates with ``t_{0.975, 2} s / sqrt(3)`` half-widths, the preset carries them, and the
    fitted run's one-run values are kept apart."""
    files = _write_runs(tmp_path / "runs")
    out = tmp_path / "fd"
    proc = installed("identify", "free-decay", str(tmp_path / "runs" / "*.csv"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "mean of 3 runs" in proc.stdout and "2 degrees of freedom" in proc.stdout
    doc = json.loads((out / "free_decay_fit.json").read_text())
    combined = doc["runs_combined"]
    assert combined["runs"] == [f"{files[0]}#1", f"{files[0]}#2", f"{files[1]}#1"]
    assert combined["dof"] == 2
    est = np.array([[combined["estimates"][r][n] for n in NAMES] for r in combined["runs"]])
    assert np.all(np.std(est, axis=0) > 0.0)  # independent noise: the runs scatter
    half = stats.t.ppf(0.975, 2) * est.std(axis=0, ddof=1) / np.sqrt(3)
    for k, name in enumerate(NAMES):
        p = doc["parameters"][name]
        assert p["value"] == pytest.approx(est[:, k].mean(), rel=STAT_RTOL)
        assert p["ci_low"] == pytest.approx(max(est[:, k].mean() - half[k], 0.0 if k >= 2 else -np.inf))
        assert p["ci_high"] == pytest.approx(est[:, k].mean() + half[k], rel=STAT_RTOL)
        # the fitted run (run 1) alone is the first estimate, with its own (narrower-claiming) interval
        assert doc["fit_run_parameters"][name]["value"] == pytest.approx(est[0, k], rel=STAT_RTOL)
    preset = load_preset(out / "preset.yaml")
    assert preset.params.r_b[1] == pytest.approx(doc["parameters"]["r_b_y"]["value"], rel=5e-6)
    np.testing.assert_allclose(preset.params.linear_damping[:3], doc["parameters"]["D_v"]["value"], rtol=5e-6)
    assert "Student-t" in preset.provenance["r_b"].source
    assert json.loads((out / "summary.json").read_text())["files"] == [str(f) for f in files]


def test_one_run_keeps_its_own_interval_and_a_glob_matching_nothing_is_refused(tmp_path: Path) -> None:
    """One run: the intervals are that fit's (no combination). A pattern matching no file: exit 2 naming it,
    nothing written."""
    files = _write_runs(tmp_path / "runs")
    out = tmp_path / "one"
    proc = installed("identify", "free-decay", str(files[1]), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "free_decay_fit.json").read_text())
    assert doc["intervals"].startswith("one run") and "runs_combined" not in doc
    missing = str(tmp_path / "none" / "*.csv")
    proc = installed("identify", "free-decay", missing, "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and missing in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()
