"""Issue 7, item 1: simulation speed of one BlueROV and of two BlueROVs joined by the bracket.

RK4 at dt = 5 ms, thrusters on (``scenarios.PWM_ON``), outputs every 4 steps (50 Hz, as the example scenarios).
The compiled path (generated C, compiled cold into a temporary cache so the compile time is measured) against
the NumPy reference on the same scenario in the same run: real-time factor, speed-up, and the largest
difference of any recorded value between the two trajectories. Then the same with a controller callback every
20 ms (4 steps per compiled call).

Issue 17, build item 1, on the user's path: the installed ``murkit simulate`` on two welded ``bluerov-tank``
modules under a constant wrench, 120 s, RK4 at 5 ms, the scenario's defaults (``codegen: auto``, one output
row per step): ``real_time_factor`` from summary.json with a cold and a warm compile cache, against the same
scenario with ``codegen: never`` in the same run, and the ``engine`` / ``compile_time_s`` /
``compile_cache_hit`` the summary reports; then the same warm run with ``uk_method: composite`` (the welded pair
as one rigid body, decision 013) and, as the bound the result files set, the warm run's stepping without them
(the same engine through the API, outputs every 100 steps, nothing written).

Issue 17, session 5 (decision 020): the warm run end to end with the start-up (a one-step run of the same
file) subtracted, in wall and in CPU time (user + system of the process), with ``--no-figures``, with the
figures and with ``output_format: parquet``; and the CPU of formatting and reading the run's row files with
polars against Python's ``%.10g`` and NumPy's parser (:func:`rows_metrics`).

Issue 17, session 6 (decision 025): where the stepping thread's time goes, in process
(:func:`stepping_parts`; ``python -m benchmarks.sim_speed --parts csv|parquet|none``, so a ``git archive`` of
an older ``src`` on ``PYTHONPATH`` gives its numbers in the same session): thread CPU of each part of
``Simulation.run_until`` for the CLI's scenario, best of several runs.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Metric, Stopwatch, all_cores
from benchmarks.scenarios import DT, PWM_ON, Case, pair_with_bracket, single
from murkit.sim import SimOptions, Simulation


def yaw_rate_controller(t: float, sim: Simulation) -> None:
    """A 50 Hz loop on the first vehicle: yaw rate towards a slowly varying set-point by differential thrust."""
    name = sim.names[0]
    r = sim.state(name)[12]
    d = max(-150.0, min(150.0, -300.0 * (r - 0.15 * np.sin(0.5 * t))))
    sim.set_pwm(name, [1650 + d, 1600 - d, 1350 + d, 1400 - d, 1560, 1460])


def make(case: Case, backend: str, controller: bool) -> Simulation:
    """A fresh simulation of a case (compiled: C generated and compiled now, not timed)."""
    sim = Simulation(case.morphology, case.X0, options=SimOptions(dt=DT, backend=backend, codegen="always",
                                                                 output_every=4))  # fmt: skip
    for name in case.driven:
        sim.set_pwm(name, PWM_ON)
    if controller:
        sim.set_controller(yaw_rate_controller, 0.02)
    return sim


def rtf(
    case: Case, backend: str, duration: float, repeats: int, controller: bool = False
) -> tuple[float, float, Simulation]:
    """Best real-time factors (CPU time, wall time) over ``repeats`` fresh runs (stepping and result rows)."""
    best_cpu = best_wall = np.inf
    sim = None
    for _ in range(repeats):
        sim = make(case, backend, controller)
        with Stopwatch() as sw:
            sim.run_until(duration)
            sim.trajectory()
        best_cpu, best_wall = min(best_cpu, sw.cpu), min(best_wall, sw.wall)
    assert sim is not None
    return duration / best_cpu, duration / best_wall, sim


def max_difference(a: Simulation, b: Simulation) -> float:
    """Largest absolute difference of any recorded value (states, angles, PWM, thrusts, residuals)."""
    ta, tb = a.trajectory(), b.trajectory()
    d = np.nanmax(np.abs(ta.data - tb.data))
    return float(max(d, np.abs(ta.residuals - tb.residuals).max()))


def compile_seconds(case: Case) -> float:
    """Wall time of building and cold-compiling a case (the benchmark runs with an empty temporary cache)."""
    start = time.perf_counter()
    make(case, "compiled", False)
    return time.perf_counter() - start


CLI_PAIR = """\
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
simulation: {duration: DURATION, dt: 0.005OPTIONS}
"""


def cli_summary(
    folder: Path,
    duration: float,
    codegen: str | None,
    tag: str,
    uk_method: str | None = None,
    figures: bool = False,
    output_format: str | None = None,
) -> tuple[dict[str, Any], float, float]:
    """Run the installed ``murkit simulate`` (``--no-figures`` unless ``figures``) with the cache in ``folder``;
    its summary, the end-to-end wall time (s) and the child's CPU time (user + system, s).

    The child runs on every core, as a user's command does (not pinned like the benchmark process): its writer
    thread formats the rows while the stepping goes on, which one core serialises."""
    scenario = folder / f"{tag}.yaml"
    text = CLI_PAIR.replace("DURATION", repr(duration))
    options = (
        (f", codegen: {codegen}" if codegen else "")
        + (f", uk_method: {uk_method}" if uk_method else "")
        + (f", output_format: {output_format}" if output_format else "")
    )
    scenario.write_text(text.replace("OPTIONS", options))
    murkit = Path(sys.executable).with_name("murkit")
    cmd = [
        str(murkit) if murkit.exists() else sys.executable,
        *([] if murkit.exists() else ["-m", "murkit.cli"]),
    ]
    env = {**os.environ, "MURKIT_CACHE_DIR": str(folder / "cache")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([*cmd, "simulate", str(scenario), "--out", str(folder / tag),
                    *([] if figures else ["--no-figures"])], env=env, check=True, capture_output=True,
                   timeout=1800, preexec_fn=all_cores)  # fmt: skip
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads((folder / tag / "summary.json").read_text()), wall, cpu


E2E_LENGTHS: float = 10.0
"""The --no-figures end-to-end rates are measured on a run this many times the target's length: on 120 s the
run's own part (0.1-0.3 s) is within the spread of the start-up subtracted from it (review, session 7)."""


