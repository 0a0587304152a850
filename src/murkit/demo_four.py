"""``murkit demo --vehicles 4``: four vehicles assemble a target morphology from scattered starts (issue 18).

The scenarios are the shipped examples, embedded so the demo needs no file: ``block`` is
``examples/docking-2x2.yaml`` (four 0.4 m square vehicles, a port on each side, into a 2×2 block: a cycle of
four pairs, the diagonal vehicles keeping 0.05 m between their hulls), ``line`` is
``examples/docking-four-line.yaml`` (four 0.46 m vehicles docking back to front, 0.1 m clearance). The
distributed MPC of spec 05 negotiates one consensus per port pair (:mod:`murkit.docking.target`); each pair
that meets the capture tolerances is latched and welded in the planar plant (:mod:`murkit.docking.weld`),
and the run stops once every pair is welded.

The result folder is a docking run's (:func:`murkit.docking.results.write_docking_results`) with the demo's
keys: ``summary.json`` carries ``formation`` (which pair captured when), ``hull_gaps`` and ``min_clearance``
(the smallest gap between the hulls of two vehicles that are not a pair), and ``report.html`` draws the
formation timeline (:mod:`murkit.report.formation`).
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit import __version__
from murkit.docking.results import write_docking_results
from murkit.docking.run import DockingResult, DockingRun
from murkit.docking.setup import DockingScenario
from murkit.errors import SolverError
from murkit.interrupt import deferred_interrupts
from murkit.results import RunFolder, module_columns, write_csv, write_json
from murkit.scenario.docking import docking_scenario_from_dict

if TYPE_CHECKING:
    from murkit.report.live import LiveServer

_MODEL = {"M_diag": [10, 10, 1], "D_diag": [30, 30, 1], "u_max": [5, 5, 1.5]}
"""Planar model of every vehicle (spec 05's Table P7 values)."""

_CONTROLLER = {
    "dt": 0.05,
    "horizon": 30,
    "rounds": 5,
    "kappa": 30,
    "gamma": 2,
    "weights": {"P": [15, 15, 15], "W": [10, 10, 10], "R": [0.01, 0.01, 0.01]},
    "cone_margin_deg": 5,
}
"""The examples' controller (the clearance is added per formation)."""

_CAPTURE = {"position_tol": 0.05, "heading_tol_deg": 5, "speed_tol": 0.05}


def _vehicle(
    position: list[float], yaw_deg: float, half: float, cameras: dict[str, Any], *, sides: bool
) -> dict[str, Any]:
    """One vehicle: ports ``half`` (m) ahead and astern (and to each side with ``sides``), a hull of that radius."""
    ports: dict[str, Any] = {
        "front": {"position": [half, 0], "facing_deg": 0},
        "back": {"position": [-half, 0], "facing_deg": 180},
    }
    if sides:
        ports["starboard"] = {"position": [0, half], "facing_deg": 90}
        ports["port"] = {"position": [0, -half], "facing_deg": -90}
    out: dict[str, Any] = {
        "model": dict(_MODEL),
        "initial": {"position": position, "yaw_deg": yaw_deg},
        "ports": ports,
        "hull_radius": half,
    }
    if cameras:
        out["cameras"] = {
            name: {"mounting_angle_deg": angle, "half_angle_deg": 40, "target": target}
            for name, (angle, target) in cameras.items()
        }
    return out


DEMO_BLOCK: dict[str, Any] = {
    "murkit": 1,
    "name": "demo-four-block",
    "description": "Four vehicles assemble a 2x2 block from scattered starts (examples/docking-2x2.yaml)",
    "vehicles": {
        "v1": _vehicle([2.0, -1.5], 0, 0.2, {}, sides=True),
        "v2": _vehicle([2.2, 1.5], 0, 0.2, {"port": (-90, "v1")}, sides=True),
        "v3": _vehicle([-1.0, -1.2], 0, 0.2, {"front": (0, "v1")}, sides=True),
        "v4": _vehicle([-0.8, 1.6], 0, 0.2, {"front": (0, "v2"), "port": (-90, "v3")}, sides=True),
    },
    "target": {
        "pairs": [["v1.starboard", "v2.port"], ["v3.starboard", "v4.port"], ["v1.back", "v3.front"],
                  ["v2.back", "v4.front"]],
        "capture": dict(_CAPTURE),
        "weld": True,
    },
    "controller": {**_CONTROLLER, "clearance": 0.05},
    "simulation": {"samples": 1800, "stop_at_capture": True},
}  # fmt: skip
"""The 2×2 block: ``examples/docking-2x2.yaml`` (docks at t = 9.8 s, all four pairs welded; measured)."""

DEMO_LINE: dict[str, Any] = {
    "murkit": 1,
    "name": "demo-four-line",
    "description": "Four vehicles assemble a line from scattered starts (examples/docking-four-line.yaml)",
    "vehicles": {
        "v1": _vehicle([4.0, 0.8], 0, 0.23, {}, sides=False),
        "v2": _vehicle([2.0, -0.6], 10, 0.23, {"front": (0, "v1")}, sides=False),
        "v3": _vehicle([0.0, 0.7], -10, 0.23, {"front": (0, "v2")}, sides=False),
        "v4": _vehicle([-2.0, -0.5], 10, 0.23, {"front": (0, "v3")}, sides=False),
    },
    "target": {
        "pairs": [["v1.back", "v2.front"], ["v2.back", "v3.front"], ["v3.back", "v4.front"]],
        "capture": dict(_CAPTURE),
        "weld": True,
    },
    "controller": {**_CONTROLLER, "clearance": 0.1},
    "simulation": {"samples": 1800, "stop_at_capture": True},
}
"""The line of four: ``examples/docking-four-line.yaml`` (docks at t = 20.65 s; measured)."""

FORMATIONS: dict[str, dict[str, Any]] = {"block": DEMO_BLOCK, "line": DEMO_LINE}
"""The target morphologies ``murkit demo --vehicles 4 --formation NAME`` assembles."""

FORMATION_TITLES: dict[str, str] = {"block": "2x2 block", "line": "line of four"}
"""What each formation is called in the console and the summary."""


@dataclass(frozen=True, kw_only=True)
class FourDemoResult:
    """What the four-vehicle demo produced.

    Parameters
    ----------
    out_dir : the result folder.
    docking : DockingResult or None
        None when the run stopped before its first sample.
    summary : dict
        ``summary.json`` as written (``formation``, ``hull_gaps``, ``min_clearance``, ``docking_time``).
    wall_time : float
        s.
    status : str
        ``"completed"`` (an interrupted or failed demo raises after writing its files).
    """

    out_dir: Path
    docking: DockingResult | None
    summary: dict[str, Any]
    wall_time: float
    status: str = "completed"

    @property
    def captured(self) -> bool:
        """Every pair of the target captured (and welded)."""
        return self.docking is not None and self.docking.docked


def four_scenario(formation: str = "block", docking_samples: int | None = None) -> DockingScenario:
    """The scenario of ``murkit demo --vehicles 4`` (``formation``: a key of :data:`FORMATIONS`).

    Parameters
    ----------
    formation : str
    docking_samples : int, optional
        Cap on the samples (quick looks); default the scenario's 1800 (90 s), stopping when every pair is
        welded.
    """
    spec = copy.deepcopy(FORMATIONS[formation])
    if docking_samples is not None:
        spec["simulation"]["samples"] = int(docking_samples)
    return docking_scenario_from_dict(spec, file=f"<murkit demo --vehicles 4 --formation {formation}>")


def run_demo_four(
    out_dir: Path,
    *,
    formation: str = "block",
    docking_samples: int | None = None,
    progress: Any = None,
    log: Any = print,
    folder: RunFolder | None = None,
    live: LiveServer | None = None,
) -> FourDemoResult:
    """Run the four-vehicle demo into an existing, empty result folder and write every file.

    Each capture is logged as it happens (``log``). A Ctrl-C / SIGTERM (``KeyboardInterrupt``) or a numerical
    fault (``SolverError``) ends the run early: the samples reached are written with ``summary.json``
    ``"status"`` ``"interrupted"`` or ``"failed"``, then the exception is raised again.

    Parameters
    ----------
    out_dir : an existing, empty folder
    formation : ``"block"`` (2×2) or ``"line"``
    docking_samples : cap on the samples (quick looks)
    progress : optional callable ``progress(phase, fraction)``
    log : where the messages go
    folder : RunFolder, optional
        The folder held by the caller (its ``"running"`` summary carries the run id).
    live : LiveServer, optional
        A started live view: the run is shown in it, paced, as the samples are made.
    """
    start = time.perf_counter()
    if folder is not None:
        folder.write_running("demo")
    else:
        write_json(out_dir / "summary.json", {"kind": "demo", "name": "demo", "status": "running"})
    scenario = four_scenario(formation, docking_samples)
    run = DockingRun(scenario)
    log(
        f"docking: {len(scenario.vehicles)} vehicles, {len(scenario.target)} port pairs "
        f"(distributed MPC, one consensus per pair, clearance {scenario.clearance:g} m)"
    )
    try:
        _step(run, progress, log, live)
    except KeyboardInterrupt as err:
        message = f"interrupted ({err.args[0] if err.args else 'SIGINT'}) at t = {run.t:.6g} s"
        log(f"  {message}; writing the results reached so far")
        with deferred_interrupts():
            _write(run, out_dir, formation, "interrupted", message, start)
        raise
    except SolverError as err:
        with deferred_interrupts():
            _write(run, out_dir, formation, "failed", str(err), start)
        raise
    with deferred_interrupts():
        return _write(run, out_dir, formation, "completed", None, start)


def _step(run: DockingRun, progress: Any, log: Any, live: LiveServer | None) -> None:
    """The samples until every pair is welded (or the cap); each capture logged when it happens."""
    scenario = run.scenario
    feed = None
    if live is not None:
        from murkit.report.live import DockingFeed

        feed = DockingFeed(live, scenario)
    seen: set[tuple[str, str]] = set()
    while not run.done:
        with deferred_interrupts():
            sample = run.step()
        for pair in scenario.target:
            t_cap = run.capture.docked_at.get(pair.between)
            if t_cap is not None and pair.between not in seen:
                seen.add(pair.between)
                log(f"  {pair.label}: captured and welded at t = {t_cap:.2f} s")
        if feed is not None:
            feed.update(run, sample)
        if progress is not None:
            progress("docking", run.index / scenario.samples)


def _write(
    run: DockingRun, out_dir: Path, formation: str, status: str, message: str | None, start: float
) -> FourDemoResult:
    """The result folder of what was reached: the docking run's files, its summary with the demo's keys."""
    result = run.result() if run.index else None
    wall = time.perf_counter() - start
    if result is None:  # stopped before the first sample
        names = run.scenario.vehicle_names()
        cols = ["t"] + [c for v in names for c in module_columns(v)]
        write_csv(out_dir / "trajectory.csv", cols, np.zeros((0, len(cols))))
        summary: dict[str, Any] = {"kind": "demo", "name": run.scenario.name, "status": status,
                                   "murkit_version": __version__, "duration": 0.0, "t_reached": 0.0,
                                   "wall_time": wall, "phases": [], "events": [], "message": message}  # fmt: skip
        write_json(out_dir / "summary.json", summary)
        return FourDemoResult(out_dir=out_dir, docking=None, summary=summary, wall_time=wall, status=status)
    write_docking_results(result, out_dir, figures=status != "interrupted", status=status)
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    t_end = float(result.t[-1])
    summary.update(
        {
            "kind": "demo",
            "demo": f"four vehicles assemble the {FORMATION_TITLES[formation]} from scattered starts",
            "formation_target": formation,
            "clearance": run.scenario.clearance,
            "murkit_version": __version__,
            "wall_time": wall,
            "phases": [
                {"name": "docking", "t0": 0.0, "t1": t_end, "plant": "planar 3-DOF, captured pairs welded"}
            ],
        }
    )
    if message:
        summary["message"] = message
    write_json(out_dir / "summary.json", summary)
    return FourDemoResult(out_dir=out_dir, docking=result, summary=summary, wall_time=wall, status=status)
