"""The result folder of a docking run (spec 00, "Result folder"; issue 5, item 9).

Files: ``trajectory.csv`` (spec 00 columns; planar vehicles fill N, E, yaw, u, v, r and zero the rest),
``bearings.csv`` (bearing and limits per camera), ``inputs.csv`` (applied X, Y, N per vehicle),
``multipliers.csv`` (multiplier summaries and consensus gap per sample), ``solver.csv`` (solve time per
vehicle and round, failed solves, fallbacks, bits per round, time split), ``summary.json`` and the two figures
``trajectories.png`` and ``bearings.png``.

While the run goes on, :class:`DockingStream` appends every sample's rows of ``trajectory.csv``,
``bearings.csv`` and ``inputs.csv`` (whole rows, the three files at the same sample), so a run killed with
SIGKILL keeps the samples it finished; :func:`write_docking_results` then replaces them with the full tables.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from murkit.docking.clearance import hull_gaps
from murkit.docking.model import NTHETA, NX
from murkit.docking.run import DockingResult, DockingRun, DockingSample
from murkit.docking.setup import DockingScenario
from murkit.docking.target import consensus_links, consensus_slots
from murkit.results import RowStream, module_columns, write_csv, write_json

STREAMED_FILES = ("trajectory.csv", "bearings.csv", "inputs.csv")
"""Tables of a docking run appended sample by sample while it runs."""


def _bearing_columns(sc: DockingScenario) -> list[str]:
    cols = ["t"]
    for v, cam in sc.cameras():
        key = f"{v.name}.{cam.name}"
        cols += [f"{key}.bearing", f"{key}.limit_lo", f"{key}.limit_hi"]
    return cols


def _input_columns(sc: DockingScenario) -> list[str]:
    return ["t"] + [f"{v}.{f}" for v in sc.vehicle_names() for f in ("X", "Y", "N")]


class DockingStream:
    """Appends each sample's rows to ``trajectory.csv``, ``bearings.csv`` and ``inputs.csv`` as the run goes.

    Parameters
    ----------
    out : the result folder (the three files must not exist yet)
    scenario : DockingScenario
    """

    def __init__(self, out: str | os.PathLike[str], scenario: DockingScenario) -> None:
        self.scenario = scenario
        folder = Path(out)
        names = scenario.vehicle_names()
        headers = (
            ["t"] + [c for v in names for c in module_columns(v)],
            _bearing_columns(scenario),
            _input_columns(scenario),
        )
        self._streams: list[RowStream] = []
        try:
            for name, cols in zip(STREAMED_FILES, headers, strict=True):
                self._streams.append(RowStream(folder / name, cols))
        except BaseException:
            self.close()
            raise

    def append(self, run: DockingRun, sample: DockingSample) -> None:
        """Write the rows of the sample just run (``run.step()``'s result)."""
        sc = self.scenario
        names = sc.vehicle_names()
        modules = run.last_module_states
        traj = [sample.t, *(x for v in names for x in modules[v])]
        bear: list[float] = [sample.t]
        for v, cam in sc.cameras():
            bear += [sample.bearings[f"{v.name}.{cam.name}"], -cam.half_angle, cam.half_angle]
        inputs = [sample.t, *(x for v in names for x in sample.inputs[v])]
        for stream, row in zip(self._streams, (traj, bear, inputs), strict=True):
            stream.append(np.asarray(row, dtype=float).reshape(1, -1))

    def close(self) -> None:
        """Close the files (they stay until :func:`write_docking_results` replaces them)."""
        for stream in self._streams:
            stream.close()


def _quantiles(a: np.ndarray) -> dict[str, float]:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"median": math.nan, "p95": math.nan, "max": math.nan, "mean": math.nan}
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(np.max(a)),
        "mean": float(np.mean(a)),
    }


