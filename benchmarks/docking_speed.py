"""Docking controller in real time (issue 7, item 3; issue 17, item 4): the default against the source-faithful one.

Scenario (stated, because Table P7 as given never docks): ``examples/docking-p7.yaml`` with the input weight
``R = diag(0.01, 0.01, 0.01)`` instead of P7's ``diag(10, 10, 10)``, for both configurations (with R = 10 the
input cost dominates the rendezvous pull and the vehicles are still 5.4 m apart after 40 s; with R = 0.01 they
move at nearly full thrust, the cones and d_max become active, and they dock). Everything else is Table P7:
N = 30, δt = 0.05 s, L = 15 rounds, κ = 30, γ = 2, the cameras, the object and d_max. The full run stops at
the capture (``simulation.stop_at_capture``) or after 800 samples; ``quick`` runs the first
:data:`QUICK_SAMPLES` samples of both (the docking time is then not reached and not compared).

* **Source-faithful** (:data:`FAITHFUL`): CasADi Opti, IPOPT with its defaults (MX graph, not expanded, no
  dual warm start), every round started from the previous sample's solution, θ as decision variables,
  projected sub-gradient updates, L = 15.
* **Default** (:data:`FAST`, the real-time configuration ``murkit dock`` runs without overrides): the same
  scenario and the same L = 15 rounds; the local problem reduced in closed form, one SQP iteration per round
  as the direct QP step (session 7: its QP with the Gauss–Newton Hessian, the states condensed out, DAQP warm-
  started, :mod:`murkit.control.condensed_step`; ``round_qp: exact`` keeps HPIPM on the exact Hessian,
  :mod:`murkit.control.qp_step`), a converged final round
  (``sqpmethod``), Nesterov's multiplier updates, and (session 7) the negotiation stopped after the round
  that follows a converged update (consensus gap ≤ ``controller.stop_gap``, multiplier steps ≤
  ``controller.stop_step``; decision 027), L = 15 the cap.
* **Baseline** (:data:`BASELINE_COMMIT`, session 7): the default configuration of af3a54a (its own
  ``CONFIGURATIONS["real-time"]``: every sample the fixed L = 15 rounds), run on a ``git archive`` of its
  ``src`` in a subprocess between two runs of today's.

Metric: the time each vehicle spends computing per sample, all L rounds included (its local solves and
multiplier updates, :attr:`murkit.docking.dmpc.AgentStep.compute_cpu_time`), as CPU time of the
process (the harness pins it to one core; wall-clock figures are in the notes); median, 95th and 99th
percentile over both vehicles' samples, the machine's load average during the runs in the note (CPU time
still grows on a loaded machine: shared caches and cores). Closed-loop results: docking time, worst cone violation up to docking (bearing beyond
the half-angle), worst excess of the distance to O_A over d_max. "At least as good" allows the solver-tolerance
noise of :data:`CONE_TOL` and :data:`DISTANCE_TOL`.

Where the time goes (:func:`tail_profile`): per vehicle, the median and 99th percentile of the final round and
of the other rounds (wall time of the local solve). :func:`qp_step_ratio` replays one vehicle's recorded
rounds through the direct QP step and through ``sqpmethod``'s one iteration, interleaved round by round in one
process, and reports the CPU ratio (the load of a shared machine cancels in the ratio) and how many plans agree.

``python benchmarks/docking_speed.py [--quick]`` prints the rows; ``python -m benchmarks --only docking`` runs
it inside the harness (``run``); ``rows(quick)`` returns plain dictionaries.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, os.environ.get("MURKIT_BENCH_SRC", str(ROOT / "src")))
from murkit.scenario.docking import CONFIGURATIONS  # noqa: E402

SCENARIO = ROOT / "examples" / "docking-p7.yaml"

COMMON = ["controller.weights.R=[0.01, 0.01, 0.01]", "simulation.stop_at_capture=true"]
"""Overrides of both configurations: the stated scenario change (R) and stopping at capture."""

FAITHFUL = list(CONFIGURATIONS["source-faithful"])
"""The source-faithful configuration (Opti, IPOPT defaults, warm start from the previous sample only)."""

FAST = list(CONFIGURATIONS["real-time"])
"""The default (real-time) configuration, named so that the benchmark measures it whatever the file sets: θ
eliminated in closed form (the exact 6-state reduction of the local problem), one SQP iteration per round
(real-time iteration: ``sqpmethod`` with HPIPM on the stage structure, expanded SX, one packed call per
solve, primal–dual warm start from the previous round and the shifted previous sample), the final round's SQP
converged (at most 4 iterations, usually 1) so the applied plan meets the hard constraints, Nesterov-accelerated
multiplier updates with gradient restart; L = 15 rounds as Table P7 at most, fewer where the negotiation
has converged (``controller.stop_gap`` / ``stop_step``, decision 027)."""

BASELINE_COMMIT = "af3a54a"
"""The integration branch before session 7: its default ran the fixed L = 15 rounds in every sample. Measured
from a ``git archive`` of its ``src`` in a subprocess, with its own real-time configuration, between two runs of
today's default (:func:`measure_at`)."""

