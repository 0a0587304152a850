"""Issue 15 item 12: ``murkit compare`` windowed by default (linear in the run's length), bounded, with progress.

The window is checked against the unconstrained DTW where the optimal path lies inside it (the band then
changes nothing: the same path and cost, by the definition of the constrained minimum), the low-memory path
search against the full one, and a long comparison's peak memory in a fresh interpreter.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import murkit.validation.similarity as similarity
from murkit.cli import compare as cli_compare
from murkit.cli import main
from murkit.results import write_csv
from murkit.validation.compare import DEFAULT_WINDOW_S, compare_runs
from murkit.validation.similarity import dtw, dtw_cells

LONG_SAMPLES = 40_000
"""The issue's case: 40,000 samples (200 s at 5 ms) took 59 s without a window."""

LONG_PEAK_LIMIT_MB = 512.0
"""Peak memory of the long comparison: at most LOWMEM_CELLS doubles of the band (256 MB; 40,000 x 801 cells
here) and the interpreter with SciPy and dtaidistance (~100 MB); the full matrix would be 12.8 GB."""

LONG_SCRIPT = """
import sys
from pathlib import Path
import numpy as np
from murkit.validation.compare import compare_runs
n = int(sys.argv[1])
t = np.arange(n) * 0.005
sim = {"t": t, "A.u": np.sin(0.3 * t) + 0.2 * np.sin(2.1 * t)}
meas = {"t": t, "A.u": np.sin(0.3 * (t - 0.4)) + 0.2 * np.sin(2.1 * (t - 0.4))}
c = compare_runs(sim, meas, ["A.u"], progress=True)
peak = [l for l in Path("/proc/self/status").read_text().splitlines() if l.startswith("VmHWM:")]
print("WINDOW", c.window, "MU", c.signal("A.u").dtw.mean_distance, "PEAK_KB", peak[0].split()[1])
"""


def _shifted(n: int, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth signal and the same signal ``shift`` samples late (no ties: seeded noise added)."""
    t = np.linspace(0.0, 12.0, n)
    x = np.sin(t) + 0.3 * np.sin(3.1 * t) + 1e-3 * np.random.default_rng(3).normal(size=n)
    y = np.concatenate([np.full(shift, x[0]), x[:-shift]])
    return x, y


def test_window_containing_the_optimal_path_changes_nothing() -> None:
    """Unconstrained optimal path within |i - j| <= d: DTW in the window d gives the same path and cost."""
    x, y = _shifted(600, 12)
    free = dtw(x, y)
    d = int(np.max(np.abs(free.path[:, 0] - free.path[:, 1])))
    assert 0 < d < 100
    banded = dtw(x, y, window=d)
    assert banded.distance == pytest.approx(free.distance, rel=1e-12)
    np.testing.assert_array_equal(banded.path, free.path)
    narrower = dtw(x, y, window=d - 1)  # the optimum leaves this band: the constrained cost is higher
    assert narrower.distance > free.distance


def test_low_memory_search_gives_the_same_windowed_result(monkeypatch: pytest.MonkeyPatch) -> None:
    """Above LOWMEM_CELLS in the band, Hirschberg's search; its optimal cost equals the full matrix's."""
    x, y = _shifted(3000, 40)
    full = dtw(x, y, window=60)
    monkeypatch.setattr(similarity, "LOWMEM_CELLS", 0)
    low = dtw(x, y, window=60)
    assert low.distance == pytest.approx(full.distance, rel=1e-9)
    assert low.mean_distance == pytest.approx(full.mean_distance, rel=1e-6)


def test_memory_is_bounded_by_the_low_memory_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the length, a band of more than LOWMEM_CELLS cells is searched with linear memory."""
    calls: list[bool] = []
    real = similarity._dtw.warping_path_fast

    def spy(a: np.ndarray, b: np.ndarray, **kwargs: object) -> object:
        calls.append(bool(kwargs.get("use_lowmem")))
        return real(a, b, **kwargs)

    monkeypatch.setattr(similarity._dtw, "warping_path_fast", spy)
    monkeypatch.setattr(similarity, "LOWMEM_CELLS", 1000)
    x, y = _shifted(200, 5)
    dtw(x, y, window=1)  # 200 x 3 cells: the full band
    dtw(x, y, window=10)  # 200 x 21 cells: over the switch
    assert calls == [False, True]


def test_work_is_linear_in_the_length_with_a_window() -> None:
    """Cells inside a fixed band grow like n (twice the rows, twice the cells); without a band like n^2."""
    assert dtw_cells(2 * LONG_SAMPLES, 2 * LONG_SAMPLES, 400) == 2 * dtw_cells(
        LONG_SAMPLES, LONG_SAMPLES, 400
    )
    assert dtw_cells(2 * LONG_SAMPLES, 2 * LONG_SAMPLES, None) == 4 * dtw_cells(
        LONG_SAMPLES, LONG_SAMPLES, None
    )


def test_default_window_applies_to_long_runs_only() -> None:
    """2 s at a 5 ms grid is 400 samples; a run shorter than the band is compared without one."""
    t = np.arange(4000) * 0.005
    run = {"t": t, "A.u": np.sin(t)}
    assert compare_runs(run, run, ["A.u"]).window == round(DEFAULT_WINDOW_S / 0.005)
    short = {"t": t[:300], "A.u": np.sin(t[:300])}
    assert compare_runs(short, short, ["A.u"]).window is None
    assert compare_runs(run, run, ["A.u"], window_s=None).window is None
    assert cli_compare.DEFAULT_WINDOW_S == DEFAULT_WINDOW_S


def test_cli_window_by_default_and_on_request(tmp_path: Path) -> None:
    t = np.arange(2000) * 0.01
    for name, lag in (("sim.csv", 0.0), ("meas.csv", 0.1)):
        write_csv(tmp_path / name, ["t", "A.u"], np.column_stack([t, np.sin(t - lag)]))
    sim, meas = tmp_path / "sim.csv", tmp_path / "meas.csv"
    assert main(["compare", str(sim), str(meas), "--out", str(tmp_path / "a")]) == 0
    doc = json.loads((tmp_path / "a" / "comparison.json").read_text(encoding="utf-8"))
    assert doc["dtw_window_samples"] == 200 and doc["dtw_window_s"] == pytest.approx(DEFAULT_WINDOW_S)
    assert main(["compare", str(sim), str(meas), "--no-window", "--out", str(tmp_path / "b")]) == 0
    doc = json.loads((tmp_path / "b" / "comparison.json").read_text(encoding="utf-8"))
    assert doc["dtw_window_samples"] is None


@pytest.mark.slow
def test_long_comparison_is_windowed_bounded_and_shows_progress() -> None:
    """40,000 samples, 0.4 s lag inside the 2 s band: mu is the noise-free lag's residue; memory bounded."""
    proc = subprocess.run(
        [sys.executable, "-c", LONG_SCRIPT, str(LONG_SAMPLES)],
        capture_output=True, text=True, timeout=600, env=os.environ.copy(), check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    match = re.search(r"WINDOW (\d+) MU (\S+) PEAK_KB (\d+)", proc.stdout)
    assert match is not None, proc.stdout
    assert int(match[1]) == 400
    # a pure delay inside the window is warped away: only the first 0.4 s (no counterpart) are left over
    assert float(match[2]) < 0.01
    assert int(match[3]) / 1024.0 < LONG_PEAK_LIMIT_MB
    assert "DTW" in proc.stderr and "1/1" in proc.stderr
