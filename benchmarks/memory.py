"""Issue 7, item 4: memory of a long run with results streamed to disk.

One hour simulated (``--quick``: ten minutes) of a chain of 16 BlueROVs, thrusters on, RK4 at 5 ms, outputs every
20 steps (10 Hz: 36,000 rows of 449 columns per hour), in a fresh process: its peak resident set size with
``stream_to`` against the same run keeping the rows in memory.

The peak is the child's ``VmHWM`` (``/proc/self/status``, reset when the process image is replaced), checked
against ``resource.getrusage(RUSAGE_SELF).ru_maxrss``: on Linux the latter survives fork and exec, so a child
started by a large parent (this benchmark, after the scaling section) inherits the parent's peak.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import Metric

MODULES = 16


def child(duration: float, stream: Path | None) -> dict[str, float]:
    """Run the scenario in this process and report peak RSS (MB), rows, wall time and file size."""
    from benchmarks.scenarios import DT, PWM_ON, chain
    from murkit.sim import SimOptions, Simulation

    case = chain(MODULES)
    sim = Simulation(case.morphology, case.X0, options=SimOptions(dt=DT, codegen="always", output_every=20),
                     stream_to=stream)  # fmt: skip
    for name in case.driven:
        sim.set_pwm(name, PWM_ON)
    start = time.perf_counter()
    sim.run_until(duration)
    tr = sim.trajectory()
    sim.close()
    wall = time.perf_counter() - start
    size = sum(f.stat().st_size for f in stream.iterdir()) if stream is not None else 0
    getrusage_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
    return {
        "rss_mb": peak_rss_mb(),
        "getrusage_mb": getrusage_mb,
        "rows": tr.rows,
        "wall_s": wall,
        "file_mb": size / 2**20,
    }


def peak_rss_mb() -> float:
    """Peak resident set size of this process image (``VmHWM``), MB; ``ru_maxrss`` where /proc is missing."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(duration: float, stream: bool) -> dict[str, float]:
    """Run :func:`child` in a fresh Python process."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "benchmarks.memory", "--child", "--duration", str(duration)]
        if stream:
            cmd += ["--stream", str(Path(tmp) / "run")]
        r = subprocess.run(
            cmd, capture_output=True, text=True, check=True, cwd=Path(__file__).resolve().parents[1]
        )
        return dict(json.loads(r.stdout.strip().splitlines()[-1]))


def run(quick: bool) -> list[Metric]:
    """Metrics of item 4."""
    duration = 600.0 if quick else 3600.0
    label = "10 min" if quick else "1 h"
    s = measure(duration, True)
    m = measure(duration, False)
    return [
        Metric(f"16-module chain, {label} streamed: peak RSS (MB)", s["rss_mb"], m["rss_mb"], ("<=", 500.0),
               f"VmHWM of a fresh process (getrusage: {s['getrusage_mb']:.0f} vs {m['getrusage_mb']:.0f}); "
               f"{int(s['rows'])} rows at 10 Hz, {s['file_mb']:.0f} MB of CSV; baseline: rows kept in memory"),
        Metric(f"16-module chain, {label} streamed: real-time factor", duration / s["wall_s"],
               duration / m["wall_s"], None, "including CSV formatting and writing"),
    ]  # fmt: skip


def main() -> None:
    """Entry point of the child process (``--child``)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", action="store_true")
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--stream", type=Path, default=None)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.duration, args.stream)))
    else:
        for metric in run(quick=False):
            print(metric)


if __name__ == "__main__":
    main()
