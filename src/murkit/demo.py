"""The main job, ``murkit demo``: rendezvous and docking, then the docked pair as one 6-DOF morphology.

Timeline (one continuous clock):

1. **Docking** (planar plant, spec 05): two BlueROV-like vehicles start at Table P7's states and rendezvous under
   the distributed MPC while keeping each other (and v1 the inspected object) in view. The planar state of
   each vehicle is its docking port (v1's port side, v2's starboard side), so consensus brings the ports together.
2. **Capture**: when the capture tolerances hold, both vehicles become full 6-DOF ``bluerov-tank`` modules at
   the captured poses (CoM = port point minus the port offset) and are welded at the midpoint of their ports:
   the velocities are projected onto the new connection (spec 02: impulsive, momentum conserving).
3. **Hold**: the docked pair holds station at the capture pose under the assembly controller
   (:class:`murkit.assembly.controller.AssemblyController`: LQR with integral action on the composite model
   generated from the welded morphology, QP allocation over all twelve thrusters, 20 Hz).
4. **Waypoints**: the same controller flies the pair 2 m ahead while turning 90 deg to port, then holds the
   last waypoint.
5. **Undock**: the connection is broken; the controller rebuilds itself for the two single vehicles (bumpless:
   integrators and pose errors carried over) and each holds station.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit import __version__
from murkit.assembly.controller import AssemblyController, ControllerConfig
from murkit.assembly.frame import assembly_frame
from murkit.assembly.reference import Waypoint
from murkit.assembly.summary import control_summary, write_control_csv
from murkit.backend import NUMPY
from murkit.docking.results import write_docking_results
from murkit.docking.run import DockingResult, DockingRun
from murkit.dynamics.fossen import state_vector
from murkit.errors import SolverError
from murkit.interrupt import deferred_interrupts
from murkit.kinematics.rotations import R_from_quat, euler_from_quat, quat_from_euler
from murkit.multibody.morphology import Module, Morphology
from murkit.params.preset import Preset, load_preset
from murkit.results import MODULE_FIELDS, RunFolder, write_csv, write_json
from murkit.scenario.docking import docking_scenario_from_dict
from murkit.sim.simulation import SimOptions, Simulation
from murkit.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from murkit.report.live import LiveServer

#: Docking phase: Table P7 of spec 06 with fewer negotiation rounds (5 instead of 15) and a small input weight
#: R = 0.01 (with P7's R = 10 the input cost swamps the pull to the rendezvous point and the vehicles close only
#: ~0.4 m in 40 s: measured, see the issue-5 note), stopping at capture.
DEMO_DOCKING: dict[str, Any] = {
    "murkit": 1,
    "name": "demo-docking",
    "description": "Table P7 (spec 06) with L = 5 rounds and R = 0.01, stopping at capture",
    "vehicles": {
        "v1": {
            "model": {"M_diag": [10, 10, 1], "D_diag": [30, 30, 1], "u_max": [5, 5, 1.5]},
            "initial": {"position": [4, 3], "yaw": -0.2, "velocity": [0, 0, 0]},
            "cameras": {
                "front": {"mounting_angle_deg": 0, "half_angle_deg": 25, "target": "O_A"},
                "port": {"mounting_angle_deg": -90, "half_angle_deg": 25, "target": "v2"},
            },
            "distance_limits": [{"object": "O_A", "d_max": 3.0}],
            "size": [0.457, 0.338, 0.254],
        },
        "v2": {
            "model": {"M_diag": [10, 10, 1], "D_diag": [30, 30, 1], "u_max": [5, 5, 1.5]},
            "initial": {"position": [1, -2], "yaw": -0.58, "velocity": [0, 0, 0]},
            "cameras": {"starboard": {"mounting_angle_deg": 90, "half_angle_deg": 25, "target": "v1"}},
            "size": [0.457, 0.338, 0.254],
        },
    },
    "objects": {"O_A": [6.1, 3.0]},
    "links": [["v1", "v2"]],
    "controller": {
        "dt": 0.05,
        "horizon": 30,
        "rounds": 5,
        "kappa": 30,
        "gamma": 2,
        "weights": {"P": [15, 15, 15], "W": [10, 10, 10], "R": [0.01, 0.01, 0.01]},
        "discretisation": "rk4",
        "cone_margin_deg": 0,
        "solver": {"name": "ipopt", "expand": True, "warm_start": True, "max_iter": 200},
    },
    "capture": [{"between": ["v1", "v2"], "position_tol": 0.05, "heading_tol_deg": 5, "speed_tol": 0.05}],
    "simulation": {"samples": 800, "plant_substeps": 1, "stop_at_capture": True},
}

#: Which port of each vehicle docks (v2 is on v1's port side: v1's port camera looks at it).
DOCKING_PORTS = {"v1": "port", "v2": "starboard"}

#: Morphology phases after capture: (name, duration s).
PHASES: tuple[tuple[str, float], ...] = (("hold", 8.0), ("waypoints", 16.0), ("undocked", 6.0))

#: Waypoint leg of the docked pair, in the pair's heading frame at capture: ahead (m), to port (m), turn (rad).
WAYPOINT_LEG = (2.0, 0.0, -np.pi / 2)
#: Cruise speed (m/s) and heading rate (rad/s) along the leg.
CRUISE_SPEED = 0.25
YAW_RATE = np.radians(10.0)
CONTROL_PERIOD = 0.05
DT = 0.005


@dataclass(frozen=True, kw_only=True)
class DemoResult:
    """What the demo produced: result folder, docking result, morphology trajectory, controller tracking.

    ``tracking_max`` is the largest tracking error of the assembly controller (m) after capture; ``status`` is
    ``"completed"`` (an interrupted or failed demo raises after writing its files).
    """

    out_dir: Path
    docking: DockingResult | None
    trajectory: Trajectory
    captured: bool
    t_capture: float
    wall_time: float
    tracking_max: float | None = None
    status: str = "completed"


def _port_offsets(preset: Preset) -> dict[str, np.ndarray]:
    return {v: np.asarray(preset.ports[p].position, dtype=float) for v, p in DOCKING_PORTS.items()}


def _com_fields(module_states: np.ndarray, r_port_b: np.ndarray) -> np.ndarray:
    """Docking-phase rows (port point) moved to the CoM: ``p_com = p_port - R(psi) r_port`` (planar)."""
    out = module_states.copy()
    ix, iy, iyaw = MODULE_FIELDS.index("x"), MODULE_FIELDS.index("y"), MODULE_FIELDS.index("yaw")
    c, s = np.cos(out[:, iyaw]), np.sin(out[:, iyaw])
    out[:, ix] -= c * r_port_b[0] - s * r_port_b[1]
    out[:, iy] -= s * r_port_b[0] + c * r_port_b[1]
    return out


def _initial_6dof(docking: DockingResult, offsets: dict[str, np.ndarray]) -> tuple[np.ndarray, float]:
    """The pair's 6-DOF states at the end of the docking phase, and how far v2 was moved to dock (m).

    Captured, each vehicle starts where the planar plant left it (ports within the capture tolerance). Not
    captured (a docking phase capped by ``--docking-samples``), v2 is placed at the docked pose beside v1 (its
    port on v1's, the same heading and port velocity), since a weld needs contact (``murkit.sim.weld_reach``);
    the distance it was moved is returned and reported.
    """
    final = {v: docking.states[v][-1] for v in ("v1", "v2")}
    moved = 0.0
    if not docking.docked:
        moved = float(np.hypot(*(final["v2"][0:2] - final["v1"][0:2])))
        final["v2"] = final["v1"]
    rows = []
    for v in ("v1", "v2"):
        N, E, psi, u, vv, r = final[v]
        q = quat_from_euler(0.0, 0.0, float(psi))
        R = np.asarray(R_from_quat(NUMPY, q))
        p_com = np.array([N, E, 0.0]) - R @ offsets[v]
        v_port = np.array([u, vv, 0.0])
        w = np.array([0.0, 0.0, r])
        v_com = v_port - np.cross(w, offsets[v])
        rows.append(state_vector(p_com, q, np.concatenate([v_com, w])))
    return np.array(rows), moved


def _pair_controller(sim: Simulation) -> AssemblyController:
    """The assembly controller for the demo: hold the capture pose, then the waypoint leg (module docstring)."""
    X = np.array([sim.state(n) for n in sim.names])
    frame = assembly_frame(sim.system.morphology, X, sim.names, reference="v1")
    p0, q0 = frame.pose(X)
    yaw0 = float(np.asarray(euler_from_quat(NUMPY, q0))[2])
    ahead, side, turn = WAYPOINT_LEG
    c, s = np.cos(yaw0), np.sin(yaw0)
    p1 = p0 + np.array([c * ahead - s * side, s * ahead + c * side, 0.0])
    hold = PHASES[0][1]
    config = ControllerConfig(
        period=CONTROL_PERIOD,
        reference="v1",
        waypoints=(Waypoint(position=p0, yaw=yaw0, hold=hold), Waypoint(position=p1, yaw=yaw0 + turn)),
        speed=CRUISE_SPEED,
        yaw_rate=YAW_RATE,
    )
    return AssemblyController(config)


def _combined_rows(
    docking: DockingResult, offsets: dict[str, np.ndarray], traj: Trajectory, t0: float
) -> tuple[list[str], np.ndarray]:
    names = ("v1", "v2")
    cols = traj.columns()
    n_dock = docking.t.size
    dock_block = np.full((n_dock, len(cols)), np.nan)
    dock_block[:, 0] = docking.t
    for k, v in enumerate(names):
        fields = _com_fields(docking.module_states[v], offsets[v])
        dock_block[:, 1 + 16 * k : 1 + 16 * (k + 1)] = fields
    morph = traj.data.copy()
    morph[:, 0] += t0
    # the last docking row and the first morphology row share the capture instant: keep the morphology one
    return cols, np.vstack([dock_block[:-1], morph])


@dataclass
class _Progress:
    """What the demo has produced so far (filled phase by phase; written whatever the outcome)."""

    run: DockingRun
    docking: DockingResult | None = None
    offsets: dict[str, np.ndarray] | None = None
    modules: tuple[Module, ...] = ()
    sim: Simulation | None = None
    controller: AssemblyController | None = None
    t_capture: float = 0.0
    moved_to_dock: float = 0.0
    phase_log: list[dict[str, Any]] = field(default_factory=list)

    @property
    def t_reached(self) -> float:
        """Time reached on the demo's clock, s."""
        if self.sim is not None:
            return self.t_capture + self.sim.t
        return self.run.t


def run_demo(
    out_dir: Path,
    *,
    progress: Any = None,
    log: Any = print,
    docking_samples: int | None = None,
    folder: RunFolder | None = None,
    live: LiveServer | None = None,
) -> DemoResult:
    """Run the whole demo into an existing, empty result folder and write every file (see module docstring).

    A Ctrl-C / SIGTERM (``KeyboardInterrupt``) or a numerical fault (``SolverError``) ends the demo early: the
    files are written for what was reached (complete rows, ``summary.json`` with ``"status"`` ``"interrupted"``
    or ``"failed"``, ``"t_reached"`` and the message), then the exception is raised again.

    Parameters
    ----------
    out_dir : an existing, empty folder (see :class:`murkit.results.RunFolder`)
    progress : optional callable ``progress(phase, fraction)`` for a progress bar
    log : where phase messages go (``print`` by default)
    docking_samples : cap on the docking phase's samples (default: the scenario's 800, stopping at capture)
    folder : RunFolder, optional
        The folder held by the caller (``murkit demo``): its ``"running"`` summary carries the run id.
    live : LiveServer, optional
        A started live view (``murkit demo --live``): the run is shown in it, paced, as the rows are made.
    """
    start = time.perf_counter()
    if folder is not None:
        folder.write_running("demo")
    else:
        write_json(out_dir / "summary.json", {"kind": "demo", "name": "demo", "status": "running"})
    spec = {**DEMO_DOCKING, "simulation": dict(DEMO_DOCKING["simulation"])}
    if docking_samples is not None:
        spec["simulation"]["samples"] = int(docking_samples)
    scenario = docking_scenario_from_dict(spec, file="<murkit demo>")
    state = _Progress(run=DockingRun(scenario))
    status, message = "completed", None
    try:
        _docking_phase(state, progress, log, live)
        _morphology_phases(state, progress, log, live)
    except KeyboardInterrupt as err:
        status = "interrupted"
        message = f"interrupted ({err.args[0] if err.args else 'SIGINT'}) at t = {state.t_reached:.6g} s"
        log(f"  {message}; writing the results reached so far")
        with deferred_interrupts():
            _write_results(state, out_dir, status, message, start)
        raise
    except SolverError as err:
        status, message = "failed", str(err)
        with deferred_interrupts():
            _write_results(state, out_dir, status, message, start)
        raise
    with deferred_interrupts():
        return _write_results(state, out_dir, status, message, start)


def _docking_phase(state: _Progress, progress: Any, log: Any, live: LiveServer | None = None) -> None:
    """Phase 1: the distributed MPC until capture (or the sample cap); each sample is never cut by a signal."""
    run = state.run
    scenario = run.scenario
    log("phase 1/4: rendezvous and docking (distributed MPC, planar plant, L = 5 rounds)")
    feed = None
    if live is not None:  # shown as trajectory.csv holds it: the port points moved to the centres of mass
        from murkit.report.live import DockingFeed

        offsets = _port_offsets(load_preset("bluerov-tank"))
        feed = DockingFeed(live, scenario, lambda v, f: _com_fields(np.asarray(f)[None], offsets[v])[0])
    while not run.done:
        with deferred_interrupts():
            sample = run.step()
        if feed is not None:
            feed.update(run, sample)
        if progress is not None:
            progress("docking", run.index / scenario.samples)
    state.docking = docking = run.result()
    state.t_capture = float(docking.t[-1])
    log(
        f"  {'captured' if docking.docked else 'NOT captured (docking phase capped)'} at t = "
        f"{state.t_capture:.2f} s after {docking.t.size - 1} samples"
    )


def _morphology_phases(state: _Progress, progress: Any, log: Any, live: LiveServer | None = None) -> None:
    """Phases 2-4: the welded pair under the assembly controller, the waypoint leg, the undock."""
    docking = state.docking
    assert docking is not None
    preset = load_preset("bluerov-tank")
    offsets = state.offsets = _port_offsets(preset)
    state.modules = modules = tuple(Module.from_preset(preset, v) for v in ("v1", "v2"))
    X0, state.moved_to_dock = _initial_6dof(docking, offsets)
    if not docking.docked:
        log(
            f"  quick look: v2 placed at the docked pose beside v1 (moved {state.moved_to_dock:.2f} m) so that the "
            "later phases can be shown; a run to capture needs the full docking phase"
        )
    t_capture = state.t_capture
    observer = live.observer(("v1", "v2"), t_offset=t_capture) if live is not None else None
    sim = Simulation(
        Morphology(modules=modules), X0, options=SimOptions(dt=DT, output_every=4), observer=observer
    )
    feed = None
    if live is not None:
        from murkit.report.live import SimulationFeed, morphology_scene

        live.show(morphology_scene(sim.system.morphology))
        feed = SimulationFeed(live, sim, t_offset=t_capture)
    ports_n = [
        X0[i, 0:3] + np.asarray(R_from_quat(NUMPY, X0[i, 3:7])) @ offsets[v]
        for i, v in enumerate(("v1", "v2"))
    ]
    sim.connect("v1", "v2", point_n=0.5 * (ports_n[0] + ports_n[1]))
    total = sum(d for _, d in PHASES)
    t_phase = 0.0
    state.phase_log = [
        {"name": "docking", "t0": 0.0, "t1": t_capture, "plant": "planar 3-DOF (spec 01 reduction)"}
    ]
    controller = _pair_controller(sim)
    sim.set_controller(controller, CONTROL_PERIOD)
    state.sim, state.controller = sim, controller
    for name, duration in PHASES:
        entry = {
            "name": name,
            "t0": t_capture + t_phase,
            "t1": t_capture + t_phase,
            "plant": "6-DOF morphology",
        }
        state.phase_log.append(entry)
        if name == "hold":
            log(
                "phase 2/4: docked pair as one 6-DOF morphology (bluerov-tank x 2), welded at the ports; "
                "holding station under the assembly LQR"
            )
        elif name == "undocked":
            sim.disconnect("v1", "v2")
            log("phase 4/4: undocked; the controller rebuilds for two vehicles, each holds station")
        elif name == "waypoints":
            log("phase 3/4: waypoint leg (2 m ahead, 90 deg turn) under the same controller")
        steps = round(duration / DT)
        done = 0
        while done < steps:
            k = min(100, steps - done)
            sim.step(k)
            done += k
            entry["t1"] = t_capture + sim.t
            if feed is not None:
                feed.update()
            if progress is not None:
                progress(name, (t_phase + done * DT) / total)
        t_phase += duration


def _docking_rows(docking: DockingResult, offsets: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """The docking phase's rows alone (the demo stopped before the weld), CoM fields."""
    cols = ["t"] + [f"{v}.{f}" for v in ("v1", "v2") for f in MODULE_FIELDS]
    blocks = [docking.t[:, None]] + [_com_fields(docking.module_states[v], offsets[v]) for v in ("v1", "v2")]
    return cols, np.hstack(blocks)


def _write_results(
    state: _Progress, out_dir: Path, status: str, message: str | None, start: float
) -> DemoResult:
    """Write the result folder for what was reached (every phase done, or up to an interruption or fault)."""
    if state.docking is None and state.run.index == 0:
        return _write_nothing_reached(state, out_dir, status, message, start)
    figures = status != "interrupted"  # after Ctrl-C, leave quickly: the data are what matters
    docking = state.docking if state.docking is not None else state.run.result()
    scenario = state.run.scenario
    dock_error = _write_docking(docking, out_dir, figures=figures, strict=status == "completed")
    offsets = state.offsets if state.offsets is not None else _port_offsets(load_preset("bluerov-tank"))
    sim, controller = state.sim, state.controller
    t_capture = float(docking.t[-1]) if state.docking is not None else state.t_capture
    captured = docking.docked
    traj = sim.trajectory("demo") if sim is not None else None
    if traj is not None:
        cols, rows = _combined_rows(docking, offsets, traj, t_capture)
    else:
        cols, rows = _docking_rows(docking, offsets)
    write_csv(out_dir / "trajectory.csv", cols, rows)
    if controller is not None:
        write_control_csv(out_dir / "control.csv", controller, t_offset=t_capture)
    if dock_error is None:
        shutil.copy(out_dir / "docking" / "bearings.csv", out_dir / "bearings.csv")
    wall = time.perf_counter() - start
    dock_summary = _load_json(out_dir / "docking" / "summary.json") if dock_error is None else {}
    events = [{"t": t_capture, "type": "docked", "between": ["v1", "v2"]}] if captured else []
    if traj is not None:
        events += [
            {"t": e["t"] + t_capture, "type": e["type"], "between": list(e["between"])} for e in traj.events
        ]
    phase_log = state.phase_log or [
        {
            "name": "docking",
            "t0": 0.0,
            "t1": float(docking.t[-1]),
            "plant": "planar 3-DOF (spec 01 reduction)",
        }
    ]
    summary: dict[str, Any] = {
        "kind": "demo",
        "name": "demo",
        "status": status,
        "murkit_version": __version__,
        "duration": float(rows[-1, 0]) if rows.shape[0] else 0.0,
        "t_reached": state.t_reached,
        "wall_time": wall,
        "integrator": f"docking: RK4 planar plant at {scenario.controller.dt} s; morphology: rk4 at {DT} s",
        "steps": traj.steps if traj is not None else 0,
        "docking_plant": "planar 3-DOF model (spec 01 reduction, M = diag(10, 10, 1), D = diag(30, 30, 1))",
        "phases": phase_log,
        "docked": captured,
        "docking_time": t_capture if captured else None,
        "moved_to_dock_m": None if captured or state.sim is None else state.moved_to_dock,
        "max_constraint_residuals": traj.summary()["max_constraint_residuals"] if traj is not None else None,
        "docking": {k: dock_summary.get(k) for k in ("docking_time", "bearings", "bit_rate", "fallbacks", "max_distance")
                    if k in dock_summary},
        "bit_rate": dock_summary.get("bit_rate"),
        "cameras": dock_summary.get("cameras", []),
        "objects": dock_summary.get("objects", {}),
        "modules": {m.name: {"size": [float(s) for s in m.size]} for m in state.modules}
        or {v: {"size": list(DEMO_DOCKING["vehicles"][v]["size"])} for v in ("v1", "v2")},
        "connections": [],
        "events": events,
    }  # fmt: skip
    if message:
        summary["message"] = message
    if dock_error is not None:
        summary["docking_results_error"] = dock_error
    if sim is not None and sim.fault is not None:
        summary["fault"] = {**sim.fault.to_dict(), "t": sim.fault.t + t_capture}
    if controller is not None and sim is not None:
        summary.update(_shifted_control_summary(controller, sim.t, t_capture))
    write_json(out_dir / "summary.json", summary)
    tracking = summary.get("tracking_error_max_m")
    empty = traj if traj is not None else _empty_trajectory()
    return DemoResult(out_dir=out_dir, docking=docking, trajectory=empty, captured=captured, t_capture=t_capture,
                      wall_time=wall, tracking_max=tracking, status=status)  # fmt: skip


def _write_docking(docking: DockingResult, out_dir: Path, *, figures: bool, strict: bool) -> str | None:
    """Write the docking sub-folder; after an interruption or a fault its failure is reported, not raised.

    The top-level files of an ended run matter more than the sub-folder: a writer's error there must not lose
    them. Returns None, or the error as text.
    """
    try:
        write_docking_results(docking, _subdir(out_dir, "docking"), figures=figures)
    except Exception as err:  # reported in the summary of a run that ended early
        if strict:
            raise
        return f"{type(err).__name__}: {err}"
    return None


def _write_nothing_reached(
    state: _Progress, out_dir: Path, status: str, message: str | None, start: float
) -> DemoResult:
    """Stopped before the first docking sample: a header-only trajectory and the summary saying so."""
    cols = ["t"] + [f"{v}.{f}" for v in ("v1", "v2") for f in MODULE_FIELDS]
    write_csv(out_dir / "trajectory.csv", cols, np.zeros((0, len(cols))))
    summary: dict[str, Any] = {"kind": "demo", "name": "demo", "status": status, "murkit_version": __version__,
                               "duration": 0.0, "t_reached": 0.0, "wall_time": time.perf_counter() - start,
                               "phases": [], "events": [], "message": message}  # fmt: skip
    write_json(out_dir / "summary.json", summary)
    return DemoResult(out_dir=out_dir, docking=None, trajectory=_empty_trajectory(), captured=False,
                      t_capture=0.0, wall_time=summary["wall_time"], status=status)  # fmt: skip


def _empty_trajectory() -> Trajectory:
    """A trajectory of no rows (the demo stopped before the morphology phase)."""
    return Trajectory(name="demo", module_names=(), thruster_counts=(), data=np.zeros((0, 1)),
                      residuals=np.zeros((0, 5)), constraint_forces=np.zeros((0, 1)), events=(),
                      max_residuals=(0.0, 0.0, 0.0, 0.0), wall_time=0.0, steps=0, dt=DT, integrator="rk4", rows=0)  # fmt: skip


def _shifted_control_summary(controller: AssemblyController, t_end: float, t0: float) -> dict[str, Any]:
    """The controller's summary keys on the demo's clock (morphology time + capture time)."""
    out = control_summary(controller, t_end)
    ctl = out["control"]
    ctl["rebuilds"] = [{**r, "t": r["t"] + t0} for r in ctl["rebuilds"]]
    ctl["tracking"]["window"] = [w + t0 for w in ctl["tracking"]["window"]]
    return out


def _subdir(out: Path, name: str) -> Path:
    sub = out / name
    sub.mkdir(parents=True, exist_ok=True)
    return sub


def _load_json(path: Path) -> dict[str, Any]:
    import json

    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data