def best(run: Any, repeats: int = 3) -> tuple[dict[str, Any], float, float]:
    """The summary of the run with the least CPU of ``repeats`` runs ``run(j)``, its wall and its CPU time, s
    (the least of each: a loaded machine only ever adds time)."""
    results = [run(j) for j in range(repeats)]
    summary = min(results, key=lambda r: r[2])[0]
    return summary, min(r[1] for r in results), min(r[2] for r in results)


def cli_metrics(quick: bool) -> list[Metric]:
    """The CLI's default against ``codegen: never``, cold and warm cache (issue 17, build item 1), then the
    result files and figures of the warm run (session 5): end to end with the start-up subtracted."""
    duration = 30.0 if quick else 120.0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        never, never_wall, never_cpu = best(lambda j: cli_summary(folder, duration, "never", f"never-{j}"))
        version = version_seconds()
        cold, cold_wall, _ = cli_summary(folder, duration, None, "cold")
        warm, warm_wall, _ = best(lambda j: cli_summary(folder, duration, None, f"warm-{j}"))
        _, start_wall, start_cpu = best(lambda j: cli_summary(folder, DT, None, f"start-{j}"))
        figs, figs_wall, figs_cpu = best(
            lambda j: cli_summary(folder, duration, None, f"warm-figures-{j}", figures=True)
        )
        _, figs_start_wall, figs_start_cpu = best(
            lambda j: cli_summary(folder, DT, None, f"figures-start-{j}", figures=True)
        )
        pq, pq_wall, _ = best(
            lambda j: cli_summary(folder, duration, None, f"warm-parquet-{j}", output_format="parquet")
        )
        _, pq_start_wall, pq_start_cpu = best(
            lambda j: cli_summary(folder, DT, None, f"pq-start-{j}", output_format="parquet")
        )
        long = (
            E2E_LENGTHS * duration
        )  # the --no-figures rates: a run long enough to stand out of the start-up
        _, long_wall, long_cpu = best(lambda j: cli_summary(folder, long, None, f"long-{j}"))
        _, pq_long_wall, pq_long_cpu = best(
            lambda j: cli_summary(folder, long, None, f"pq-long-{j}", output_format="parquet")
        )
        comp_cold, comp_cold_wall, _ = cli_summary(folder, duration, None, "composite-cold", "composite")
        cli_summary(
            folder, duration, "always", "composite-fill", "composite"
        )  # the library, if auto did not pay
        comp, comp_wall, _ = cli_summary(folder, duration, None, "composite-warm", "composite")
        bound = stepping_bound(folder, duration)
        files = rows_metrics(folder / "warm-0")
    base = never["real_time_factor"]

    def note(s: dict[str, Any], wall: float) -> str:
        return (f"engine {s['engine']}, compile {s['compile_time_s']:.2f} s, cache hit {s['compile_cache_hit']}; "
                f"end to end {wall:.1f} s wall (never: {never_wall:.1f} s)")  # fmt: skip

    def e2e(wall: float, cpu: float) -> tuple[float, float]:
        """Real-time factors end to end with the start-up (a one-step run of the same file) subtracted."""
        return duration / max(wall - start_wall, 1e-9), duration / max(cpu - start_cpu, 1e-9)

    never_e2e, never_e2e_cpu = e2e(never_wall, never_cpu)
    warm_e2e, warm_e2e_cpu = long / max(long_wall - start_wall, 1e-9), long / max(long_cpu - start_cpu, 1e-9)
    figs_e2e, figs_e2e_cpu = e2e(figs_wall, figs_cpu)  # the start-up without figures: the target's reading
    figs_own = duration / max(figs_wall - figs_start_wall, 1e-9)  # the figures' fixed cost left out too
    figs_own_cpu = duration / max(figs_cpu - figs_start_cpu, 1e-9)
    figs_note = (
        f"start-up (a one-step run with figures: the figure process's import and its first figures) "
        f"{figs_start_wall:.2f} s wall, {figs_start_cpu:.2f} s CPU subtracted; baseline: never, --no-figures"
    )
    pq_e2e = long / max(pq_long_wall - pq_start_wall, 1e-9)  # its own start-up: pyarrow is imported there
    pq_e2e_cpu = long / max(pq_long_cpu - pq_start_cpu, 1e-9)
    pq_note = (
        f"measured on a {long:g} s run ({pq_long_wall:.2f} s wall), start-up (a one-step Parquet run) "
        f"{pq_start_wall:.2f} s wall, {pq_start_cpu:.2f} s CPU subtracted"
    )
    start_note = f"start-up (a one-step run) {start_wall:.2f} s wall, {start_cpu:.2f} s CPU subtracted"
    long_note = (
        f"measured on a {long:g} s run of the same file ({long_wall:.2f} s wall; the {duration:g} s run's "
        f"{warm_wall:.2f} s is within the start-up's spread of the one-step run's), {start_note}"
    )
    name = f"murkit simulate, two welded BlueROVs, {duration:g} s, defaults"
    return [
        Metric("murkit --version, wall (s)", version, None, ("<=", 0.3),
               "best of 5, the installed command on every core"),
        Metric(f"{name}, cold cache: real_time_factor", cold["real_time_factor"], base, None, note(cold, cold_wall)),
        Metric(f"{name}, warm cache: real_time_factor", warm["real_time_factor"], base, (">=", 1000.0),
               note(warm, warm_wall)),
        Metric(f"{name}, warm cache, --no-figures: end to end (wall)", warm_e2e, never_e2e, (">=", 1000.0),
               long_note),
        Metric(f"{name}, warm cache, --no-figures: end to end (CPU)", warm_e2e_cpu, never_e2e_cpu, (">=", 1000.0),
               f"user + system CPU of the process, {long_note}"),
        Metric(f"{name}, warm cache, with figures: end to end (wall)", figs_e2e, never_e2e, (">=", 300.0),
               f"{start_note} (without figures: the figures' fixed cost is the run's, as a user pays it); "
               "baseline: never, --no-figures"),
        Metric(f"{name}, warm cache, with figures: end to end (CPU)", figs_e2e_cpu, never_e2e_cpu, (">=", 300.0),
               f"user + system CPU, {start_note}; baseline: never, --no-figures"),
        Metric(f"{name}, warm cache, with figures, a one-step run with figures subtracted: end to end (wall)",
               figs_own, never_e2e, None,
               f"{figs_note}: what the figures cost beyond their fixed cost (not the target's reading)"),
        Metric(f"{name}, warm cache, with figures, a one-step run with figures subtracted: end to end (CPU)",
               figs_own_cpu, never_e2e_cpu, None, f"user + system CPU, {figs_note}"),
        Metric(f"{name}, warm cache, with figures: real_time_factor", figs["real_time_factor"], base, None,
               note(figs, figs_wall)),
        Metric(f"{name}, warm cache, output_format: parquet: real_time_factor", pq["real_time_factor"], base,
               (">=", 1000.0), note(pq, pq_wall)),
        Metric(f"{name}, warm cache, parquet, --no-figures: end to end (wall)", pq_e2e, never_e2e, (">=", 1000.0),
               pq_note),
        Metric(f"{name}, warm cache, parquet, --no-figures: end to end (CPU)", pq_e2e_cpu, never_e2e_cpu,
               (">=", 1000.0), f"user + system CPU, {pq_note}"),
        Metric(f"{name}, uk_method: composite, cold cache: real_time_factor", comp_cold["real_time_factor"], base,
               None, note(comp_cold, comp_cold_wall)),
        Metric(f"{name}, uk_method: composite, warm cache: real_time_factor", comp["real_time_factor"], base,
               (">=", 1000.0), note(comp, comp_wall)),
        Metric(f"{name}: stepping without result files, warm cache (bound)", bound, base, None,
               "the CLI's engine through the API (its options, cache warm, wall time), a sample every 100 steps, "
               "nothing written: what the engine allows when the CSV rows cost nothing"),
        *files,
    ]  # fmt: skip


