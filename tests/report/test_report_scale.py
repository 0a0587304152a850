"""Issue 15 item 12, issue 17 item 1: the report of a long run in bounded memory, with every peak kept.

The long folders come from ``long_result``: closed-form circles with one single-row spike of ``w`` per module,
so the expected extremes are known without the code under test (the spike's value, and NumPy's min/max over
the fully read table as an independent reference).
"""

from __future__ import annotations

import base64
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from long_result import SPIKE, spike_row, write_long_result

from murkit.errors import DataError
from murkit.report.result_data import load_result
from murkit.results import read_csv
from murkit.results.decimate import POSE_FIELDS, pick_rows, read_decimated

MAX_ROWS = 2000

PEAK_SCRIPT = """
import sys
from pathlib import Path
from murkit.cli import main
rc = main(sys.argv[1:])
peak = [l for l in Path("/proc/self/status").read_text().splitlines() if l.startswith("VmHWM:")]
print("PEAK_KB", peak[0].split()[1], file=sys.stderr)
sys.exit(rc)
"""
"""``murkit report`` in a fresh interpreter that prints its own peak resident set (``VmHWM``: the high-water
mark of this process image, not inherited from the test process as ``ru_maxrss`` would be)."""

SMALL_ROWS, LARGE_ROWS, MODULES = 10_000, 200_000, 4
"""The large table is 200,000 rows of 65 columns (76 MB of CSV, 104 MB as doubles); before streaming, the
report's reader needed about 5.6 kB per row of it (1.1 GB more than the small table)."""

GROWTH_LIMIT_MB = 40.0
"""Largest peak growth allowed from the small to the large table: under half of what merely holding the
large table's doubles would take, so only a reader bounded in the rows passes."""

PEAK_LIMIT_MB = 500.0
"""Largest peak of the report of the large table (the interpreter with matplotlib and plotly is ~150 MB)."""


def _is_pose(name: str) -> bool:
    return "." in name and name.rsplit(".", 1)[1] in POSE_FIELDS


def test_decimated_read_keeps_every_peak_and_the_real_poses(tmp_path: Path) -> None:
    """Min/max buckets: each column's extremes over the file survive; poses and t are the file's own rows."""
    n = 30_001
    folder = write_long_result(tmp_path / "run", n, 2)
    full = read_csv(folder / "trajectory.csv")
    table = read_decimated(folder / "trajectory.csv", MAX_ROWS, exact=_is_pose, block_rows=997)
    assert table.rows == n and table.nonfinite == {} and table.time_decreases_at is None
    picks = pick_rows(n, MAX_ROWS)
    assert picks.size == MAX_ROWS and picks[0] == 0 and picks[-1] == n - 1
    for name, values in table.columns.items():
        assert values.size == MAX_ROWS
        if name == "t" or _is_pose(name):
            np.testing.assert_array_equal(values, full[name][picks], err_msg=name)
        else:
            assert values.max() == full[name].max() and values.min() == full[name].min(), name
    for k in range(2):
        assert spike_row(k, n) not in picks  # an even sampling would miss it
        assert table.columns[f"M{k}.w"].max() == SPIKE
        assert full[f"M{k}.w"][spike_row(k, n)] == SPIKE
        # the spike is drawn inside its bucket: within two output steps of its true time
        t_peak = table.columns["t"][np.argmax(table.columns[f"M{k}.w"])]
        step = full["t"][-1] / (MAX_ROWS - 1)
        assert abs(t_peak - full["t"][spike_row(k, n)]) <= 2 * step + 1e-9


def test_decimated_load_checks_rows_it_leaves_out(tmp_path: Path) -> None:
    """An empty cell or a backward time step in a row the reduction drops is still refused, naming the key."""
    n = 20_000
    folder = write_long_result(tmp_path / "run", n, 1)
    path = folder / "trajectory.csv"
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    dropped = 1 + int(np.setdiff1d(np.arange(n), pick_rows(n, MAX_ROWS))[500])  # +1: the header line
    cells = lines[dropped].split(",")
    qw = cells[4]
    cells[4] = ""  # M0.qw (column 0 is t)
    lines[dropped] = ",".join(cells)
    path.write_text("".join(lines), encoding="utf-8")
    with pytest.raises(DataError) as err:
        load_result(folder, max_rows=MAX_ROWS)
    assert err.value.key == "M0.qw"
    cells[4] = qw
    cells[0] = "0"  # t jumps back to 0 in the middle of the run
    lines[dropped] = ",".join(cells)
    path.write_text("".join(lines), encoding="utf-8")
    with pytest.raises(DataError) as err:
        load_result(folder, max_rows=MAX_ROWS)
    assert err.value.key == "t" and "decreases" in err.value.message


