"""Issue 17 (session 6): what the PNG figures of ``murkit simulate`` cost, part by part and end to end.

:func:`parts` measures, in this process, on the result folder of the issue's run (two welded ``bluerov-tank``
modules, 120 s at 5 ms, 24,001 rows; made here with the installed CLI and ``--no-figures``):

* importing matplotlib's figure and Agg canvas in a fresh interpreter (CPU: user + system of the child);
* reading the folder for the figures (:func:`murkit.report.result_data.load_result`, decimated);
* for each figure: building its artists (:func:`murkit.report.figures.build_figure`), drawing it on the
  Agg canvas (:func:`~murkit.report.figures.render`; of which the axes' ticks, tick labels and grid: the time
  inside the axis artists' ``draw``, measured by wrapping them) and encoding the PNG
  (:func:`~murkit.report.figures.png_bytes`), best of 3.

:func:`cli` runs the installed ``murkit simulate`` on the same scenario back to back with figures and with
``--no-figures`` and a one-step run (the start-up, subtracted), best of ``repeats``, for the source tree on
``PYTHONPATH`` and, when ``MURKIT_BENCH_BEFORE_SRC`` names another ``src`` folder (e.g. a ``git archive`` of
an earlier commit), for that one in the same session, interleaved. The CLI runs use every core of the
machine (``python -m benchmarks`` pins itself to one; the figures are drawn in two processes while the
CLI's own work goes on, which only shows with a second core), and the load average is noted.

Run on its own: ``python -m benchmarks --only figures`` or
``python -c "from benchmarks.figure_speed import main; main()"``.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Metric, all_cores
from benchmarks.sim_speed import CLI_PAIR

DURATION = 120.0  # s, the run
DT = 0.005  # s

SCENARIO = CLI_PAIR.replace("OPTIONS", "")
"""The scenario of ``benchmarks.sim_speed.CLI_PAIR`` with its defaults."""

IMPORT_SCRIPT = (
    "from matplotlib.figure import Figure\nfrom matplotlib.backends.backend_agg import FigureCanvasAgg\n"
)


def _murkit() -> list[str]:
    exe = Path(sys.executable).with_name("murkit")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "murkit.cli"]


def _child(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) of a child process on every core."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True, timeout=1800, preexec_fn=all_cores)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _best(fn: Callable[[], float], repeats: int = 3) -> float:
    return min(fn() for _ in range(repeats))


def _cpu(fn: Callable[[], Any]) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def make_folder(root: Path, env: dict[str, str]) -> Path:
    """The issue's run with ``--no-figures`` (a second time, so that the compile cache is warm)."""
    scenario = root / "pair.yaml"
    scenario.write_text(SCENARIO.replace("DURATION", repr(DURATION)))
    for tag in ("cold", "folder"):
        _child(
            [*_murkit(), "simulate", str(scenario), "--out", str(root / tag), "--no-figures", "--force"], env
        )
    return root / "folder"


def _axis_draw_seconds() -> tuple[Callable[[], float], Callable[[], None]]:
    """Wrap the axis artists' ``draw`` to add up their CPU time; returns (read and reset, undo)."""
    from murkit.report.light_axis import LightAxis

    spent = [0.0]
    original = LightAxis.draw

    def timed(self: Any, renderer: Any) -> None:
        start = time.process_time()
        try:
            original(self, renderer)
        finally:
            spent[0] += time.process_time() - start

    LightAxis.draw = timed  # type: ignore[method-assign]

    def read() -> float:
        value, spent[0] = spent[0], 0.0
        return value

    def undo() -> None:
        LightAxis.draw = original  # type: ignore[method-assign]

    return read, undo


def parts(folder: Path, repeats: int = 3) -> list[Metric]:
    """CPU seconds of each part of the figures of ``folder`` (see the module docstring)."""
    import_cpu = _best(lambda: _child([sys.executable, "-c", IMPORT_SCRIPT], dict(os.environ))[1], repeats)
    empty_cpu = _best(lambda: _child([sys.executable, "-c", "pass"], dict(os.environ))[1], repeats)
    from murkit.report.figures import (
        FIGURE_MAX_ROWS,
        FIGURE_NAMES,
        FIGURE_TABLES,
        build_figure,
        png_bytes,
        render,
    )
    from murkit.report.result_data import load_result

    def load() -> Any:
        return load_result(folder, max_rows=FIGURE_MAX_ROWS, tables=FIGURE_TABLES)

    read = _best(lambda: _cpu(load), repeats)
    data = load()
    reduction = _writer_reduction(folder, FIGURE_MAX_ROWS)
    reduce = _best(lambda: _cpu(reduction), repeats)
    out = [
        Metric("figures: importing matplotlib.figure + backend_agg (CPU s)", import_cpu - empty_cpu, None, None,
               f"fresh interpreter, minus an empty one ({empty_cpu:.3f} s)"),
        Metric("figures: reading the folder, decimated (CPU s)", read, None, None,
               f"load_result(max_rows={FIGURE_MAX_ROWS}), {data.trajectory_rows} rows: what murkit report "
               "pays; murkit simulate hands its figures the rows reduced while written (next line)"),
        Metric("figures: reducing the trajectory rows while they are written (CPU s)", reduce, None, None,
               "murkit.results.decimate.Decimation fed the file's rows in the writer's blocks of 2048 "
               "(StreamWriter.keep_display_rows: on the writer thread, beside the stepping)"),
    ]  # fmt: skip
    axis_time, undo = _axis_draw_seconds()
    try:
        for name in FIGURE_NAMES:
            if build_figure(name, data) is None:
                continue
            best = {"build": 1e9, "draw": 1e9, "axes": 1e9, "encode": 1e9}
            for _ in range(repeats):
                start = time.process_time()
                fig = build_figure(name, data)
                built = time.process_time()
                axis_time()
                canvas = render(fig)  # type: ignore[arg-type]
                drawn = time.process_time()
                axes = axis_time()
                png_bytes(canvas)
                done = time.process_time()
                for key, value in (("build", built - start), ("draw", drawn - built), ("axes", axes),
                                   ("encode", done - drawn)):  # fmt: skip
                    best[key] = min(best[key], value)
            out.append(
                Metric(
                    f"figures: {name} (CPU s)",
                    best["build"] + best["draw"] + best["encode"],
                    None,
                    None,
                    f"build {best['build']:.3f}, draw {best['draw']:.3f} (of which ticks, tick labels and grid "
                    f"{best['axes']:.3f}), PNG encode {best['encode']:.3f}",
                )
            )
    finally:
        undo()
    return out


