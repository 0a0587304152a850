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
baked one to ~1e-14 per step). The tree of the previous session (:data:`PREVIOUS_COMMIT`: session 7 runs
``af3a54a``, session 6's sweeps, against which it was measured) runs in the same benchmark too, and the
``metrics.csv`` of the new path must equal its bytes. The three trees run in :data:`ROUNDS` interleaved rounds
(:func:`tree_order`: baseline, previous, new, then new, previous, baseline), so that a load that drifts during the
benchmark weighs on all of them; the ratios are those of the trees' mean times. Then :func:`phases` runs the CLI
once more per round for the new path and for the previous tree (alternating which goes first) with time stamps
around its stages (start-up, cluster start, sweep phase, cluster close, aggregate, exit), on the caches the first
round filled.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import Metric, all_cores

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "sweep-case-b.yaml"
BASELINE_COMMIT = "757eba3"
PREVIOUS_COMMIT = "a5f985f"
"""The previous session's sweeps, run in the same benchmark (session 6 ran f2d05e6, session 7 af3a54a, session 8
runs a5f985f: session 7's sweeps, each sample stepped by its own compiled calls)."""
TREES = ("baseline", "previous", "new")
"""The trees of a round: :data:`BASELINE_COMMIT`, :data:`PREVIOUS_COMMIT` and this checkout."""
ROUNDS = 2
"""Rounds of the full benchmark (:func:`tree_order`: every tree once per round, the order reversed each round)."""
#: End metrics of the two paths agree to this (positions in m, yaw in rad, speed in m/s over 30 s).
METRICS_ATOL = 1e-9


def baseline_src(folder: Path, commit: str = BASELINE_COMMIT) -> Path:
    """The ``src`` tree of ``commit`` (for the baseline ``$MURKIT_SWEEP_BASELINE_SRC``, else ``git archive``)."""
    given = os.environ.get("MURKIT_SWEEP_BASELINE_SRC")
    if given and commit == BASELINE_COMMIT:
        return Path(given)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src"], check=True,
                             capture_output=True).stdout  # fmt: skip
    target = folder / f"tree-{commit}"
    target.mkdir()
    subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    return target / "src"


def cli_sweep(src: Path, n: int, folder: Path, tag: str) -> tuple[float, float, np.ndarray, bytes]:
    """``murkit sweep`` of case B with ``n`` samples from the sources in ``src``.

    Returns
    -------
    sweep_s : float
        The sweep phase's wall time as the CLI reports it, s.
    total_s : float
        End-to-end wall time of the command, s.
    metrics : (n, 4) array
        The samples' end metrics (``metrics.csv``).
    metrics_csv : bytes
        The file itself.
    """
    murkit = Path(sys.executable).with_name("murkit")
    cmd = [str(murkit)] if murkit.exists() else [sys.executable, "-m", "murkit.cli"]
    cache = folder / f"cache-{tag}"
    cache.mkdir(mode=0o700)
    env = {**os.environ, "PYTHONPATH": str(src), "MURKIT_CACHE_DIR": str(cache)}
    out = folder / tag
    start = time.perf_counter()
    proc = subprocess.run([*cmd, "sweep", str(SCENARIO), "--samples", str(n), "--out", str(out), "--no-report"],
                          env=env, capture_output=True, text=True, timeout=7200, preexec_fn=all_cores)  # fmt: skip
    total = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"murkit sweep ({tag}) failed: {proc.stderr[-2000:]}")
    found = re.search(r"this run (\d+) in ([0-9.]+) s", proc.stdout + proc.stderr)
    sweep = float(found.group(2)) if found else total
    table = np.genfromtxt(out / "metrics.csv", delimiter=",", names=True)
    cols = [c for c in table.dtype.names if c.startswith(("final", "max"))]
    return sweep, total, np.column_stack([table[c] for c in cols]), (out / "metrics.csv").read_bytes()


#: Run in ``python -c``: the CLI's ``main`` with a time stamp (stderr, ``@stage seconds``) around its stages.
_STAMPED_CLI = """
import contextlib, importlib, sys, time
t0 = time.perf_counter()
def mark(s): print(f"@{s} {time.perf_counter() - t0:.3f}", file=sys.stderr, flush=True)
import murkit.cli as cli
R, C, A, P = (importlib.import_module("murkit.sweep." + m) for m in ("runner", "cluster", "aggregate", "plan"))
def wrap(mod, name, before, after):
    f = getattr(mod, name)
    def g(*a, **k):
        mark(before); r = f(*a, **k); mark(after); return r
    setattr(mod, name, g)
client = R.sweep_client
@contextlib.contextmanager
def stamped(*a, **k):
    mark("cluster_start")
    with client(*a, **k) as v:
        mark("cluster_up"); yield v; mark("cluster_close")
    mark("cluster_closed")
R.sweep_client = stamped
wrap(R, "run_sweep", "sweep_start", "sweep_end")
wrap(A, "aggregate", "aggregate_start", "aggregate_end")
wrap(P, "load_sweep", "load_start", "load_end")
code = cli.main(sys.argv[1:])
mark("exit")
sys.exit(code)
"""


