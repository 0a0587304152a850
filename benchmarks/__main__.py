"""``python -m benchmarks [--quick] [--only SECTIONS] [--results FILE]``: the issue-7 benchmark table.

Prints one Markdown table (metric, value, baseline, ratio, target, met) with every baseline measured in the same
run, on one core: the process pins itself to one CPU (``os.sched_setaffinity``; child processes inherit it,
except the installed CLI's runs of the user's path in ``speed``, ``figures`` and ``sweep``, which run on every
core as a user's command does: ``benchmarks.common.all_cores``) and
sets ``OMP_NUM_THREADS`` and friends to 1 before NumPy loads. Compiled libraries go to a fresh temporary cache,
so compile times are cold. Sections (modules of this package with ``run(quick) -> list[Metric]``):

* ``speed``   (:mod:`benchmarks.sim_speed`): one BlueROV and the BlueROV pair with bracket, item 1; the installed
  ``murkit simulate`` on two welded BlueROVs, cold and warm compile cache against ``codegen: never`` (issue 17);
* ``scaling`` (:mod:`benchmarks.scaling`): chains of 2 to 64 BlueROVs and a ring, item 2;
* ``memory``  (:mod:`benchmarks.memory`): one hour of a 16-module chain streamed to disk, item 4;
* ``docking`` (``benchmarks/docking_speed.py``, item 3): run when that module exists (written separately);
  it must define ``run(quick: bool) -> list[benchmarks.common.Metric]``;
* ``coverage`` (:mod:`benchmarks.coverage`): coverage of the drag fit's 95 % intervals over thousands of
  independently generated runs (issue 16);
* ``mujoco`` (:mod:`benchmarks.mujoco_peer`, issue 17 item 5): welded chains of 2, 16 and 64 BlueROV-sized
  bodies against MuJoCo (weld constraints, and merged into one body); skipped with a line when ``mujoco`` is
  not installed (``pip install 'murkit[bench]'``);
* ``report`` (:mod:`benchmarks.report_speed`): figures from decimated data, CSV parsing and formatting, and the
  memory of ``murkit report`` on a long run (issue 17 item 1, issue 15 item 12);
* ``figures`` (:mod:`benchmarks.figure_speed`): each part of the PNG figures of ``murkit simulate`` (import,
  reading, build, draw, ticks and labels, encode) and the CLI end to end with and without figures (issue 17,
  session 6; ``MURKIT_BENCH_BEFORE_SRC`` adds an earlier ``src`` tree as the baseline).

``--results benchmarks/RESULTS.md`` also rewrites that file with the table and the machine.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

WHERE_FROM = """\
## What the speed-ups come from

Before issue 7 (table of 2026-12-14, same machine): two BlueROVs 2517 steps/s (12.6x real time), 64-chain 91
steps/s (0.5x), one CasADi call per RK4 step from Python (~40 us of argument conversion per call), a dense
(6n x 6n) constant projection in the step, and per-step Python work (residual check, recording).

1. **k steps per call in compiled code** (`murkit.sim.codegen.runner.StepRunner`): the step, the weld residual check
   and the drift projection run in a C loop between controller calls and events (up to 256 steps per call);
   Python is paid per chunk (one ctypes call, no CasADi argument conversion) instead of per step.
2. **C code generation** (`casadi.CodeGenerator` + gcc -O1, cached by the hash of the generated source): the
   CasADi virtual machine costs ~5 us per BlueROV step, compiled code ~0.5 us (same operations, same results
   to 1e-15). Small morphologies are expanded into one flat SX function; large ones keep one SX function per
   module kind, mapped over its modules, so the code and the compile time grow with the number of kinds.
3. **O(n) constraint projection** (`murkit.multibody.sparse`): the body-form welds are eliminated on a spanning
   tree of the connection graph (the M-orthogonal projection `P = G (G^T M G)^-1 G^T M`, one 6x6 solve per
   component), not a dense `P`; loops (rings) are redundant rows checked once for consistency. It is also
   better conditioned than `Phi M^-1 Phi^T` (1e-14 against the dense pseudo-inverse). This is what makes the
   time per step linear in the number of connections.