def _writer_reduction(folder: Path, max_rows: int) -> Callable[[], Any]:
    """The writer thread's reduction of the trajectory rows of ``folder``, as a call (the rows read here)."""
    from murkit.results import read_csv
    from murkit.results.decimate import Decimation, is_pose_column
    from murkit.sim.recorder import CSV_SHARE, WRITE_ROWS

    columns = read_csv(folder / "trajectory.csv")
    rows = np.column_stack(list(columns.values()))
    block = WRITE_ROWS // CSV_SHARE

    def reduce() -> Any:
        reduction = Decimation(list(columns), rows.shape[0], max_rows, is_pose_column)
        for k in range(0, rows.shape[0], block):
            reduction.add(rows[k : k + block], nonfinite_as_nan=True)
        return reduction.table()

    return reduce


def _load() -> str:
    if not hasattr(os, "getloadavg"):
        return "load n/a"
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f}"


def cli(folder: Path, env: dict[str, str], label: str, repeats: int) -> dict[str, float]:
    """Best wall and CPU seconds of the CLI with figures, ``--no-figures`` and a one-step run."""
    root = folder.parent
    long_run, one_step = root / "pair.yaml", root / "step.yaml"
    one_step.write_text(SCENARIO.replace("DURATION", repr(DT)))
    cases = {"figures": (long_run, []), "no_figures": (long_run, ["--no-figures"]),
             "start": (one_step, ["--no-figures"])}  # fmt: skip
    best: dict[str, float] = {}
    for j in range(repeats):
        for case, (scenario, flags) in cases.items():
            out = root / f"{label}-{case}-{j}"
            wall, cpu = _child([*_murkit(), "simulate", str(scenario), "--out", str(out), *flags], env)
            best[f"{case}_wall"] = min(best.get(f"{case}_wall", 1e9), wall)
            best[f"{case}_cpu"] = min(best.get(f"{case}_cpu", 1e9), cpu)
            if case == "figures":
                summary = json.loads((out / "summary.json").read_text())
                assert summary["figures"] == "written", summary
    return best


def _cli_metrics(results: dict[str, dict[str, float]], load: str) -> list[Metric]:
    """End to end real-time factors, start-up subtracted, with and without figures, against the before tree."""
    out = []
    base = results.get("before")
    for case, target in (("figures", 300.0), ("no_figures", 1000.0)):
        for clock in ("wall", "cpu"):

            def factor(r: dict[str, float], case: str = case, clock: str = clock) -> float:
                return DURATION / max(r[f"{case}_{clock}"] - r[f"start_{clock}"], 1e-9)

            r = results["this"]
            note = (f"{load}; start-up (a one-step run, --no-figures) {r['start_wall']:.2f} s wall, "
                    f"{r['start_cpu']:.2f} s CPU subtracted; whole run {r[f'{case}_wall']:.2f} s wall, "
                    f"{r[f'{case}_cpu']:.2f} s CPU")  # fmt: skip
            if base is not None:
                note += f"; baseline: MURKIT_BENCH_BEFORE_SRC ({base[f'{case}_wall']:.2f} s wall)"
            out.append(Metric(f"murkit simulate, two welded BlueROVs, 120 s, {case.replace('_', '-')}: end to end "
                              f"({clock})", factor(r), None if base is None else factor(base),
                              (">=", target), note))  # fmt: skip
    return out


def run(quick: bool) -> list[Metric]:
    """The parts of the figures and the CLI end to end (this tree, and the before tree when named)."""
    repeats = 2 if quick else 3
    with tempfile.TemporaryDirectory(prefix="murkit-figure-speed-") as tmp:
        root = Path(tmp)
        env = {**os.environ, "MURKIT_CACHE_DIR": str(root / "cache")}
        folder = make_folder(root, env)
        metrics = parts(folder, repeats)
        results = {"this": {}, "before": {}}
        before = os.environ.get("MURKIT_BENCH_BEFORE_SRC")
        load_start = _load()
        for j in range(repeats):  # interleaved: the two trees see the same load
            for label, src in (("this", None), ("before", before)):
                if label == "before" and not src:
                    continue
                case_env = env if src is None else {**env, "PYTHONPATH": src}
                got = cli(folder, case_env, f"{label}-{j}", 1)
                for key, value in got.items():
                    results[label][key] = min(results[label].get(key, 1e9), value)
        load = f"{load_start} at start, {_load()} at end"
        if not results["before"]:
            del results["before"]
        return metrics + _cli_metrics(results, load)


def main() -> None:
    """Print the table (``python -c "from benchmarks.figure_speed import main; main()"``)."""
    from benchmarks.common import table

    metrics = run(quick="--quick" in sys.argv)
    print(table(metrics))
    for m in metrics:
        print(f"- {m.name}: {m.note}")
