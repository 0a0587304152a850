"""Issue 17, item 5: murkit's compiled engine against MuJoCo on the same welded chains, in one run, one core.

Chains of n BlueROV-sized bodies (n in {2, 16, 64}; mass 11.4 kg, inertia diag(0.21, 0.245, 0.245) kg m^2,
0.338 m apart side by side, as ``scenarios.chain``), a constant 1 N surge force on every body, no thrusters,
RK4 at dt = 5 ms:

* **murkit**: the compiled engine (generated C, cold compile outside the timing) with the default options
  (``ConstraintOptions()``, ``method="auto"``: since session 5 the composite rigid body, one 6-DOF body per
  welded component, decision 013) and, for reference, the Udwadia–Kalaba projection asked for by name
  (``method="udwadia-kalaba"``); the preset's added mass, damping and restoring per module; a recorded sample
  every 10 steps. Also with the six thrusters of each BlueROV on (``scenarios.chain``, ``scenarios.PWM_ON``:
  murkit then also runs the T200 chain with inflow, which the MuJoCo bodies do not have), and the share of the
  thruster chain in murkit's step, ``1 - t(no thrusters) / t(thrusters on)``.
* **MuJoCo** (``mujoco.rollout``, stepped in C, one thread; the state recorded every step, its only mode): its
  ellipsoid fluid model (``fluidshape="ellipsoid"``, water density 1000 kg/m^3, viscosity 0.0009 Pa s; an
  ellipsoid per body of the preset's displaced volume 0.0115 m^3, so buoyancy and weight are as murkit's), (a)
  n free bodies held by n - 1 weld equality constraints, (b) the chain merged into one body with n geoms.

Also murkit without result rows (``output_every`` = :data:`NO_ROWS`: the step alone) and, from it, the CPU
murkit spends on one recorded row (``1/default - 1/no rows``, decision 028). Speed is CPU steps per second of
the stepping; the ratios murkit / MuJoCo are in the same run. ``python -m benchmarks.mujoco_peer [n ...]``
prints the default-vs-merged ratio measured round after round instead (:func:`interleaved`: murkit, MuJoCo and
murkit without rows in turn, so a load that moves on a shared machine moves under both); with another murkit's
``src`` first on ``PYTHONPATH`` it measures that one. Targets
(issue 17): murkit >= 1.0x MuJoCo's merged body and >= 5x MuJoCo with welds. Skipped, with a line saying so,
when ``mujoco`` is not installed (``pip install murkit[bench]``).

**Before/after column** (decision 026): with ``MURKIT_BASELINE_SRC`` set to the ``src`` folder of another
murkit (e.g. ``git archive f2d05e6 src | tar -x -C /tmp/base`` gives ``/tmp/base/src``), the thrusters-on
chain is also stepped by that murkit, in a child process of the same run (same core, same cache folder, its
own compile), interleaved with this murkit's; the table gets the ratio this / baseline and the largest
difference of the final states of the two (the same steps from the same state).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Metric, Stopwatch
from benchmarks.scenarios import DT, PWM_ON, chain
from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.sim import SimOptions, Simulation
from murkit.sim.system import ConstraintOptions

SIZES = (2, 16, 64)
#: Environment variable naming the ``src`` folder of the murkit to compare the thrusters-on chain with.
BASELINE_ENV = "MURKIT_BASELINE_SRC"
SPACING = 0.338
#: ``output_every`` of the run without result rows (the initial row only): the step alone.
NO_ROWS = 10**9
#: Semi-axes of an ellipsoid of the preset's displaced volume 0.0115 m^3 with the hull's proportions
#: (0.457 x 0.338 x 0.254 m scaled by (0.0115 / (pi/6 * 0.457 * 0.338 * 0.254))^(1/3) = 0.824), m.
SEMI_AXES = (0.188, 0.139, 0.105)
MASS, INERTIA = 11.4, (0.21, 0.245, 0.245)


def available() -> bool:
    """Whether the optional ``mujoco`` package is installed."""
    return importlib.util.find_spec("mujoco") is not None


def mjcf(n: int, merged: bool) -> str:
    """The MJCF of a chain of n bodies: welded free bodies, or one body with n geoms."""
    inertia = " ".join(str(v) for v in INERTIA)
    size = " ".join(str(v) for v in SEMI_AXES)

    def geom(i: int, name: str) -> str:
        pos = f"0 {SPACING * i if merged else 0.0} 0"
        return (
            f'<geom name="{name}" type="ellipsoid" size="{size}" pos="{pos}" mass="{MASS}" '
            'fluidshape="ellipsoid" contype="0" conaffinity="0"/>'
        )

    if merged:
        geoms = "".join(geom(i, f"g{i}") for i in range(n))
        bodies = f'<body name="chain"><freejoint name="j"/>{geoms}</body>'
        actuators = f'<motor joint="j" gear="{n} 0 0 0 0 0"/>'
        equality = ""
    else:
        bodies = "".join(
            f'<body name="b{i}" pos="0 {SPACING * i} 0"><freejoint name="j{i}"/>'
            f'<inertial pos="0 0 0" mass="{MASS}" diaginertia="{inertia}"/>{geom(i, f"g{i}")}</body>'
            for i in range(n)
        )
        actuators = "".join(f'<motor joint="j{i}" gear="1 0 0 0 0 0"/>' for i in range(n))
        equality = "<equality>" + "".join(f'<weld body1="b{i}" body2="b{i + 1}"/>' for i in range(n - 1))
        equality += "</equality>"
    return (
        '<mujoco><option timestep="0.005" integrator="RK4" density="1000" viscosity="0.0009" '
        f'gravity="0 0 -9.81"/><worldbody>{bodies}</worldbody>{equality}<actuator>{actuators}</actuator>'
        "</mujoco>"
    )


def _rollout_inputs(n: int, merged: bool, steps: int) -> tuple[Any, Any, np.ndarray, np.ndarray]:
    """MuJoCo's model and data of the chain, its initial state and the controls of a rollout, warmed up."""
    import mujoco
    from mujoco import rollout

    model = mujoco.MjModel.from_xml_string(mjcf(n, merged))
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, x0, spec)
    ctrl = np.ones((1, steps, model.nu))
    rollout.rollout(model, data, x0[None], ctrl[:, :10])  # warm-up
    return model, data, x0, ctrl