def timing_summary(result: DockingResult) -> dict[str, Any]:
    """Time per sample split into local solves, message exchange and multiplier updates, s, against δt.

    ``vehicle_compute_cpu`` / ``_wall``: what each vehicle spent computing per sample, all rounds (its solves
    and multiplier updates), over both vehicles' samples (issue 7's metric). ``parallel_solve`` is the solve
    time the sample would take with every vehicle on its own computer: per round the slowest vehicle, summed
    over the rounds.
    """
    per_vehicle = np.stack([result.solve_times[v] for v in result.scenario.vehicle_names()], axis=0)
    # fmax: the slowest vehicle of a round, NaN (not a warning) for a round no vehicle ran (the early stop)
    parallel = np.nansum(np.fmax.reduce(per_vehicle, axis=0), axis=1) if per_vehicle.size else np.zeros(0)
    per_vehicle_sample = np.nansum(per_vehicle, axis=2).ravel() if per_vehicle.size else np.zeros(0)
    names = result.scenario.vehicle_names()
    empty = np.zeros(0)
    compute = np.concatenate([result.compute_cpu_time.get(v, empty) for v in names])
    compute_wall = np.concatenate([result.compute_time.get(v, empty) for v in names])
    s = result.scenario.controller
    return {
        "budget_dt": s.dt,
        "solver": s.solver,
        "multiplier_update": s.multiplier_update,
        "consensus": s.consensus,
        "vehicle_compute_cpu": _quantiles(compute),
        "vehicle_compute_wall": _quantiles(compute_wall),
        "rounds_run": _quantiles(result.rounds_run),
        "sample": _quantiles(result.time_sample),
        "local_solves": _quantiles(result.time_solve),
        "message_exchange": _quantiles(result.time_exchange),
        "multiplier_updates": _quantiles(result.time_update),
        "parallel_solve": _quantiles(parallel),
        "per_vehicle_per_sample": _quantiles(per_vehicle_sample),
        "per_solve": _quantiles(per_vehicle.ravel()),
    }


def _bearing_summary(
    result: DockingResult, cones: dict[str, float], cones_after: dict[str, float]
) -> dict[str, Any]:
    """The ``bearings`` entry of ``summary.json``: per camera, its bearing range, limit and cone violations.

    Parameters
    ----------
    result : DockingResult
    cones, cones_after : dict of camera key to float
        Largest cone violations over the run and after docking (``result.cone_violation``), rad.

    Returns
    -------
    dict of ``"vehicle.camera"`` to dict
        ``min`` and ``max`` of the finite bearings (None when there are none), rad.
    """
    bearings: dict[str, Any] = {}
    for v, cam in result.scenario.cameras():
        key = f"{v.name}.{cam.name}"
        b = result.bearings[key]
        finite = b[np.isfinite(b)]
        bearings[key] = {
            "min": float(np.min(finite)) if finite.size else None,
            "max": float(np.max(finite)) if finite.size else None,
            "limit": cam.half_angle,
            "max_violation": cones[key],
            "max_violation_after_docking": cones_after[key],
        }
    return bearings


def _distance_summary(result: DockingResult, dist_viol: dict[str, float]) -> dict[str, Any]:
    """The ``distance_to_object`` entry of ``summary.json``: per distance limit, the largest distance.

    Parameters
    ----------
    result : DockingResult
    dist_viol : dict of ``"vehicle.target"`` to float
        Largest violation of each limit (``result.distance_violation``), m.

    Returns
    -------
    dict of ``"vehicle.target"`` to dict
    """
    distances: dict[str, Any] = {}
    for v in result.scenario.vehicles:
        for lim in v.distance_limits:
            key = f"{v.name}.{lim.target}"
            distances[key] = {
                "max": float(np.max(result.distances[key])),
                "d_max": lim.d_max,
                "max_violation": dist_viol[key],
            }
    return distances


def bit_rate_per_direction(result: DockingResult) -> dict[str, float]:
    """Bits each vehicle sends over each directed link per second of simulated time, bit/s.

    Every round each vehicle broadcasts one message to every neighbour, so the direction ``a->b`` carries a's
    messages: the bits a's controller reported sending (``result.bits_by_sender``). A controller that reports
    only the total per round (``result.bits_per_round``) has it split among the senders in proportion to
    their message sizes, ``(N+1)(6 + 3 S_a)`` numbers (S_a: a's consensus slots), exact when every vehicle
    sends the same layout every round.

    Parameters
    ----------
    result : DockingResult

    Returns
    -------
    dict ``"a->b"`` -> float
        Mean bit rate of the direction over the run, bit/s (0 for a run without samples).
    """
    sc = result.scenario
    bits = result.bits_per_round
    n = bits.shape[0] if bits.ndim == 2 else 0
    duration = n * sc.controller.dt
    if result.bits_by_sender:
        sent = {v: float(np.sum(b)) for v, b in result.bits_by_sender.items()}
    else:
        total = float(np.sum(bits)) if bits.size else 0.0
        size = {v: NX + NTHETA * len(consensus_slots(sc, v)) for v in sc.vehicle_names()}
        weight = sum(size.values())
        sent = {v: total * size[v] / weight for v in size}
    out: dict[str, float] = {}
    for a, b in sc.links:
        for s, r in ((a, b), (b, a)):
            out[f"{s}->{r}"] = sent.get(s, 0.0) / duration if duration > 0.0 else 0.0
    return out