4. **Drift control inside the compiled loop**: the projection of poses and velocities onto the welds (one Newton
   step with a constant body-frame Jacobian, the reference's step to second order in the ~1e-12 residual) is a
   compiled function called where the residual exceeds the tolerance; before, each projection cost ~3 ms of
   Python every ~17 steps.
5. **Batched results**: output samples are buffered as raw states; Euler angles, thrusts, constraint wrenches
   and residuals are computed by one compiled call per block, rows assembled vectorised, and (`stream_to=`)
   written as complete CSV lines, so long runs stay in bounded memory.

The NumPy reference (`SimOptions(backend="numpy")`) is the straightforward path kept unchanged in method
(dense constant projection, one step at a time); every speed ratio in the table is against it.
"""

SECTIONS = {
    "speed": "benchmarks.sim_speed",
    "scaling": "benchmarks.scaling",
    "memory": "benchmarks.memory",
    "docking": "benchmarks.docking_speed",
    "coverage": "benchmarks.coverage",
    "mujoco": "benchmarks.mujoco_peer",
    "report": "benchmarks.report_speed",
    "sweep": "benchmarks.sweep_speed",
    "figures": "benchmarks.figure_speed",
}


def pin_to_one_core() -> str:
    """Restrict this process (and its children) to one CPU; returns a description."""
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu} (sched_setaffinity)"
    return "not pinned (no sched_setaffinity on this platform)"


def machine() -> str:
    """CPU, cores, Python and library versions, compiler, load."""
    import casadi
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True, check=False).stdout.splitlines()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}; Python "
        f"{platform.python_version()}, NumPy {numpy.__version__}, CasADi {casadi.__version__}, "
        f"{cc[0] if cc else 'no gcc'}; load average at start {load[0]:.1f}"
    )


def main() -> int:
    """Run the sections and print (and optionally store) the table."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--quick",
        action="store_true",
        help="shorter runs (about 4 min of CPU on our 2-core machine, every section; longer in wall time when "
        "the machine is busy: 5 min at a load average of 4-6); exit status 1 when a target is not met",
    )
    ap.add_argument(
        "--only", default=",".join(SECTIONS), help=f"comma-separated sections of {list(SECTIONS)}"
    )
    ap.add_argument("--results", type=Path, help="also write the table into this Markdown file")
    args = ap.parse_args()
    wanted = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [s for s in wanted if s not in SECTIONS]
    if unknown:
        ap.error(f"unknown sections {unknown}; choose from {list(SECTIONS)}")
    pinned = pin_to_one_core()
    os.environ["MURKIT_CACHE_DIR"] = tempfile.mkdtemp(prefix="murkit-bench-cache-")
    from benchmarks.common import table

    info = machine()
    print(f"machine: {info}; {pinned}", flush=True)
    metrics = []
    notes = []
    start = time.perf_counter()
    for name in wanted:
        module = SECTIONS[name]
        if importlib.util.find_spec(module) is None:
            notes.append(f"section '{name}': {module} not present, skipped")
            print(notes[-1], flush=True)
            continue
        t0 = time.perf_counter()
        got = importlib.import_module(module).run(args.quick)
        metrics += got
        print(f"section '{name}': {len(got)} metrics in {time.perf_counter() - t0:.0f} s", flush=True)
    text = table(metrics)
    print()
    print(text)
    for m in metrics:
        if m.note:
            print(f"- {m.name}: {m.note}")
    if args.results is not None:
        mode = "--quick" if args.quick else "full"
        stamp = datetime.date.today().isoformat()
        body = [
            "# Benchmark results",
            "",
            f"`python -m benchmarks{' --quick' if args.quick else ''}` ({mode} run, {stamp}, "
            f"{time.perf_counter() - start:.0f} s). Machine: {info}; {pinned}. Every baseline is measured in "
            "the same run; read the ratios first on a shared machine.",
            "",
            text,
            "",
            "How each metric was measured:",
            "",
            *[f"- {m.name}: {m.note}" for m in metrics if m.note],
            *[f"- {n}" for n in notes],
            "",
            "Real-time factors use the CPU time of the benchmark process (pinned to one core); on this shared",
            "machine the wall-clock figures, given in the notes, are lower when other work runs at the same time.",
            "",
            WHERE_FROM,
        ]
        args.results.write_text("\n".join(body), encoding="utf-8")
    return 0 if all(m.met is not False for m in metrics) else 1


if __name__ == "__main__":
    sys.exit(main())