def mujoco_steps_per_s(n: int, merged: bool, steps: int, rounds: int) -> float:
    """Best CPU steps per second of ``mujoco.rollout`` (one thread) over ``rounds`` rollouts."""
    from mujoco import rollout

    model, data, x0, ctrl = _rollout_inputs(n, merged, steps)
    best = np.inf
    for _ in range(rounds):
        with Stopwatch() as sw:
            state, _ = rollout.rollout(model, data, x0[None], ctrl)
        if not np.all(np.isfinite(state)):
            raise RuntimeError(f"MuJoCo chain of {n} ({'merged' if merged else 'welds'}) diverged")
        best = min(best, sw.cpu)
    return steps / best


def murkit_chain(n: int, method: str, output_every: int = 1) -> Simulation:
    """The chain of n preset bodies (no thrusters), 1 N surge on each, compiled (cold compile done here).

    ``method`` is the ``ConstraintOptions.method``: ``"auto"`` the default (composite), ``"udwadia-kalaba"``
    the reference. A result row every ``output_every`` steps: every step by default, as ``mujoco.rollout``
    records the state of every step (murkit's row holds more: each module's pose, velocity and Euler angles,
    the weld forces and residuals).
    """
    p = load_preset("bluerov-tank").params
    mods = tuple(Module(name=f"m{i}", params=p) for i in range(n))
    X = np.array([state_vector((0.0, SPACING * i, 0.0)) for i in range(n)])
    conns = tuple(
        connection_from_poses(f"m{i}", f"m{i + 1}", X[i, :3], X[i, 3:7], X[i + 1, :3], X[i + 1, 3:7],
                              (X[i, :3] + X[i + 1, :3]) / 2)
        for i in range(n - 1)
    )  # fmt: skip
    opts = SimOptions(dt=DT, backend="compiled", codegen="always", output_every=output_every,
                      constraints=ConstraintOptions(method=method))  # fmt: skip
    sim = Simulation(Morphology(modules=mods, connections=conns), X, options=opts)
    for m in mods:
        sim.set_wrench(m.name, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sim.step(10)
    return sim


def murkit_thrust_chain(n: int) -> Simulation:
    """The benchmark chain of n BlueROVs with their thrusters at ``PWM_ON``, default options, compiled."""
    case = chain(n)
    opts = SimOptions(dt=DT, backend="compiled", codegen="always", output_every=1)
    sim = Simulation(case.morphology, case.X0, options=opts)
    for name in case.driven:
        sim.set_pwm(name, PWM_ON)
    sim.step(10)
    return sim


def murkit_steps_per_s(sim: Simulation, steps: int, rounds: int) -> float:
    """Best CPU steps per second of ``steps`` steps (result rows included) over ``rounds`` repetitions."""
    best = np.inf
    for _ in range(rounds):
        with Stopwatch() as sw:
            sim.step(steps)
            sim.trajectory()
        best = min(best, sw.cpu)
    return steps / best


def thrust_chain_speed(n: int, steps: int, rounds: int) -> tuple[float, np.ndarray]:
    """CPU steps per second of the thrusters-on chain (:func:`murkit_thrust_chain`) and its final state."""
    sim = murkit_thrust_chain(n)
    speed = murkit_steps_per_s(sim, steps, rounds)
    return speed, np.asarray(sim.X, dtype=float).copy()


def baseline_thrust_chain_speed(src: str, n: int, steps: int, rounds: int) -> tuple[float, np.ndarray]:
    """:func:`thrust_chain_speed` with the murkit of ``src`` (a child process, this process's core)."""
    root = Path(__file__).resolve().parents[1]
    code = (
        "import json; import murkit; from benchmarks.mujoco_peer import thrust_chain_speed; "
        f"s, X = thrust_chain_speed({n}, {steps}, {rounds}); "
        "print(json.dumps({'speed': s, 'X': X.ravel().tolist(), 'at': murkit.__file__}))"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, str(root)]), BASELINE_ENV: ""}
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True,
                         check=True)  # fmt: skip
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    if not str(doc["at"]).startswith(str(Path(src).resolve())):
        raise RuntimeError(f"the baseline run imported murkit from {doc['at']}, not from {src}")
    return float(doc["speed"]), np.asarray(doc["X"], dtype=float)