def version_seconds(repeats: int = 5) -> float:
    """Least wall time of ``murkit --version`` over ``repeats`` runs of the installed command, s."""
    murkit = Path(sys.executable).with_name("murkit")
    cmd = [str(murkit)] if murkit.exists() else [sys.executable, "-m", "murkit.cli"]
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([*cmd, "--version"], check=True, capture_output=True, timeout=60, preexec_fn=all_cores)
        walls.append(time.perf_counter() - start)
    return min(walls)


def stepping_bound(folder: Path, duration: float) -> float:
    """Real-time factor of the warm run's stepping with almost no result rows (wall time, as summary.json)."""
    from murkit.scenario.morphology import load_scenario

    saved = os.environ.get("MURKIT_CACHE_DIR")
    os.environ["MURKIT_CACHE_DIR"] = str(folder / "cache")
    try:
        scenario = load_scenario(folder / "warm-0.yaml")
        options = dataclasses.replace(scenario.options, output_every=100, energy=True)  # energy: as the CLI
        sim = Simulation(scenario.morphology, scenario.X0, env=scenario.env, inputs=scenario.inputs,
                         options=options)  # fmt: skip
        sim.run_until(duration)
    finally:
        if saved is None:
            os.environ.pop("MURKIT_CACHE_DIR", None)
        else:
            os.environ["MURKIT_CACHE_DIR"] = saved
    return float(sim.trajectory().summary()["real_time_factor"])