def phases(src: Path, n: int, folder: Path, tag: str, cache: Path) -> dict[str, float]:
    """Where the end-to-end time of ``murkit sweep`` goes: seconds per stage (see the module docstring).

    Returns
    -------
    dict of str to float
        ``startup`` (interpreter, CLI and sweep imports, the plan), ``cluster_start``, ``sweep``,
        ``cluster_close``, ``aggregate``, ``exit`` (to the return of ``main``) and ``total`` (the command, the
        interpreter's exit included).
    """
    env = {**os.environ, "PYTHONPATH": str(src), "MURKIT_CACHE_DIR": str(cache)}
    out = folder / f"phases-{tag}"
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _STAMPED_CLI, "sweep", str(SCENARIO), "--samples", str(n), "--out",
                           str(out), "--no-report"], env=env, capture_output=True, text=True, timeout=7200,
                          preexec_fn=all_cores)  # fmt: skip
    total = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"murkit sweep ({tag}, stamped) failed: {proc.stderr[-2000:]}")
    shutil.rmtree(out, ignore_errors=True)
    at = {m.group(1): float(m.group(2)) for m in re.finditer(r"^@(\w+) ([0-9.]+)$", proc.stderr, re.M)}
    return {
        "startup": at["cluster_start"],
        "cluster_start": at["cluster_up"] - at["cluster_start"],
        "sweep": at["sweep_end"] - at["sweep_start"],
        "cluster_close": at["cluster_closed"] - at["cluster_close"],
        "aggregate": at["aggregate_end"] - at["aggregate_start"],
        "exit": total - at["aggregate_end"],
        "total": total,
    }


def tree_order(round_: int) -> tuple[str, ...]:
    """The trees of round ``round_`` in the order they run: :data:`TREES`, then reversed, alternately.

    Rounds 0 and 1 are an ABBA design: a load that drifts linearly over the two rounds weighs on every tree's
    mean alike (session 7 ran 757eba3 last, on the load the other trees had left).
    """
    return TREES if round_ % 2 == 0 else TREES[::-1]


def _load() -> float:
    """The one-minute load average (NaN where the platform has none)."""
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def run(quick: bool) -> list[Metric]:
    """The sweep of case B, new path against the baseline and the previous tree, N samples (64 with ``--quick``,
    else 1000), in :data:`ROUNDS` interleaved rounds (:func:`tree_order`)."""
    n = 64 if quick else 1000
    rounds = 1 if quick else ROUNDS
    load_start = _load()
    runs: dict[str, list[tuple[float, float, np.ndarray, bytes, float]]] = {t: [] for t in TREES}
    with tempfile.TemporaryDirectory(prefix="murkit-sweep-bench-") as tmp:
        folder = Path(tmp)
        srcs = {"baseline": baseline_src(folder), "previous": baseline_src(folder, PREVIOUS_COMMIT),
                "new": ROOT / "src"}  # fmt: skip
        for r in range(rounds):
            for tree in tree_order(r):
                load = _load()
                runs[tree].append((*cli_sweep(srcs[tree], n, folder, f"{tree}-{r}"), load))
        stages: dict[str, list[dict[str, float]]] = {"new": [], "previous": []}
        for r in range(rounds):
            for tree in ("new", "previous") if r % 2 == 0 else ("previous", "new"):
                stages[tree].append(phases(srcs[tree], n, folder, f"{tree}-{r}", folder / f"cache-{tree}-0"))
    mean = {
        t: (float(np.mean([x[0] for x in v])), float(np.mean([x[1] for x in v]))) for t, v in runs.items()
    }
    agree = max(
        float(np.max(np.abs(x[2] - b[2]))) for x, b in zip(runs["new"], runs["baseline"], strict=True)
    )
    if agree > METRICS_ATOL:
        raise RuntimeError(f"the sweep's end metrics differ from the baseline's by {agree:.3g}")
    if any(x[3] != p[3] for x, p in zip(runs["new"], runs["previous"], strict=True)):
        raise RuntimeError(
            f"metrics.csv differs from {PREVIOUS_COMMIT}'s: the samples must give the same results"
        )
    per_round = "; ".join(
        f"round {r + 1} ({', '.join(tree_order(r))}): "
        + ", ".join(
            f"{t} {runs[t][r][0]:.1f}/{runs[t][r][1]:.1f} s at load {runs[t][r][4]:.1f}" for t in TREES
        )
        for r in range(rounds)
    )
    (base_s, base_total), (prev_s, prev_total), (new_s, new_total) = (mean[t] for t in TREES)
    note = (f"murkit sweep examples/sweep-case-b.yaml --samples {n} --no-report, Dask local cluster (default "
            f"workers), fresh cache each; {rounds} interleaved round(s), means; sweep phase / end to end: "
            f"{per_round}; end metrics agree to {agree:.1e}; load average {load_start:.1f} at the start, "
            f"{_load():.1f} at the end")  # fmt: skip
    split = "; ".join(
        f"{tag}: " + ", ".join(f"{k} {np.mean([st[k] for st in sts]):.1f} s" for k in sts[0])
        for tag, sts in stages.items()
    )
    name = f"sweep of case B, {n} samples of 30 s"
    return [
        Metric(f"{name}: speed-up of the sweep phase (x)", base_s / new_s, None, (">=", 10.0), note),
        Metric(f"{name}: speed-up end to end (x)", base_total / new_total, None, (">=", 10.0),
               "the same runs, CLI start-up, cluster start and aggregate included"),
        Metric(f"{name}: samples per second", n / new_s, n / base_s, None, "sweep phase; baseline in the same run"),
        Metric(f"{name}: speed-up end to end over {PREVIOUS_COMMIT} (x)", prev_total / new_total, None, None,
               f"the previous tree in the same rounds: end to end {prev_total:.1f} s, sweep phase {prev_s:.1f} s; "
               f"metrics.csv byte-identical"),
        Metric(f"{name}: end to end, new path (s)", new_total, base_total, None, f"stages (warm cache): {split}"),
    ]  # fmt: skip