def _baseline_metrics(n: int, thrust: float, X: np.ndarray, steps: int, rounds: int) -> list[Metric]:
    """The before/after rows of the thrusters-on chain (empty without ``MURKIT_BASELINE_SRC``)."""
    src = os.environ.get(BASELINE_ENV)
    if not src:
        return []
    before, X_before = baseline_thrust_chain_speed(src, n, steps, rounds)
    diff = float(np.max(np.abs(X - X_before.reshape(X.shape))))
    rel = diff / float(np.max(np.abs(X_before)))
    return [
        Metric(f"chain of {n}: murkit thrusters on, this / baseline ({src})", thrust / before, None, None,
               f"{thrust:.0f} vs {before:.0f} steps/s; final states: max |dX| {diff:.3g} "
               f"({rel:.3g} relative{', bit-identical' if diff == 0.0 else ''})"),
    ]  # fmt: skip


def run(quick: bool) -> list[Metric]:
    """The peer comparison at 2, 16 and 64 modules (empty, with a printed line, without ``mujoco``)."""
    if not available():
        print("section 'mujoco': mujoco is not installed (pip install 'murkit[bench]'); skipped", flush=True)
        return []
    steps, rounds = (400, 3) if quick else (2000, 5)
    out = []
    for n in SIZES:
        default = murkit_steps_per_s(murkit_chain(n, "auto"), steps, rounds)
        sparse = murkit_steps_per_s(murkit_chain(n, "auto", output_every=10), steps, rounds)
        bare = murkit_steps_per_s(murkit_chain(n, "auto", output_every=NO_ROWS), steps, rounds)
        projection = murkit_steps_per_s(murkit_chain(n, "udwadia-kalaba"), steps, rounds)
        thrust, X_thrust = thrust_chain_speed(n, steps, rounds)
        out += _baseline_metrics(n, thrust, X_thrust, steps, rounds)
        welds = mujoco_steps_per_s(n, False, steps, rounds)
        merged = mujoco_steps_per_s(n, True, steps, rounds)
        note = (f"CPU steps/s, best of {rounds} x {steps} steps: murkit default (composite) {default:.0f}, "
                f"murkit UK projection {projection:.0f}, murkit default with thrusters {thrust:.0f}, "
                f"MuJoCo welds {welds:.0f}, MuJoCo merged {merged:.0f}")  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default: composite) vs MuJoCo merged body, steps/s", default,
                          merged, None, note))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default: composite) / MuJoCo merged", default / merged, None,
                          (">=", 1.0), "ratio in the same run, one core, both recording every step"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default: composite) / MuJoCo welds", default / welds, None,
                          (">=", 5.0), "ratio in the same run, one core, both recording every step"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default, a row every 10 steps) / MuJoCo merged",
                          sparse / merged, None, None,
                          f"{sparse:.0f} steps/s; MuJoCo still records every step (session 6's reading)"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default, no rows: the step alone) / MuJoCo merged", bare / merged,
                          None, None, f"{bare:.0f} steps/s; what recording every step leaves to the rows"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit's recording of a row, us per sample", 1e6 * (1 / default - 1 / bare),
                          None, None, "CPU per row of every step: outputs, rows, tables (1/default - 1/no rows)"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (udwadia-kalaba) / MuJoCo merged", projection / merged, None,
                          None, "the reference, asked for by name"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default, thrusters on) / MuJoCo merged", thrust / merged,
                          None, None, f"{thrust:.0f} steps/s with 6 T200 thrusters per module (MuJoCo: none)"))  # fmt: skip
        out.append(Metric(f"chain of {n}: murkit (default, thrusters on) / MuJoCo welds", thrust / welds,
                          None, None, "6 T200 thrusters per module in murkit only"))  # fmt: skip
        out.append(Metric(f"chain of {n}: thruster chain's share of murkit's step", 1.0 - thrust / default,
                          None, None, "1 - t(no thrusters) / t(thrusters on), default options"))  # fmt: skip
    return out


