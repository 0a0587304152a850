"""Steps per second and real-time factor of a chain of n BlueROVs (RK4, dt = 5 ms), issue 3.

Run: ``.venv/bin/python benchmarks/bench_chain.py [--steps K] [--sizes 2 4 8 ...]``. Prints a Markdown table with
the compiled path and the NumPy reference measured in the same run (ratios are what matter on a noisy machine).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.sim import SimOptions, Simulation

DT = 0.005


def chain(n: int) -> tuple[Morphology, np.ndarray, dict[str, np.ndarray]]:
    preset = load_preset("bluerov-tank")
    mods = tuple(
        Module(name=f"rov{i}", params=preset.params, thrusters=preset.thrusters, ports=dict(preset.ports))
        for i in range(n)
    )
    X = np.array([state_vector((0.0, 0.338 * i, 0.0)) for i in range(n)])
    conns = tuple(
        connection_from_poses(f"rov{i}", f"rov{i + 1}", X[i, :3], X[i, 3:7], X[i + 1, :3], X[i + 1, 3:7],
                              (X[i, :3] + X[i + 1, :3]) / 2)
        for i in range(n - 1)
    )  # fmt: skip
    return Morphology(modules=mods, connections=conns), X, {}


def measure(n: int, steps: int, backend: str) -> float:
    mor, X, _ = chain(n)
    sim = Simulation(mor, X, options=SimOptions(dt=DT, backend=backend, output_every=steps))
    for i in range(n):
        sim.set_pwm(f"rov{i}", [1650, 1650, 1350, 1350, 1500, 1500])
    sim.step(5)  # warm-up
    t0 = time.perf_counter()
    sim.step(steps)
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 8, 16, 32, 64])
    ap.add_argument(
        "--numpy-up-to", type=int, default=8, help="largest n also timed with the NumPy reference"
    )
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print("| n | connections | compiled steps/s | compiled RTF | NumPy steps/s | speed-up |")
    print("| --- | --- | --- | --- | --- | --- |")
    for n in args.sizes:
        t_c = measure(n, args.steps, "compiled")
        if n <= args.numpy_up_to:
            t_n = measure(n, max(20, args.steps // 10), "numpy")
            ref = f"{1 / t_n:.0f} | {t_n / t_c:.1f}x"
        else:
            ref = "- | -"
        print(f"| {n} | {n - 1} | {1 / t_c:.0f} | {DT / t_c:.1f} | {ref} |")


if __name__ == "__main__":
    main()
