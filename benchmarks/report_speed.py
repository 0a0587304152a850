"""Issue 17 item 1 (figures, CSV) and issue 15 item 12 (report memory): result files at scale.

Measured in one run, each against its baseline in the same run:

* the PNG figures of a ``murkit simulate``-sized result (two BlueROVs with 8 thrusters each, 120 s at 5 ms:
  24,001 rows of 65 columns; without ``--quick`` also 20 min), read streamed and drawn from the min/max
  reduction (``FIGURE_MAX_ROWS``), against the former path: ``genfromtxt`` over the file and every row drawn;
* reading that table: the block parser (``murkit.results.read_csv``) against the former reader
  (``numpy.genfromtxt`` over the whole file);
* formatting its rows as CSV: ``murkit.results.format_rows`` (one ``%`` per block) against the former
  formatters (one f-string per value; one ``%`` per row);
* without ``--quick``: the peak memory and wall time of ``murkit report`` on an hour-sized folder (16 modules,
  100,000 rows of 257 columns, ~300 MB), in a fresh interpreter (``VmHWM``).

Times are CPU seconds of this process (:class:`benchmarks.common.Stopwatch`); the child's is wall time.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from benchmarks.common import Metric, Stopwatch

DT = 0.005  # s
THRUSTERS = 8

PEAK_SCRIPT = """
import sys
from pathlib import Path
from murkit.cli import main
rc = main(sys.argv[1:])
peak = [l for l in Path("/proc/self/status").read_text().splitlines() if l.startswith("VmHWM:")]
print("PEAK_KB", peak[0].split()[1], file=sys.stderr)
sys.exit(rc)
"""


def write_result(folder: Path, rows: int, modules: int, thrusters: int) -> Path:
    """A result folder of closed-form motion (circles, oscillating thrust) with the simulate columns."""
    from murkit.results import MODULE_FIELDS, format_rows, write_json

    folder.mkdir(parents=True)
    names = [f"M{k}" for k in range(modules)]
    header = ["t"]
    for m in names:
        header += [f"{m}.{f}" for f in MODULE_FIELDS]
        header += [f"{m}.pwm{j + 1}" for j in range(thrusters)] + [
            f"{m}.thrust{j + 1}" for j in range(thrusters)
        ]
    with open(folder / "trajectory.csv", "w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for start in range(0, rows, 20_000):
            t = np.arange(start, min(start + 20_000, rows)) * DT
            cols = [t]
            for k in range(modules):
                r, th = 1.0 + k, 0.05 * t
                zero = np.zeros_like(t)
                cols += [
                    r * np.cos(th),
                    r * np.sin(th),
                    zero + 1.0,
                    np.cos(th / 2),
                    zero,
                    zero,
                    np.sin(th / 2),
                ]
                cols += [
                    zero,
                    zero,
                    th % (2 * math.pi) - math.pi,
                    zero + 0.05 * r,
                    zero,
                    zero,
                    zero,
                    zero,
                    zero,
                ]
                cols += [1500.0 + 100.0 * np.sin(t + j) for j in range(thrusters)]
                cols += [10.0 * np.sin(t + j) for j in range(thrusters)]
            fh.write(format_rows(np.column_stack(cols)))
    write_json(
        folder / "summary.json", {"kind": "simulate", "status": "completed", "duration": (rows - 1) * DT}
    )
    return folder


def _format_per_value(rows: np.ndarray) -> str:
    """The former ``format_rows``: one f-string per value."""
    return "".join(",".join("" if not math.isfinite(v) else f"{v:.10g}" for v in row) + "\n" for row in rows)


def _format_per_row(rows: np.ndarray) -> str:
    """The former ``format_csv_block`` of the streamed files: one ``%`` per row."""
    line = ",".join(["%.10g"] * rows.shape[1])
    text = "\n".join(line % tuple(r) for r in rows.tolist()) + "\n"
    return text.replace("-inf", "").replace("inf", "").replace("nan", "")


def _genfromtxt(path: Path) -> np.ndarray:
    with open(path, encoding="utf-8") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fh.readline()
        return np.genfromtxt(fh, delimiter=",", dtype=float, ndmin=2)


def _figures(folder: Path, label: str) -> list[Metric]:
    """Figures after a run: streamed, decimated read and draw, against the former whole read and full draw."""
    from murkit.report.figures import FIGURE_MAX_ROWS, write_figures
    from murkit.report.result_data import load_result

    with Stopwatch() as new:
        n_fig = len(write_figures(folder))
    with Stopwatch() as old_read:
        _genfromtxt(folder / "trajectory.csv")
    full = load_result(folder)
    with Stopwatch() as old_draw:
        write_figures(folder, data=full)
    old = old_read.cpu + old_draw.cpu
    return [
        Metric(f"figures after a run, {label} ({full.t.size} rows, {n_fig} PNG): speed-up", old / new.cpu, 1.0,
               None, f"{new.cpu:.2f} s (streamed read, {FIGURE_MAX_ROWS} rows drawn) against {old:.2f} s "
               f"(genfromtxt {old_read.cpu:.2f} s + every row drawn {old_draw.cpu:.2f} s), CPU"),
    ]  # fmt: skip


def _csv(folder: Path) -> list[Metric]:
    """Reading and formatting the table, against the former reader and formatters."""
    from murkit.results import format_rows, read_csv

    path = folder / "trajectory.csv"
    with Stopwatch() as new_read:
        table = read_csv(path)
    with Stopwatch() as old_read:
        _genfromtxt(path)
    rows = np.column_stack(list(table.values()))
    with Stopwatch() as new_fmt:
        format_rows(rows)
    with Stopwatch() as per_value:
        _format_per_value(rows)
    with Stopwatch() as per_row:
        _format_per_row(rows)
    return [
        Metric("read trajectory.csv: speed-up of the block parser over genfromtxt", old_read.cpu / new_read.cpu,
               1.0, None, f"{new_read.cpu:.2f} s against {old_read.cpu:.2f} s (CPU)"),
        Metric("format the rows as CSV: speed-up over one f-string per value", per_value.cpu / new_fmt.cpu, 1.0,
               None, f"{new_fmt.cpu:.2f} s against {per_value.cpu:.2f} s (CPU)"),
        Metric("format the rows as CSV: speed-up over one % per row (streamed files)", per_row.cpu / new_fmt.cpu,
               1.0, None, f"{new_fmt.cpu:.2f} s against {per_row.cpu:.2f} s (CPU)"),
    ]  # fmt: skip


def _report_memory(folder: Path) -> list[Metric]:
    with Stopwatch() as clock:
        proc = subprocess.run(
            [sys.executable, "-c", PEAK_SCRIPT, "report", str(folder)],
            capture_output=True,
            text=True,
            check=False,
        )
    match = re.search(r"PEAK_KB (\d+)", proc.stderr)
    if proc.returncode != 0 or match is None:
        raise RuntimeError(f"murkit report failed: {proc.stderr[-2000:]}")
    size_mb = (folder / "trajectory.csv").stat().st_size / 2**20
    return [
        Metric(f"murkit report of a {size_mb:.0f} MB trajectory.csv (16 modules): peak memory, MB",
               int(match[1]) / 1024.0, None, ("<=", 1000.0), f"{clock.wall:.0f} s wall; fresh interpreter, VmHWM"),
    ]  # fmt: skip


def run(quick: bool) -> list[Metric]:
    """The section's metrics (see the module docstring)."""
    with tempfile.TemporaryDirectory(prefix="murkit-bench-report-") as tmp:
        pair = write_result(Path(tmp) / "pair", int(120.0 / DT) + 1, 2, THRUSTERS)
        metrics = _figures(pair, "two BlueROVs, 120 s") + _csv(pair)
        if not quick:
            long_pair = write_result(Path(tmp) / "long-pair", int(1200.0 / DT) + 1, 2, THRUSTERS)
            metrics += _figures(long_pair, "two BlueROVs, 20 min")
            long = write_result(Path(tmp) / "long", 100_000, 16, 0)
            metrics += _report_memory(long)
    return metrics


if __name__ == "__main__":
    from benchmarks.common import table

    print(table(run("--quick" in sys.argv)))