def run(quick: bool) -> list[Metric]:
    """Metrics of item 1 (real-time factors from CPU time; wall-clock ones in the notes)."""
    duration = 20.0 if quick else 120.0
    ref_duration = 1.0 if quick else 4.0
    repeats = 3 if quick else 5
    out = []
    for case, target in ((single(), 3000.0), (pair_with_bracket(), 1000.0)):
        t_build = compile_seconds(case)
        fast, fast_w, _ = rtf(case, "compiled", duration, repeats)
        ref, ref_w, ref_sim = rtf(case, "numpy", ref_duration, 1)
        *_, same = rtf(case, "compiled", ref_duration, 1)
        diff = max_difference(ref_sim, same)
        fast_c, fast_cw, _ = rtf(case, "compiled", duration, repeats, controller=True)
        ref_c, ref_cw, ref_c_sim = rtf(case, "numpy", ref_duration, 1, controller=True)
        *_, same_c = rtf(case, "compiled", ref_duration, 1, controller=True)
        diff_c = max_difference(ref_c_sim, same_c)
        out += [
            Metric(f"{case.name}: real-time factor (compiled vs NumPy)", fast, ref, (">=", target),
                   f"{duration:g} s simulated, best of {repeats}; NumPy {ref_duration:g} s; wall clock "
                   f"{fast_w:.0f} vs {ref_w:.2f}"),
            Metric(f"{case.name}: max abs difference to NumPy", max(diff, 0.0), None, ("<=", 1e-9),
                   f"all recorded values over {ref_duration:g} s"),
            Metric(f"{case.name}, 50 Hz controller: real-time factor", fast_c, ref_c, (">=", target / 3),
                   f"callback every 4 steps; target: a third of the open-loop one (our choice); wall clock "
                   f"{fast_cw:.0f} vs {ref_cw:.2f}"),
            Metric(f"{case.name}, 50 Hz controller: max abs difference to NumPy", max(diff_c, 0.0), None,
                   ("<=", 1e-9), f"all recorded values over {ref_duration:g} s"),
            Metric(f"{case.name}: build + cold compile (s)", t_build, None, ("<=", 10.0),
                   "wall clock: CasADi graphs, C generation, gcc -O1"),
        ]  # fmt: skip
    return out + cli_metrics(quick)


