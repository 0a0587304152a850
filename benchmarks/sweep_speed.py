"""A parameter sweep on the user's path: ``murkit sweep examples/sweep-case-b.yaml`` (issue 17, build item 3).

The installed ``murkit`` CLI runs the Monte-Carlo sweep of verification case B (two modules, 30 s at dt 0.01 s,
the surge damping of B and both masses drawn per sample) on its default Dask local cluster, ``--no-report``,
each run with a fresh compile cache (the new path pays its one compile in its wall time). The baseline is the
same command on murkit as of 757eba3 (module parameters baked into the generated code: every sample builds its
graphs and, with ``codegen: auto``, steps in CasADi's virtual machine), run from a copy of that commit's
``src`` (``git archive``; or the tree in ``$MURKIT_SWEEP_BASELINE_SRC``) in the same benchmark run. Both runs get
every core of the machine: the CLI subprocesses are released from the benchmark's one-core pinning, since the
user's sweep uses its workers on all of them.

The ratio is baseline wall time over new wall time, for the sweep phase the CLI reports ("this run N in X s")
and end to end; the end metrics of every sample must agree between the two (the parameterised step equals the
baked one to ~1e-14 per step).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import Metric

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "sweep-case-b.yaml"
BASELINE_COMMIT = "757eba3"
#: End metrics of the two paths agree to this (positions in m, yaw in rad, speed in m/s over 30 s).
METRICS_ATOL = 1e-9


def _all_cores() -> None:
    """Undo the benchmark's one-core pinning in the CLI child (the user's sweep uses every core)."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, range(os.cpu_count() or 1))


def baseline_src(folder: Path) -> Path:
    """The ``src`` tree of the baseline commit (``$MURKIT_SWEEP_BASELINE_SRC``, else ``git archive``)."""
    given = os.environ.get("MURKIT_SWEEP_BASELINE_SRC")
    if given:
        return Path(given)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", BASELINE_COMMIT, "src"], check=True,
                             capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder / "src"


def cli_sweep(src: Path, n: int, folder: Path, tag: str) -> tuple[float, float, np.ndarray]:
    """``murkit sweep`` of case B with ``n`` samples from the sources in ``src``.

    Returns
    -------
    sweep_s : float
        The sweep phase's wall time as the CLI reports it, s.
    total_s : float
        End-to-end wall time of the command, s.
    metrics : (n, 4) array
        The samples' end metrics (``metrics.csv``).
    """
    murkit = Path(sys.executable).with_name("murkit")
    cmd = [str(murkit)] if murkit.exists() else [sys.executable, "-m", "murkit.cli"]
    cache = folder / f"cache-{tag}"
    cache.mkdir(mode=0o700)
    env = {**os.environ, "PYTHONPATH": str(src), "MURKIT_CACHE_DIR": str(cache)}
    out = folder / tag
    start = time.perf_counter()
    proc = subprocess.run([*cmd, "sweep", str(SCENARIO), "--samples", str(n), "--out", str(out), "--no-report"],
                          env=env, capture_output=True, text=True, timeout=7200, preexec_fn=_all_cores)  # fmt: skip
    total = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"murkit sweep ({tag}) failed: {proc.stderr[-2000:]}")
    found = re.search(r"this run (\d+) in ([0-9.]+) s", proc.stdout + proc.stderr)
    sweep = float(found.group(2)) if found else total
    table = np.genfromtxt(out / "metrics.csv", delimiter=",", names=True)
    cols = [c for c in table.dtype.names if c.startswith(("final", "max"))]
    return sweep, total, np.column_stack([table[c] for c in cols])


def run(quick: bool) -> list[Metric]:
    """The sweep of case B, new path against the baseline, N samples (64 with ``--quick``, else 1000)."""
    n = 64 if quick else 1000
    with tempfile.TemporaryDirectory(prefix="murkit-sweep-bench-") as tmp:
        folder = Path(tmp)
        base_src = baseline_src(folder)
        new_s, new_total, new_m = cli_sweep(ROOT / "src", n, folder, "new")
        base_s, base_total, base_m = cli_sweep(base_src, n, folder, "baseline")
    agree = float(np.max(np.abs(new_m - base_m)))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    note = (f"murkit sweep examples/sweep-case-b.yaml --samples {n} --no-report, Dask local cluster (default "
            f"workers), fresh cache each; baseline {BASELINE_COMMIT} in the same run; sweep phase {new_s:.1f} s "
            f"vs {base_s:.1f} s, end to end {new_total:.1f} s vs {base_total:.1f} s; end metrics agree to "
            f"{agree:.1e}; load average {load:.1f} at the end")  # fmt: skip
    if agree > METRICS_ATOL:
        raise RuntimeError(f"the sweep's end metrics differ from the baseline's by {agree:.3g}")
    name = f"sweep of case B, {n} samples of 30 s"
    return [
        Metric(f"{name}: speed-up of the sweep phase (x)", base_s / new_s, None, (">=", 10.0), note),
        Metric(f"{name}: speed-up end to end (x)", base_total / new_total, None, None,
               "the same two runs, CLI start-up, cluster start and aggregate included"),
        Metric(f"{name}: samples per second", n / new_s, n / base_s, None, "sweep phase; baseline in the same run"),
    ]  # fmt: skip