def interleaved(n: int, steps: int = 2000, rounds: int = 5) -> dict[str, float]:
    """murkit's default, MuJoCo's merged body and murkit without rows at n modules, round after round.

    The section's table measures murkit's rounds, then MuJoCo's, seconds apart; on a shared machine the load
    moves in between. Here each round steps murkit (``steps`` steps and ``trajectory()``, a row every step),
    then MuJoCo (one rollout of ``steps``), then murkit without rows, so both see the same load; best of
    ``rounds`` each, CPU time. Returns steps/s of the three, their ratio and the CPU of one row (us).
    """
    from mujoco import rollout

    sim, bare = murkit_chain(n, "auto"), murkit_chain(n, "auto", output_every=NO_ROWS)
    model, data, x0, ctrl = _rollout_inputs(n, True, steps)
    best = [np.inf, np.inf, np.inf]
    for _ in range(rounds):
        for j, run in enumerate((
            lambda: (sim.step(steps), sim.trajectory()),
            lambda: rollout.rollout(model, data, x0[None], ctrl),
            lambda: (bare.step(steps), bare.trajectory()),
        )):  # fmt: skip
            with Stopwatch() as sw:
                run()
            best[j] = min(best[j], sw.cpu)
    return {"murkit": steps / best[0], "mujoco_merged": steps / best[1], "murkit_no_rows": steps / best[2],
            "ratio": best[1] / best[0], "row_us": 1e6 * (best[0] - best[2]) / steps}  # fmt: skip


if __name__ == "__main__":  # python -m benchmarks.mujoco_peer [n ...]: the interleaved ratios, one line each
    import murkit

    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    for size in [int(a) for a in sys.argv[1:]] or list(SIZES):
        print(json.dumps({"n": size, "murkit_at": murkit.__file__, **interleaved(size)}), flush=True)
