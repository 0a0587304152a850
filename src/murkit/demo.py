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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit import __version__
from murkit.assembly.controller import AssemblyController, ControllerConfig
from murkit.assembly.frame import assembly_frame
from murkit.assembly.reference import Waypoint
from murkit.assembly.summary import control_summary, write_control_csv
from murkit.backend import NUMPY
from murkit.control.docking_results import write_docking_results
from murkit.control.docking_run import DockingResult, DockingRun
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import R_from_quat, euler_from_quat, quat_from_euler
from murkit.multibody.morphology import Module, Morphology
from murkit.params.preset import Preset, load_preset
from murkit.results import MODULE_FIELDS, write_csv, write_json
from murkit.scenario.docking import docking_scenario_from_dict
from murkit.sim.simulation import SimOptions, Simulation
from murkit.sim.trajectory import Trajectory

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

    ``tracking_max`` is the largest tracking error of the assembly controller (m) after capture.
    """

    out_dir: Path
    docking: DockingResult
    trajectory: Trajectory
    captured: bool
    t_capture: float
    wall_time: float
    tracking_max: float | None = None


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


def _initial_6dof(docking: DockingResult, offsets: dict[str, np.ndarray]) -> np.ndarray:
    rows = []
    for v in ("v1", "v2"):
        N, E, psi, u, vv, r = docking.states[v][-1]
        q = quat_from_euler(0.0, 0.0, float(psi))
        R = np.asarray(R_from_quat(NUMPY, q))
        p_com = np.array([N, E, 0.0]) - R @ offsets[v]
        v_port = np.array([u, vv, 0.0])
        w = np.array([0.0, 0.0, r])
        v_com = v_port - np.cross(w, offsets[v])
        rows.append(state_vector(p_com, q, np.concatenate([v_com, w])))
    return np.array(rows)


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


def run_demo(
    out_dir: Path, *, progress: Any = None, log: Any = print, docking_samples: int | None = None
) -> DemoResult:
    """Run the whole demo into an existing, empty result folder and write every file (see module docstring).

    Parameters
    ----------
    out_dir : folder prepared with :func:`murkit.results.prepare_out_dir`
    progress : optional callable ``progress(phase, fraction)`` for a progress bar
    log : where phase messages go (``print`` by default)
    docking_samples : cap on the docking phase's samples (default: the scenario's 800, stopping at capture)
    """
    start = time.perf_counter()
    spec = {**DEMO_DOCKING, "simulation": dict(DEMO_DOCKING["simulation"])}
    if docking_samples is not None:
        spec["simulation"]["samples"] = int(docking_samples)
    scenario = docking_scenario_from_dict(spec, file="<murkit demo>")
    run = DockingRun(scenario)
    log("phase 1/4: rendezvous and docking (distributed MPC, planar plant, L = 5 rounds)")
    while not run.done:
        run.step()
        if progress is not None:
            progress("docking", run.index / scenario.samples)
    docking = run.result()
    write_docking_results(docking, _subdir(out_dir, "docking"), figures=True)
    captured = docking.docked
    t_capture = float(docking.t[-1])
    log(
        f"  {'captured' if captured else 'NOT captured (connecting at the closest approach)'} at t = "
        f"{t_capture:.2f} s after {docking.t.size - 1} samples"
    )

    preset = load_preset("bluerov-tank")
    offsets = _port_offsets(preset)
    modules = tuple(
        Module(name=v, params=preset.params, thrusters=preset.thrusters, ports=dict(preset.ports),
               size=np.asarray(preset.size, dtype=float))
        for v in ("v1", "v2")
    )  # fmt: skip
    X0 = _initial_6dof(docking, offsets)
    sim = Simulation(Morphology(modules=modules), X0, options=SimOptions(dt=DT, output_every=4))
    ports_n = [
        X0[i, 0:3] + np.asarray(R_from_quat(NUMPY, X0[i, 3:7])) @ offsets[v]
        for i, v in enumerate(("v1", "v2"))
    ]
    sim.connect("v1", "v2", point_n=0.5 * (ports_n[0] + ports_n[1]))
    log(
        "phase 2/4: docked pair as one 6-DOF morphology (bluerov-tank x 2), welded at the ports; "
        "holding station under the assembly LQR"
    )
    total = sum(d for _, d in PHASES)
    t_phase = 0.0
    phase_log = [{"name": "docking", "t0": 0.0, "t1": t_capture, "plant": "planar 3-DOF (spec 01 reduction)"}]
    controller = _pair_controller(sim)
    sim.set_controller(controller, CONTROL_PERIOD)
    for name, duration in PHASES:
        if name == "undocked":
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
            if progress is not None:
                progress(name, (t_phase + done * DT) / total)
        phase_log.append(
            {
                "name": name,
                "t0": t_capture + t_phase,
                "t1": t_capture + t_phase + duration,
                "plant": "6-DOF morphology",
            }
        )
        t_phase += duration
    traj = sim.trajectory("demo")
    cols, rows = _combined_rows(docking, offsets, traj, t_capture)
    write_csv(out_dir / "trajectory.csv", cols, rows)
    write_control_csv(out_dir / "control.csv", controller, t_offset=t_capture)
    shutil.copy(out_dir / "docking" / "bearings.csv", out_dir / "bearings.csv")
    wall = time.perf_counter() - start
    dock_summary = _load_json(out_dir / "docking" / "summary.json")
    events = [{"t": t_capture, "type": "docked", "between": ["v1", "v2"]}] if captured else []
    events += [
        {"t": e["t"] + t_capture, "type": e["type"], "between": list(e["between"])} for e in traj.events
    ]
    summary: dict[str, Any] = {
        "kind": "demo",
        "name": "demo",
        "status": "completed",
        "murkit_version": __version__,
        "duration": float(rows[-1, 0]),
        "wall_time": wall,
        "integrator": f"docking: RK4 planar plant at {scenario.controller.dt} s; morphology: rk4 at {DT} s",
        "steps": traj.steps,
        "docking_plant": "planar 3-DOF model (spec 01 reduction, M = diag(10, 10, 1), D = diag(30, 30, 1))",
        "phases": phase_log,
        "docked": captured,
        "docking_time": t_capture if captured else None,
        "max_constraint_residuals": traj.summary()["max_constraint_residuals"],
        "docking": {k: dock_summary.get(k) for k in ("docking_time", "bearings", "bit_rate", "fallbacks", "max_distance")
                    if k in dock_summary},
        "bit_rate": dock_summary.get("bit_rate"),
        "cameras": dock_summary.get("cameras", []),
        "objects": dock_summary.get("objects", {}),
        "modules": {m.name: {"size": [float(s) for s in m.size]} for m in modules},
        "connections": [],
        "events": events,
        **_shifted_control_summary(controller, sim.t, t_capture),
    }  # fmt: skip
    write_json(out_dir / "summary.json", summary)
    return DemoResult(out_dir=out_dir, docking=docking, trajectory=traj, captured=captured, t_capture=t_capture,
                      wall_time=wall, tracking_max=summary["tracking_error_max_m"])  # fmt: skip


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