def docking_summary(result: DockingResult, *, status: str = "completed") -> dict[str, Any]:
    """Build the ``summary.json`` document of a docking run (spec 00 keys plus the report keys).

    Parameters
    ----------
    result : DockingResult
    status : str
        ``"completed"`` (the run reached its last sample or capture) or ``"interrupted"`` (Ctrl-C or SIGTERM:
        the samples up to ``t_reached`` are kept).
    """
    sc = result.scenario
    cones = result.cone_violation()
    cones_after = result.cone_violation(after_docking=True)
    dist_viol = result.distance_violation()
    bearings = _bearing_summary(result, cones, cones_after)
    distances = _distance_summary(result, dist_viol)
    fallbacks = {v: int(np.count_nonzero(result.fallbacks[v])) for v in sc.vehicle_names()}
    failed = {v: int(np.sum(result.failed_solves[v])) for v in sc.vehicle_names()}
    rejected = {v: int(np.sum(result.rejected_messages.get(v, 0))) for v in sc.vehicle_names()}
    bits_round = result.bits_per_round
    per_direction = bit_rate_per_direction(result)
    docking_time = result.docking_time
    events = [
        {"t": t, "type": "docked", "between": list(pair)}
        for pair, t in sorted(result.docked_at.items(), key=lambda p: p[1])
    ]
    return {
        "kind": "dock",
        "status": status,
        "t_reached": float(result.t[-1]),
        "name": sc.name,
        "scenario": sc.source,
        "controller": result.controller,
        "duration": float(result.t[-1]),
        "dt": sc.controller.dt,
        "steps": int(result.t.size - 1),
        "integrator": f"{sc.controller.tableau.name} (plant: rk4, {sc.plant_substeps} sub-step(s)/sample)",
        "wall_time": result.wall_time,
        "rounds": sc.controller.rounds if result.controller == "distributed" else 1,
        "horizon": sc.controller.horizon,
        "docked": result.docked,
        "docking_time": docking_time if docking_time is not None else "not docked",
        "docking": [{"between": list(pair), "t": t} for pair, t in result.docked_at.items()],
        "bearings": bearings,
        "max_cone_violation": max(cones.values(), default=0.0),
        "max_cone_violation_after_docking": max(
            result.cone_violation(after_docking=True).values(), default=0.0
        ),
        "distance_to_object": distances,
        "max_distance_violation": max(dist_viol.values(), default=0.0),
        "final_distance": {
            f"{a}-{b}": float(np.hypot(*(result.states[a][-1, 0:2] - result.states[b][-1, 0:2])))
            for a, b in sc.links
        },
        "bit_rate": result.bit_rate(),
        "bit_rate_per_direction": per_direction,
        "max_bit_rate_per_direction": max(per_direction.values(), default=0.0),
        "bits_per_round": float(np.median(np.sum(bits_round, axis=1) / max(bits_round.shape[1], 1)))
        if bits_round.size
        else 0.0,
        "fallbacks": int(sum(fallbacks.values())),
        "fallbacks_by_vehicle": fallbacks,
        "failed_solves": int(sum(failed.values())),
        "failed_solves_by_vehicle": failed,
        "failed_solve_statuses": {v: dict(result.failure_statuses.get(v, {})) for v in sc.vehicle_names()},
        "rejected_messages": int(sum(rejected.values())),
        "rejected_messages_by_vehicle": rejected,
        "timing": timing_summary(result),
        "cameras": [
            {
                "vehicle": v.name,
                "name": cam.name,
                "mounting_angle": cam.mounting_angle,
                "half_angle": cam.half_angle,
                "target": cam.target,
            }
            for v, cam in sc.cameras()
        ],
        "objects": {k: [float(p[0]), float(p[1])] for k, p in sc.objects.items()},
        "modules": {v.name: {"size": [float(s) for s in v.size]} for v in sc.vehicles},
        "connections": [],
        "events": events,
        **formation_summary(result),
    }


def formation_summary(result: DockingResult) -> dict[str, Any]:
    """The ``formation`` entries of ``summary.json`` for a target morphology (issue 18), else nothing.

    ``formation``: which pair captured (and welded) when, in time order, with pairs not captured last
    (``t`` null); ``hull_gaps``: per two vehicles with hulls, the smallest gap between the hulls over the
    run, m (negative: overlap); ``min_clearance``: the smallest such gap between vehicles that are not a pair.
    """
    sc = result.scenario
    out: dict[str, Any] = {}
    if sc.target:
        rows = [
            {
                "t": result.docked_at.get(pair.between),
                "pair": pair.label,
                "between": list(pair.between),
                "ports": [pair.a_port, pair.b_port],
                "welded": sc.weld and pair.between in result.docked_at,
            }
            for pair in sc.target
        ]
        out["formation"] = sorted(rows, key=lambda r: (r["t"] is None, r["t"] or 0.0))
    gaps = hull_gaps(sc, result.states)
    if gaps:
        out["hull_gaps"] = {k: float(np.min(g)) for k, g in gaps.items()}
        free = [float(np.min(g)) for k, g in gaps.items() if sc.pair_of(*k.split("~")) is None]
        out["min_clearance"] = min(free) if free else None
    return out


