"""Issue 7, item 2: scaling with the number of connections (chains of n BlueROVs) and loops (a ring).

Chains of n BlueROVs side by side, n in {2, 4, 8, 16, 32, 64}, RK4 at dt = 5 ms, thrusters on, outputs every 4
steps: the compiled path with the default options (since session 5 the composite rigid body, one 6-DOF body per
welded component, decision 013) against the NumPy Udwadia–Kalaba reference (dense constant projection,
``method="udwadia-kalaba"``) at the same n. The ring of four BlueROVs (examples/bluerov-ring.yaml: a loop,
redundant rows) must give the reference's trajectory and keep its welds.
"""

from __future__ import annotations

import time

from benchmarks.common import Metric, Stopwatch
from benchmarks.scenarios import DT, PWM_ON, Case, chain, ring
from benchmarks.sim_speed import max_difference
from murkit.sim import SimOptions, Simulation
from murkit.sim.system import ConstraintOptions

SIZES = (2, 4, 8, 16, 32, 64)


#: The reference's constraint options: the Udwadia–Kalaba projection asked for by name.
REFERENCE = ConstraintOptions(method="udwadia-kalaba")


def prepared(case: Case, backend: str) -> tuple[Simulation, float]:
    """A simulation of the case with thrusters on, and its build (+ cold compile) time in s.

    The compiled path with the default options, the NumPy reference with :data:`REFERENCE`.
    """
    start = time.perf_counter()
    c = REFERENCE if backend == "numpy" else ConstraintOptions()
    sim = Simulation(case.morphology, case.X0, options=SimOptions(dt=DT, backend=backend, codegen="always",
                                                                 output_every=4, constraints=c))  # fmt: skip
    build = time.perf_counter() - start
    for name in case.driven:
        sim.set_pwm(name, PWM_ON)
    sim.step(4)
    return sim, build


def timed(sim: Simulation, steps: int) -> tuple[float, float]:
    """CPU and wall seconds per step of ``steps`` steps, result rows included."""
    with Stopwatch() as sw:
        sim.step(steps)
        sim.trajectory()
    return sw.cpu / steps, sw.wall / steps


def run(quick: bool) -> list[Metric]:
    """Metrics of item 2: the sizes are timed in interleaved rounds (best of each), so that a load change on a
    shared machine affects all sizes alike."""
    steps, rounds = (200, 5) if quick else (500, 15)
    sims, builds = {}, {}
    for n in SIZES:
        sims[n], builds[n] = prepared(chain(n), "compiled")
    per_step = dict.fromkeys(SIZES, float("inf"))
    wall = dict.fromkeys(SIZES, float("inf"))
    for _ in range(rounds):
        for n in SIZES:
            cpu, w = timed(sims[n], steps)
            per_step[n], wall[n] = min(per_step[n], cpu), min(wall[n], w)
    ref_per_step = {}
    for n in SIZES:
        ref_steps = max(4, (40 if quick else 200) // n)
        ref_per_step[n] = timed(prepared(chain(n), "numpy")[0], ref_steps)[0]
    out = [
        Metric(f"chain of {n}: real-time factor (compiled vs NumPy)", DT / per_step[n], DT / ref_per_step[n],
               (">=", 20.0) if n == 64 else None,
               f"{steps} steps, best of {rounds} interleaved rounds; NumPy {max(4, (40 if quick else 200) // n)} "
               f"steps; wall clock {DT / wall[n]:.1f}")
        for n in SIZES
    ]  # fmt: skip
    out.append(Metric("t(64)/t(8), time per step", per_step[64] / per_step[8], ref_per_step[64] / ref_per_step[8],
                      ("<=", 10.0), f"baseline: the NumPy reference (dense projection); wall clock "
                      f"{wall[64] / wall[8]:.1f}"))  # fmt: skip
    out.append(
        Metric("chain of 64: build + cold compile (s)", builds[64], None, ("<=", 30.0), "wall clock, gcc -O1")
    )
    case = ring()
    sims = []
    for backend in ("numpy", "compiled"):
        c = REFERENCE if backend == "numpy" else ConstraintOptions()
        opts = SimOptions(dt=DT, backend=backend, codegen="always", constraints=c)
        sim = Simulation(case.morphology, case.X0, options=opts)
        for name in case.driven:
            sim.set_pwm(name, PWM_ON)
        sim.run_until(1.0 if quick else 3.0)
        sims.append(sim)
    out.append(Metric("ring of 4: max abs difference to NumPy", max_difference(*sims), None, ("<=", 1e-9),
                      "default (composite: one rigid body on the spanning tree) vs dense projection"))  # fmt: skip
    out.append(Metric("ring of 4: worst weld position residual (m)", float(sims[1].max_residuals[0]), None,
                      ("<=", 1e-9), "the composite body's welds rebuilt every step"))  # fmt: skip
    return out