QP_STEP_RATIO_TARGET = 0.9
"""Rounds by the direct QP step against ``sqpmethod``'s one iteration: at least 10 % less CPU per round
(session 6 measured about 0.8)."""

QUICK_SAMPLES = 30
"""Samples of the quick run (1.5 s of the scenario)."""

FULL_SAMPLES = 800
"""Samples of the full run (40 s, Table P7), cut at the capture."""

CONE_TOL = math.radians(0.01)
"""rad: cone violations closer than this count as equal (the solvers' tolerances give ~1e-6 rad)."""

DISTANCE_TOL = 1e-6
"""m: distance violations closer than this count as equal (IPOPT's interior-point tolerance ~1e-8 m)."""

MEDIAN_TARGET = 0.015
"""s: median per vehicle and sample (issue 17, item 4)."""

P95_TARGET = 0.100
"""s: 95th percentile per vehicle and sample (issue 7)."""

P99_TARGET = 0.050
"""s: 99th percentile per vehicle and sample: within the sample time δt (issue 17, item 4)."""

SPEEDUP_TARGET = 6.0
"""Median speed-up over the source-faithful configuration (issue 7)."""


def measure(overrides: list[str], samples: int) -> dict[str, Any]:
    """Run the scenario with ``overrides`` for at most ``samples`` samples; timing and closed-loop metrics.

    Returns
    -------
    dict
        ``cpu`` / ``wall``: (n_vehicles x n_samples,) per-vehicle compute time per sample, s; ``docking_time``
        (s or None); ``cone`` (rad); ``distance`` (m); ``samples``; ``failed`` solves; ``run_wall`` (s);
        ``load`` (the load average); ``rounds`` (mean negotiation rounds per sample).
    """
    from murkit.docking.run import run_docking
    from murkit.scenario.docking import load_docking_scenario

    load0 = os.getloadavg()[0]
    sc = load_docking_scenario(SCENARIO, [*COMMON, f"simulation.samples={samples}", *overrides])
    t0 = time.perf_counter()
    r = run_docking(sc)
    names = sc.vehicle_names()
    return {
        "cpu": np.concatenate([r.compute_cpu_time[v] for v in names]),
        "wall": np.concatenate([r.compute_time[v] for v in names]),
        "docking_time": r.docking_time,
        "cone": max(r.cone_violation().values(), default=0.0),
        "distance": max(r.distance_violation().values(), default=0.0),
        "samples": int(r.t.size - 1),
        "failed": int(sum(np.sum(r.failed_solves[v]) for v in names)),
        "run_wall": time.perf_counter() - t0,
        "load": 0.5 * (load0 + os.getloadavg()[0]),
        "rounds": float(np.mean(r.rounds_run)),
        "solve_times": {v: np.asarray(r.solve_times[v]) for v in names},
    }