def rows_metrics(folder: Path) -> list[Metric]:
    """CPU seconds of formatting and reading a run's three row files: polars (decision 020) against Python's
    ``%.10g`` formatter and NumPy's parser (the writer and reader before it), same rows, same process."""
    from murkit.results import format_block, format_rows, read_csv
    from murkit.results.files import _parse_lines
    from murkit.sim.recorder import WRITE_ROWS
    from murkit.sim.rows import RESULT_FILES

    tables = [np.column_stack(list(read_csv(folder / name).values())) for name in RESULT_FILES]

    def cpu(fn: Any) -> float:
        best = np.inf
        for _ in range(3):
            start = time.process_time()  # every thread of the process: polars may use more than one
            fn()
            best = min(best, time.process_time() - start)
        return best

    def write(formatter: Any) -> None:
        for table in tables:
            for s in range(0, table.shape[0], WRITE_ROWS):
                formatter(table[s : s + WRITE_ROWS])

    lines = (folder / RESULT_FILES[0]).read_text().splitlines(keepends=True)[1:]
    new_w, old_w = cpu(lambda: write(format_block)), cpu(lambda: write(format_rows))
    new_r, old_r = cpu(lambda: read_csv(folder / RESULT_FILES[0])), cpu(lambda: _parse_lines(lines))
    rows = tables[0].shape[0]
    return [
        Metric(f"formatting the three row files, {rows} rows (CPU s)", new_w, old_w, None,
               f"format_block (polars) in blocks of {WRITE_ROWS} rows vs format_rows (%.10g); ratio < 1 is faster"),
        Metric(f"reading trajectory.csv, {rows} rows (CPU s)", new_r, old_r, None,
               "read_csv (polars blocks) vs the NumPy parse of the same lines; ratio < 1 is faster"),
    ]  # fmt: skip