def write_docking_results(
    result: DockingResult, out_dir: str | os.PathLike[str], *, figures: bool = True, status: str = "completed"
) -> Path:
    """Write a docking run's result folder (the folder must exist; see ``murkit.results.prepare_out_dir``).

    Every file is written atomically (a temporary file renamed into place), ``summary.json`` last.

    Parameters
    ----------
    result : DockingResult
    out_dir : existing folder
    figures : bool
        Also draw the two PNG figures.
    status : str
        ``summary.json``'s ``status`` (see :func:`docking_summary`).

    Returns
    -------
    Path of the folder.
    """
    out = Path(out_dir)
    sc = result.scenario
    names = sc.vehicle_names()
    t = result.t
    n = t.size - 1

    cols = ["t"] + [c for v in names for c in module_columns(v)]
    write_csv(out / "trajectory.csv", cols, np.column_stack([t] + [result.module_states[v] for v in names]))

    bdata = [t]
    for v, cam in sc.cameras():
        key = f"{v.name}.{cam.name}"
        bdata += [result.bearings[key], np.full(t.size, -cam.half_angle), np.full(t.size, cam.half_angle)]
    write_csv(out / "bearings.csv", _bearing_columns(sc), np.column_stack(bdata))

    inputs = np.column_stack([t[:n]] + [result.inputs[v] for v in names])
    write_csv(out / "inputs.csv", _input_columns(sc), inputs)

    edges = consensus_links(sc)
    gaps = [
        np.max(
            np.abs(
                result.consensus[e.tail][:, 3 * e.tail_slot : 3 * e.tail_slot + 3]
                - result.consensus[e.head][:, 3 * e.head_slot : 3 * e.head_slot + 3]
            ),
            axis=1,
        )
        if n
        else np.zeros(0)
        for e in edges
    ]
    mcols = ["t"] + list(result.multiplier_columns) + [f"{e.tail}-{e.head}.consensus_gap" for e in edges]
    mdata = np.column_stack([t[:n], result.multipliers.reshape(n, -1), *[g.reshape(n, 1) for g in gaps]])
    write_csv(out / "multipliers.csv", mcols, mdata)

    rounds = result.bits_per_round.shape[1] if result.bits_per_round.ndim == 2 else 0
    scols = ["t"]
    sdata: list[np.ndarray] = [t[:n]]
    for name in names:
        st = result.solve_times[name]
        scols += [f"{name}.solve_time.r{r}" for r in range(st.shape[1])]
        sdata.append(st)
        scols += [
            f"{name}.failed_solves",
            f"{name}.fallback",
            f"{name}.compute_time",
            f"{name}.compute_cpu_time",
            f"{name}.rejected_messages",
        ]
        sdata += [result.failed_solves[name].reshape(n, 1), result.fallbacks[name].reshape(n, 1)]
        for series in (result.compute_time, result.compute_cpu_time):
            sdata.append(np.asarray(series.get(name, np.full(n, np.nan)), dtype=float).reshape(n, 1))
        sdata.append(np.asarray(result.rejected_messages.get(name, np.zeros(n)), dtype=float).reshape(n, 1))
    scols += [f"bits.r{r}" for r in range(rounds)]
    sdata.append(result.bits_per_round.reshape(n, rounds))
    scols += ["time_solve", "time_exchange", "time_update", "time_sample", "rounds_run"]
    sdata += [result.time_solve, result.time_exchange, result.time_update, result.time_sample]
    sdata.append(result.rounds_run if result.rounds_run.size == n else np.full(n, np.nan))
    write_csv(out / "solver.csv", scols, np.column_stack([np.asarray(a).reshape(n, -1) for a in sdata]))

    write_json(out / "summary.json", docking_summary(result, status=status))
    if figures:
        write_docking_figures(result, out)
    return out


def write_docking_figures(result: DockingResult, out_dir: str | os.PathLike[str]) -> None:
    """The PNG figures of a docking run: trajectories, bearings and, with a target morphology, the formation.

    Parameters
    ----------
    result : DockingResult
    out_dir : path
        The run's folder (exists).
    """
    from murkit.docking.figures import plot_bearings, plot_formation, plot_trajectories

    out = Path(out_dir)
    plot_trajectories(result, out / "trajectories.png")
    plot_bearings(result, out / "bearings.png")
    if result.scenario.target:
        plot_formation(result, out / "formation.png")