def measure_at(commit: str, configuration: str, samples: int) -> dict[str, Any]:
    """:func:`measure` on the ``src`` of ``commit`` (``git archive`` into a temporary folder, a subprocess), with
    that commit's own ``CONFIGURATIONS[configuration]`` (an older schema may not know today's keys).

    Returns the same keys except ``solve_times`` (and ``rounds`` where that commit's result lacks
    ``rounds_run``); needs the repository's git history.
    """
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", commit, "src"], check=True, capture_output=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        env = {**os.environ, "MURKIT_BENCH_SRC": str(Path(tmp) / "src")}
        args = [sys.executable, str(Path(__file__).resolve()), "--measure-json", str(samples), configuration]
        out = subprocess.run(args, env=env, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    data = json.loads(out.strip().splitlines()[-1])
    data["cpu"], data["wall"] = np.asarray(data["cpu"]), np.asarray(data["wall"])
    return dict(data)


def _measure_json(samples: int, configuration: str) -> str:
    """:func:`measure` of ``CONFIGURATIONS[configuration]`` (of the ``src`` imported) as one JSON line (the
    subprocess of :func:`measure_at`)."""
    r = measure(list(CONFIGURATIONS[configuration]), samples)
    r.pop("solve_times")
    return json.dumps({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()})


def qp_step_ratio(samples: int, vehicle: str = "v1", round_qp: str = "exact") -> tuple[float, float, int]:
    """CPU of a round by the direct QP step over the same round by ``sqpmethod`` (one iteration), per round.

    ``round_qp``: the direct step's QP, ``"exact"`` (HPIPM on the exact Hessian, session 6) or
    ``"gauss-newton"`` (condensed, DAQP; the default since session 7, whose steps differ from ``sqpmethod``'s
    by design). The default with it runs ``samples`` samples while ``vehicle``'s rounds (not the final ones)
    are recorded; each is
    replayed from the same warm start through both, in alternating order, in one process. Returns the median
    ratio, the share of rounds whose plans agree to 1e-9 (the others: ``sqpmethod``'s line search shortened
    the step, or it took none), and the rounds compared.
    """
    from murkit.control import mpc as mpc_module
    from murkit.docking.local_solvers import StageWiseSolver
    from murkit.docking.run import run_docking
    from murkit.scenario.docking import load_docking_scenario

    sc = load_docking_scenario(
        SCENARIO, [*COMMON, f"simulation.samples={samples}", *FAST, f"controller.solver.round_qp={round_qp}"]
    )
    recorded: list[tuple[Any, ...]] = []
    solve = mpc_module.MPC.solve

    def recording(self: Any, x: Any, ps: Any = None, pg: Any = None, *, refine: bool = False) -> Any:
        if self.ocp.name == f"dmpc_{vehicle}" and not refine:
            recorded.append((self._w0.copy(), self._lam_x0.copy(), self._lam_g0.copy(), x, ps, pg))
        return solve(self, x, ps, pg, refine=refine)

    mpc_module.MPC.solve = recording  # type: ignore[method-assign, assignment]
    try:
        run_docking(sc)
    finally:
        mpc_module.MPC.solve = solve  # type: ignore[method-assign]
    sqp_sc = load_docking_scenario(
        SCENARIO, [*COMMON, *FAST, "controller.solver.options.min_step_size=1e-10"]
    )  # sqpmethod whatever round_qp says  # an option outside QP_STEP_OPTIONS (CasADi's default value) keeps the rounds on sqpmethod
    mpcs = [
        StageWiseSolver(sc, sc.vehicle(vehicle)).mpc,
        StageWiseSolver(sqp_sc, sqp_sc.vehicle(vehicle)).mpc,
    ]
    cpu = np.zeros((2, len(recorded)))
    same = 0
    for i, (w0, lx, lg, x, ps, pg) in enumerate(recorded):
        plans = [np.zeros(0), np.zeros(0)]
        for k in (0, 1) if i % 2 == 0 else (1, 0):
            m = mpcs[k]
            m._w0, m._lam_x0, m._lam_g0, m._has_guess = w0.copy(), lx.copy(), lg.copy(), True
            c0 = time.process_time()
            sol = m.solve(x, ps, pg)
            cpu[k, i] = time.process_time() - c0
            plans[k] = np.concatenate([sol.x.ravel(), sol.u.ravel()])
        same += int(np.max(np.abs(plans[0] - plans[1])) <= 1e-9)
    return float(np.median(cpu[0] / np.maximum(cpu[1], 1e-9))), same / len(recorded), len(recorded)


def tail_profile(result: dict[str, Any]) -> str:
    """Per vehicle: the final round's and the other rounds' solve time (wall, median / p99, ms; the rounds a
    sample ran, at most L) and the ratio of their medians (the wall clock grows with the machine's load; the ratio within one run much less), as
    text."""
    parts = []
    for v, st in result["solve_times"].items():
        ran = np.isfinite(st)  # rounds not run (the early stop) are NaN
        n = np.sum(ran, axis=1)
        final = 1e3 * st[np.arange(st.shape[0]), n - 1]
        other = 1e3 * st[ran & (np.arange(st.shape[1])[None, :] < (n - 1)[:, None])]
        parts.append(
            f"{v}: final round {np.median(final):.1f} / {np.percentile(final, 99):.1f} ms, other rounds "
            f"{np.median(other):.2f} / {np.percentile(other, 99):.2f} ms (wall, median / p99; final / other "
            f"{np.median(final) / np.median(other):.2f})"
        )
    return "; ".join(parts)


def rows(quick: bool) -> list[dict[str, Any]]:
    """Benchmark rows: metric, value, baseline, ratio, target (text), met, plus ``threshold`` (the target as
    ``(op, number)``, the baseline's value plus the stated noise for "<= baseline") and ``note``.

    Times are in ms, angles in degrees, distances in m, docking time in s.
    """
    samples = QUICK_SAMPLES if quick else FULL_SAMPLES
    base = measure(FAITHFUL, samples)
    fast = measure(FAST, samples)
    prev = measure_at(BASELINE_COMMIT, "real-time", samples)
    again = measure(FAST, samples)
    med_f, med_b = float(np.median(fast["cpu"])), float(np.median(base["cpu"]))
    p95_f, p95_b = float(np.percentile(fast["cpu"], 95)), float(np.percentile(base["cpu"], 95))
    p99_f, p99_b = float(np.percentile(fast["cpu"], 99)), float(np.percentile(base["cpu"], 99))
    wall = (
        f"wall clock: fast median {1e3 * np.median(fast['wall']):.1f} ms, p95 "
        f"{1e3 * np.percentile(fast['wall'], 95):.1f} ms, p99 {1e3 * np.percentile(fast['wall'], 99):.1f} ms "
        f"(the sample time's deadline is wall clock: on a dedicated core it is the CPU figure, on a shared one "
        f"the load adds to it); faithful median {1e3 * np.median(base['wall']):.0f} ms"
    )
    scope = (
        f"{'quick: first ' if quick else ''}{fast['samples']} / {base['samples']} samples (fast / faithful)"
    )
    out: list[dict[str, Any]] = [
        {
            "metric": "docking P7 (R=0.01): median compute per vehicle and sample, ms",
            "value": 1e3 * med_f,
            "baseline": 1e3 * med_b,
            "ratio": med_f / med_b,
            "target": f"<= {1e3 * MEDIAN_TARGET:.0f}",
            "threshold": ("<=", 1e3 * MEDIAN_TARGET),
            "met": med_f <= MEDIAN_TARGET,
            "note": f"CPU time of each agent's rounds (at most 15; solves + multiplier updates); {fast['rounds']:.2f} "
            f"rounds per sample; {scope}; {wall}",
        },
        {
            "metric": "docking P7 (R=0.01): p95 compute per vehicle and sample, ms",
            "value": 1e3 * p95_f,
            "baseline": 1e3 * p95_b,
            "ratio": p95_f / p95_b,
            "target": f"<= {1e3 * P95_TARGET:.0f}",
            "threshold": ("<=", 1e3 * P95_TARGET),
            "met": p95_f <= P95_TARGET,
            "note": "95th percentile over both vehicles' samples",
        },
        {
            "metric": "docking P7 (R=0.01): p99 compute per vehicle and sample, ms",
            "value": 1e3 * p99_f,
            "baseline": 1e3 * p99_b,
            "ratio": p99_f / p99_b,
            "target": f"<= {1e3 * P99_TARGET:.0f}",
            "threshold": ("<=", 1e3 * P99_TARGET),
            "met": p99_f <= P99_TARGET,
            "note": f"99th percentile; load average during the runs {fast['load']:.1f} / {base['load']:.1f} "
            f"(default / faithful) on {os.cpu_count()} cores; where the time goes: {tail_profile(fast)}",
        },
        {
            "metric": "docking P7 (R=0.01): speed-up of the median over source-faithful",
            "value": med_b / med_f,
            "baseline": 1.0,
            "ratio": med_b / med_f,
            "target": f">= {SPEEDUP_TARGET:.0f}",
            "threshold": (">=", SPEEDUP_TARGET),
            "met": med_b / med_f >= SPEEDUP_TARGET,
            "note": "faithful: Opti + IPOPT defaults, warm start from the previous sample only, L = 15",
        },
    ]
    out += _against_baseline(fast, prev, again)
    return out + _closed_loop_rows(fast, base, quick)


def _closed_loop_rows(fast: dict[str, Any], base: dict[str, Any], quick: bool) -> list[dict[str, Any]]:
    """Rows of the closed loop (docking time unless ``quick``, cone and distance) against the source-faithful."""
    out: list[dict[str, Any]] = []
    d_f, d_b = fast["docking_time"], base["docking_time"]
    if not quick:
        out.append(
            {
                "metric": "docking P7 (R=0.01): docking time, s",
                "value": math.nan if d_f is None else d_f,
                "baseline": math.nan if d_b is None else d_b,
                "ratio": (d_f / d_b) if (d_f is not None and d_b) else math.nan,
                "target": "<= baseline",
                "threshold": ("<=", math.inf if d_b is None else d_b + 1e-9),
                "met": d_f is not None and (d_b is None or d_f <= d_b + 1e-9),
                "note": "capture: dock points within 5 cm, headings within 5 deg, relative speed below 5 cm/s",
            }
        )
    out += [
        {
            "metric": "docking P7 (R=0.01): worst cone violation up to docking, deg",
            "value": math.degrees(fast["cone"]),
            "baseline": math.degrees(base["cone"]),
            "ratio": fast["cone"] / base["cone"] if base["cone"] > 0 else math.nan,
            "target": "<= baseline",
            "threshold": ("<=", math.degrees(base["cone"] + CONE_TOL)),
            "met": fast["cone"] <= base["cone"] + CONE_TOL,
            "note": f"bearing beyond the 25 deg half-angle, all cameras; equal within {math.degrees(CONE_TOL)} deg",
        },
        {
            "metric": "docking P7 (R=0.01): worst distance violation (|p_OA - p_1| - d_max), m",
            "value": fast["distance"],
            "baseline": base["distance"],
            "ratio": fast["distance"] / base["distance"] if base["distance"] > 0 else math.nan,
            "target": "<= baseline",
            "threshold": ("<=", base["distance"] + DISTANCE_TOL),
            "met": fast["distance"] <= base["distance"] + DISTANCE_TOL,
            "note": f"equal within {DISTANCE_TOL} m; failed solves fast {fast['failed']}, faithful {base['failed']}",
        },
    ]
    return out


def _against_baseline(
    fast: dict[str, Any], prev: dict[str, Any], again: dict[str, Any]
) -> list[dict[str, Any]]:
    """Rows of the default against :data:`BASELINE_COMMIT`'s default (measured between two runs of today's,
    whose pooled samples are compared) and of the round's solver (:func:`qp_step_ratio`)."""
    pooled = np.concatenate([fast["cpu"], again["cpu"]])
    out: list[dict[str, Any]] = []
    for label, q in (("median", 50.0), ("p95", 95.0), ("p99", 99.0)):
        value, before = float(np.percentile(pooled, q)), float(np.percentile(prev["cpu"], q))
        out.append(
            {
                "metric": f"docking P7 (R=0.01): {label} compute per vehicle and sample against {BASELINE_COMMIT}, ms",
                "value": 1e3 * value,
                "baseline": 1e3 * before,
                "ratio": value / before,
                "target": "<= baseline",
                "threshold": ("<=", 1e3 * before),
                "met": value <= before,
                "note": f"baseline: {BASELINE_COMMIT}'s default (git archive of its src, a subprocess) between two "
                f"runs of today's, load {fast['load']:.1f} / {prev['load']:.1f} / {again['load']:.1f}; docking "
                f"time {prev['docking_time']} / {fast['docking_time']} s, worst cone "
                f"{math.degrees(prev['cone']):.5g} / {math.degrees(fast['cone']):.5g} deg, d_max excess "
                f"{prev['distance']:.3g} / {fast['distance']:.3g} m, failed solves {prev['failed']} / "
                f"{fast['failed']}, rounds per sample {prev.get('rounds', 15.0):.2f} / {fast['rounds']:.2f} "
                "(baseline / today)",
            }
        )
    for round_qp in ("exact", "gauss-newton"):
        out.append(_round_ratio_row(round_qp))
    return out


def _round_ratio_row(round_qp: str) -> dict[str, Any]:
    """The row of :func:`qp_step_ratio` for one ``round_qp``."""
    ratio, same, n_rounds = qp_step_ratio(QUICK_SAMPLES, round_qp=round_qp)
    return {
        "metric": f"docking P7 (R=0.01): CPU per round, direct QP step ({round_qp}) / sqpmethod's one iteration",
        "value": ratio,
        "baseline": 1.0,
        "ratio": ratio,
        "target": f"<= {QP_STEP_RATIO_TARGET}",
        "threshold": ("<=", QP_STEP_RATIO_TARGET),
        "met": ratio <= QP_STEP_RATIO_TARGET,
        "note": f"median over {n_rounds} recorded rounds of v1 (first {QUICK_SAMPLES} samples), each solved by "
        f"both from the same warm start, interleaved; plans equal to 1e-9 in {100 * same:.1f} % of them"
        + (" (the Gauss-Newton steps differ from sqpmethod's by design)" if round_qp != "exact" else ""),
    }


def run(quick: bool) -> list[Any]:
    """The rows as :class:`benchmarks.common.Metric` for ``python -m benchmarks``."""
    from benchmarks.common import Metric

    return [
        Metric(
            name=row["metric"],
            value=float(row["value"]),
            baseline=float(row["baseline"]),
            target=row["threshold"],
            note=row["note"],
        )
        for row in rows(quick)
    ]


def _print(table: list[dict[str, Any]]) -> None:
    print("| metric | value | baseline | ratio | target | met |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in table:
        print(
            f"| {r['metric']} | {r['value']:.4g} | {r['baseline']:.4g} | {r['ratio']:.3g} | {r['target']} | "
            f"{'yes' if r['met'] else 'NO'} |"
        )
    for r in table:
        print(f"- {r['metric']}: {r['note']}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--measure-json"]:
        print(_measure_json(int(sys.argv[2]), sys.argv[3]))
    else:
        _print(rows("--quick" in sys.argv[1:]))