def _report_peak_mb(folder: Path) -> float:
    proc = subprocess.run(
        [sys.executable, "-c", PEAK_SCRIPT, "report", str(folder)],
        capture_output=True, text=True, timeout=900, env=os.environ.copy(), check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    match = re.search(r"PEAK_KB (\d+)", proc.stderr)
    assert match is not None, proc.stderr
    return int(match[1]) / 1024.0


def _plotly_array(value: Any) -> np.ndarray:
    if isinstance(value, dict):
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
    return np.asarray(value, dtype=float)


@pytest.mark.slow
def test_report_memory_does_not_grow_with_rows(tmp_path: Path) -> None:
    """20x the rows: the report's peak memory stays put, and the one-row spikes are on the page."""
    small = write_long_result(tmp_path / "small", SMALL_ROWS, MODULES)
    large = write_long_result(tmp_path / "large", LARGE_ROWS, MODULES)
    peak_small = _report_peak_mb(small)
    peak_large = _report_peak_mb(large)
    assert peak_large - peak_small < GROWTH_LIMIT_MB, (peak_small, peak_large)
    assert peak_large < PEAK_LIMIT_MB
    assert sorted(p.name for p in (large / "figures").iterdir()) == [
        "attitude.png", "north_east.png", "positions.png", "velocities.png",
    ]  # fmt: skip
    text = (large / "report.html").read_text(encoding="utf-8")
    block = re.search(r'<script type="application/json" id="murkit-data">(.*?)</script>', text, re.S)
    assert block is not None
    figure = next(f for f in json.loads(block[1])["figures"] if f["id"] == "fig-velocity")["figure"]
    w_traces = figure["data"][2::6]  # per module the six panels u, v, w, p, q, r in turn: w is the third
    assert len(w_traces) == MODULES
    for trace in w_traces:
        assert _plotly_array(trace["y"]).max() == SPIKE
    assert f"of {LARGE_ROWS} samples shown" in text


def test_in_memory_reduction_matches_the_streamed_one(tmp_path: Path) -> None:
    """decimate_columns (overlay figures) and read_decimated (files) are one reduction: same rows."""
    from murkit.results.decimate import decimate_columns

    n = 12_345
    folder = write_long_result(tmp_path / "run", n, 1)
    full = read_csv(folder / "trajectory.csv")
    streamed = read_decimated(folder / "trajectory.csv", MAX_ROWS, exact=_is_pose, block_rows=1000)
    in_memory = decimate_columns(full, MAX_ROWS, exact=[c for c in full if c == "t" or _is_pose(c)])
    for name, values in streamed.columns.items():
        np.testing.assert_array_equal(in_memory[name], values, err_msg=name)
    assert in_memory["M0.w"].max() == SPIKE


def _reference_reduction(data: np.ndarray, max_rows: int, exact: np.ndarray) -> np.ndarray:
    """The min/max reduction written out bucket by bucket (the definition in murkit.results.decimate's
    docstring), sharing no code with the vectorised one: real rows at the picks in the exact columns; in
    the others each bucket's finite minimum and maximum, the earlier one first, NaN where none is finite."""
    n = data.shape[0]
    picks = pick_rows(n, max_rows)
    ends = [*picks[2::2].tolist(), n]
    out = data[picks].copy()
    for j, end in enumerate(ends):
        bucket = data[picks[2 * j] : end]
        for c in np.flatnonzero(~exact):
            values = bucket[:, c]
            finite = np.flatnonzero(np.isfinite(values))
            if finite.size == 0:
                out[2 * j : 2 * j + 2, c] = np.nan
                continue
            lo = finite[np.argmin(values[finite])]  # first occurrence of the minimum
            hi = finite[np.argmax(values[finite])]
            first, second = (lo, hi) if lo <= hi else (hi, lo)
            out[2 * j, c], out[2 * j + 1, c] = values[first], values[second]
    return out


def test_vectorised_buckets_match_the_bucket_by_bucket_reduction(tmp_path: Path) -> None:
    """Any block size, ties, empty cells and columns empty for a whole bucket: the same rows as the
    straightforward loop over buckets (a peak and its time can only be kept as the definition says)."""
    from murkit.results import write_csv
    from murkit.results.decimate import decimate_columns

    rng = np.random.default_rng(17)
    for _ in range(40):
        n, width, max_rows = int(rng.integers(50, 3000)), int(rng.integers(2, 6)), int(rng.integers(2, 200))
        data = rng.integers(0, 4, size=(n, width)).astype(float)  # few values: many ties
        data[rng.random((n, width)) < 0.2] = np.nan
        data[: n // 3, -1] = np.nan  # a column empty over whole buckets
        data[:, 0] = np.arange(n) * 0.25  # exact in the CSV text
        names = ["t"] + [f"c{k}" for k in range(1, width)]
        exact = np.array([k == 0 or k == 1 for k in range(width)])  # t and one "pose" column
        expected = _reference_reduction(data, max_rows, exact)
        in_memory = decimate_columns(dict(zip(names, data.T, strict=True)), max_rows, exact=names[:2])
        got = np.column_stack([in_memory[c] for c in names])
        if n <= max_rows:
            np.testing.assert_array_equal(got, data)
            continue
        np.testing.assert_array_equal(got, expected)
        path = tmp_path / "table.csv"  # the streamed read, in blocks that cut the buckets anywhere
        write_csv(path, names, data)
        table = read_decimated(path, max_rows, exact=names[:2], block_rows=int(rng.integers(1, 400)))
        np.testing.assert_array_equal(np.column_stack([table.columns[c] for c in names]), expected)
