"""Issue 9, item 4: one hour simulated of the two-BlueROV + bracket morphology under constant thrust.

The morphology of ``examples/bluerov-pair-straight.yaml`` with its surge command held from t = 0 (t1, t2 at
1700 us, t3, t4 at 1300 us on both vehicles), RK4 at 5 ms in generated C, outputs every 4 steps (50 Hz: 180,000
rows per hour), streamed to disk, energy accounting on (:mod:`murkit.sim.energy`), in a fresh process
(``--quick``: ten minutes). Reported: the worst weld residuals (position, angle), the worst quaternion norm error
(in memory at every recorded block and recomputed from the CSV), the energy balance error (absolute and
relative to the thruster work), the peak resident set size and how much the resident set grew from the end of
the first tenth of the run to the end (flat memory: rows stream to disk), wall time and real-time factor.

Run: ``python -m benchmarks.longrun [--quick]`` (or add ``longrun`` to the sections of ``python -m benchmarks``;
``run(quick)`` returns the metrics).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import Metric, table

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "bluerov-pair-straight.yaml"
SURGE_PWM = [1700, 1700, 1300, 1300, 1500, 1500]
CSV_CHUNK_ROWS = 20_000


def rss_mb(field: str = "VmRSS") -> float:
    """Resident set size (``VmRSS``) or its peak (``VmHWM``) of this process, MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return float(line.split()[1]) / 1024.0
    return float("nan")


def csv_quaternion_error(path: Path, names: tuple[str, ...]) -> float:
    """Largest abs(norm(q) - 1) over every row and module of a streamed trajectory.csv (read in chunks)."""
    import numpy as np

    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
        cols = [[header.index(f"{n}.q{c}") for c in "wxyz"] for n in names]
        worst = 0.0
        while True:
            lines = [fh.readline() for _ in range(CSV_CHUNK_ROWS)]
            lines = [ln for ln in lines if ln.endswith("\n")]
            if not lines:
                return worst
            block = np.genfromtxt(lines, delimiter=",", dtype=float, ndmin=2)
            for c in cols:
                worst = max(worst, float(np.abs(np.linalg.norm(block[:, c], axis=1) - 1.0).max()))


def child(duration: float, folder: Path) -> dict[str, float]:
    """Run the hour (or ``duration`` s) in this process; returns the figures."""
    import numpy as np

    from murkit.scenario.morphology import load_scenario
    from murkit.sim import SimOptions, Simulation

    sc = load_scenario(EXAMPLE)
    opts = SimOptions(dt=sc.options.dt, output_every=sc.options.output_every, energy=True, codegen="always")
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, options=opts, stream_to=folder)
    for name in ("port_rov", "starboard_rov"):
        sim.set_pwm(name, SURGE_PWM)
    start = time.perf_counter()
    rss_tenth = float("nan")
    quat_mem = 0.0
    blocks = 20
    for k in range(1, blocks + 1):
        sim.run_until(duration * k / blocks)
        quat_mem = max(quat_mem, float(np.abs(np.linalg.norm(sim.X[:, 3:7], axis=1) - 1.0).max()))
        if k == blocks // 10:
            rss_tenth = rss_mb()
    wall = time.perf_counter() - start
    e = sim.energy()
    tr = sim.trajectory()
    sim.close()
    rss_end, peak = rss_mb(), rss_mb("VmHWM")
    size = sum(f.stat().st_size for f in folder.iterdir())
    return {
        "duration_s": duration,
        "wall_s": wall,
        "rows": tr.rows,
        "file_mb": size / 2**20,
        "peak_rss_mb": peak,
        "rss_tenth_mb": rss_tenth,
        "rss_end_mb": rss_end,
        "residual_m": tr.max_residuals[0],
        "residual_rad": tr.max_residuals[1],
        "quat_error_memory": quat_mem,
        "quat_error_csv": csv_quaternion_error(folder / "trajectory.csv", sim.names),
        "thruster_work_J": float(e.thruster_work.sum()),
        "dissipated_J": float(e.dissipated.sum()),
        "stored_change_J": e.change,
        "energy_error_J": e.error,
        "energy_relative_error": e.relative_error,
        "distance_m": float(np.linalg.norm(sim.X[0, 0:3] - sc.X0[0, 0:3])),
    }


def measure(duration: float) -> dict[str, float]:
    """Run :func:`child` in a fresh Python process (its peak RSS is its own)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "benchmarks.longrun", "--child", "--duration", str(duration),
               "--folder", str(Path(tmp) / "run")]  # fmt: skip
        r = subprocess.run(
            cmd, capture_output=True, text=True, check=True, cwd=Path(__file__).resolve().parents[1]
        )
        return dict(json.loads(r.stdout.strip().splitlines()[-1]))


def run(quick: bool) -> list[Metric]:
    """Metrics of item 4."""
    duration = 600.0 if quick else 3600.0
    label = "10 min" if quick else "1 h"
    m = measure(duration)
    pair = f"BlueROV pair + bracket, {label} under thrust"
    return [
        Metric(f"{pair}: max weld residual (m)", m["residual_m"], None, ("<=", 1e-9),
               f"drift projection every step; angle {m['residual_rad']:.1e} rad"),
        Metric(f"{pair}: max abs(norm(q) - 1)", m["quat_error_memory"], None, ("<=", 1e-12),
               f"in memory; from the CSV (10 significant digits): {m['quat_error_csv']:.1e}"),
        Metric(f"{pair}: energy balance error / thruster work", m["energy_relative_error"], None, ("<=", 1e-8),
               f"error {m['energy_error_J']:.2e} J of {m['thruster_work_J']:.4g} J thruster work, "
               f"{m['dissipated_J']:.4g} J dissipated, {m['stored_change_J']:+.4g} J stored"),
        Metric(f"{pair}: peak RSS (MB)", m["peak_rss_mb"], m["rss_tenth_mb"], ("<=", 500.0),
               f"VmHWM of a fresh process; baseline: RSS after the first tenth; RSS at the end "
               f"{m['rss_end_mb']:.0f} MB; {int(m['rows'])} rows, {m['file_mb']:.0f} MB of CSV streamed"),
        Metric(f"{pair}: real-time factor", m["duration_s"] / m["wall_s"], None, None,
               f"{m['wall_s']:.1f} s wall, including CSV formatting and writing; {m['distance_m']:.0f} m travelled"),
    ]  # fmt: skip


def main() -> None:
    """Entry point: the table (``--quick`` for ten minutes), or the child process (``--child``)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--folder", type=Path, default=None)
    args = ap.parse_args()
    if args.child:
        assert args.folder is not None
        print(json.dumps(child(args.duration, args.folder)))
    else:
        print(table(run(quick=args.quick)))


if __name__ == "__main__":
    main()