PARTS = (
    ("murkit.sim.codegen.runner", "StepRunner", "advance", "compiled engine (StepRunner.advance)"),
    ("murkit.sim.water", "WaterWatch", "scan", "water watch (WaterWatch.scan)"),
    ("murkit.sim.simulation", "Simulation", "_check_runaway", "runaway and energy check"),
    ("murkit.sim.simulation", None, "chunk_residual_fault", "weld residual check"),
    ("murkit.sim.simulation", "Simulation", "_finish", "recording (Simulation._finish)"),
    ("murkit.sim.recorder", "Recorder", "flush", "  of it rows and engine outputs (Recorder.flush)"),
    ("murkit.sim.simulation", "Simulation", "_advance", "chunks in all (Simulation._advance)"),
    (
        "murkit.sim.recorder",
        "StreamWriter",
        "flush",
        "waiting for the writer thread (StreamWriter.flush, wall)",
    ),
)
"""What :func:`stepping_parts` times: (module, class or None, function, label); a name the source lacks is
skipped (an older ``src`` on ``PYTHONPATH``). Thread CPU, except a label that says wall."""


def stepping_parts(mode: str = "csv", repeats: int = 5, duration: float = 120.0) -> dict[str, float]:
    """Thread CPU seconds of ``run_until`` and its parts for the CLI's scenario, the least of ``repeats`` runs.

    The scenario is :data:`CLI_PAIR` with the CLI's options (``energy=True``), the compile cache of
    ``MURKIT_CACHE_DIR`` (filled first with ``codegen: always``); ``mode`` ``"csv"`` or ``"parquet"`` streams
    the rows to a temporary folder as ``murkit simulate`` does, ``"none"`` keeps them in memory. Each part is
    wrapped in ``time.thread_time`` (the stepping thread only: the writer thread's work is not in it; the
    process CPU and the wall time of ``run_until`` are reported beside it).
    """
    import importlib

    from murkit.scenario.morphology import load_scenario

    spent: dict[str, float] = {}

    def timed(fn: Any, label: str) -> Any:
        clock = time.perf_counter if "wall" in label else time.thread_time

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] = spent.get(label, 0.0) + clock() - start

        return wrapper

    for module, cls, name, label in PARTS:
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        if hasattr(owner, name):
            setattr(owner, name, timed(getattr(owner, name), label))
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for j in range(repeats + 1):  # the first run fills the cache
            options = f", output_format: {mode}" if mode == "parquet" else ""
            options += ", codegen: always" if j == 0 else ""
            (folder / "s.yaml").write_text(
                CLI_PAIR.replace("DURATION", repr(duration)).replace("OPTIONS", options)
            )
            scenario = load_scenario(folder / "s.yaml")
            sim = Simulation(scenario.morphology, scenario.X0, env=scenario.env, inputs=scenario.inputs,
                             options=dataclasses.replace(scenario.options, energy=True),
                             stream_to=folder / f"run-{j}" if mode != "none" else None)  # fmt: skip
            spent.clear()
            wall, thread, process = time.perf_counter(), time.thread_time(), time.process_time()
            sim.run_until(duration)
            spent["run_until: stepping thread"] = time.thread_time() - thread
            spent["run_until: process (all threads)"] = time.process_time() - process
            spent["run_until: wall"] = time.perf_counter() - wall
            if j > 0:
                best = {k: min(v, best.get(k, np.inf)) for k, v in spent.items()}
            sim.close()
    order = [label for *_, label in PARTS] + sorted(k for k in best if k.startswith("run_until"))
    return {k: best[k] for k in order if k in best}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="thread CPU per part of the CLI scenario's stepping")
    parser.add_argument("--parts", choices=("csv", "parquet", "none"), default="csv")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    os.environ.setdefault("MURKIT_CACHE_DIR", str(Path(tempfile.gettempdir()) / "murkit-bench-cache"))
    for key, value in stepping_parts(args.parts, args.repeats).items():
        print(f"{key:50s} {value * 1e3:8.1f} ms")
