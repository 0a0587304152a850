"""Result folders for the report tests, written from a known analytic motion (fixtures: conftest.py).

Two modules circle the origin at the same angular rate ``OMEGA``: A on radius ``RADIUS_A``, B on
``RADIUS_A + GAP`` (always radially outside A), both heading along the circle (yaw = angle + pi/2) at
depth ``DEPTH``. B also rolls, ``phi(t) = ROLL_AMP sin(t)``. The analytic body velocities are
``u = radius * OMEGA``, ``v = w = 0`` and ``[p, q, r] = [phi_dot, OMEGA sin(phi), OMEGA cos(phi)]``
(Rx(phi)^T applied to the NED yaw rate). A connection A–B is made at ``T_CONNECT`` and broken at
``T_DISCONNECT``; A carries a camera looking to port (``MOUNTING``) whose target B stays dead ahead of it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from murkit.kinematics.rotations import quat_from_euler
from murkit.results import MODULE_FIELDS

RADIUS_A = 2.0  # m
GAP = 0.5  # m, radial distance from A to B
OMEGA = 0.4  # rad/s
DEPTH = 1.5  # m (NED z, down)
ROLL_AMP = 0.3  # rad, B's roll amplitude
DURATION = 8.0  # s
DT = 0.01  # s
T_CONNECT = 2.0  # s
T_DISCONNECT = 6.0  # s
POINT_A = (0.0, -0.25, 0.0)  # A's port side, body frame (B lies to A's port: the motion is about +D)
POINT_B = (0.0, 0.25, 0.0)
SIZE = (0.6, 0.4, 0.3)  # m
HALF_ANGLE = 0.6  # rad
MOUNTING = -math.pi / 2  # rad: the camera looks to port, where B is


def analytic_states(
    t: np.ndarray, origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> dict[str, np.ndarray]:
    """Per module an (N, 16) block in MODULE_FIELDS order; the circles' centre at ``origin`` (NED, m)."""
    theta = OMEGA * t
    psi = theta + math.pi / 2
    out = {}
    for name, radius, roll in (
        ("A", RADIUS_A, np.zeros_like(t)),
        ("B", RADIUS_A + GAP, ROLL_AMP * np.sin(t)),
    ):
        roll_rate = ROLL_AMP * np.cos(t) if name == "B" else np.zeros_like(t)
        q = np.array([quat_from_euler(float(r), 0.0, float(y)) for r, y in zip(roll, psi, strict=True)])
        block = np.column_stack(
            [
                origin[0] + radius * np.cos(theta),
                origin[1] + radius * np.sin(theta),
                np.full_like(t, origin[2] + DEPTH),
                q,
                roll,
                np.zeros_like(t),
                np.arctan2(np.sin(psi), np.cos(psi)),
                np.full_like(t, radius * OMEGA),
                np.zeros_like(t),
                np.zeros_like(t),
                roll_rate,
                OMEGA * np.sin(roll),
                OMEGA * np.cos(roll),
            ]
        )
        out[name] = block
    return out


def bearing_of_b_from_a(t: np.ndarray) -> np.ndarray:
    """Bearing of B relative to A's camera axis, rad, wrapped to (-pi, pi]."""
    st = analytic_states(t)
    rel = st["B"][:, 0:2] - st["A"][:, 0:2]
    b = np.arctan2(rel[:, 1], rel[:, 0]) - (st["A"][:, 9] + MOUNTING)
    return np.arctan2(np.sin(b), np.cos(b))


def write_table(path: Path, header: list[str], rows: np.ndarray) -> None:
    lines = [",".join(header)] + [",".join(f"{v:.12g}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_circle_result(
    folder: Path,
    *,
    duration: float = DURATION,
    dt: float = DT,
    thrusters: bool = True,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Path:
    """Write trajectory.csv, summary.json and bearings.csv of the two-circle motion into ``folder``.

    ``origin`` (NED, m) moves the circles' centre; the buoy stays at North = East = 0.
    """
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, duration + dt / 2, dt)
    states = analytic_states(t, origin)
    header = ["t"]
    cols = [t[:, None]]
    for name, block in states.items():
        header += [f"{name}.{f}" for f in MODULE_FIELDS]
        cols.append(block)
        if thrusters:
            header += [f"{name}.pwm0", f"{name}.pwm1", f"{name}.thrust0", f"{name}.thrust1"]
            cols.append(
                np.column_stack(
                    [1500 + 100 * np.sin(t), 1500 - 100 * np.sin(t), 5 * np.sin(t), -5 * np.sin(t)]
                )
            )
    write_table(folder / "trajectory.csv", header, np.hstack(cols))
    summary = {
        "name": "two-circles",
        "kind": "dock",
        "duration": duration,
        "modules": {"A": {"size": list(SIZE)}, "B": {"size": list(SIZE)}},
        "connections": [],
        "events": [
            {"t": T_DISCONNECT, "type": "disconnect", "between": ["A", "B"]},
            {
                "t": T_CONNECT,
                "type": "connect",
                "between": ["A", "B"],
                "point_A": list(POINT_A),
                "point_B": list(POINT_B),
            },
            {"t": T_CONNECT, "type": "docked", "between": ["A", "B"]},
        ],
        "cameras": [
            {
                "vehicle": "A",
                "name": "front",
                "mounting_angle": MOUNTING,
                "half_angle": HALF_ANGLE,
                "target": "B",
            }
        ],
        "objects": {"buoy": [0.0, 0.0]},
    }
    (folder / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    bearing = bearing_of_b_from_a(t)
    write_table(
        folder / "bearings.csv",
        ["t", "A.front.bearing", "A.front.limit_lo", "A.front.limit_hi"],
        np.column_stack([t, bearing, np.full_like(t, -HALF_ANGLE), np.full_like(t, HALF_ANGLE)]),
    )
    return folder


TRANSIT_SPEED = 2.0  # m/s, surge of the transit fixture
TRANSIT_DURATION = 100.0  # s: 200 m, some 400 hull lengths
TRANSIT_SPACING = 1.2  # m, East offset of B from A
TRANSIT_SIZE = (0.457, 0.338, 0.254)  # m, the BlueROV2 frame of the presets


def write_transit_result(folder: Path, *, dt: float = 0.1) -> Path:
    """Two modules side by side (B ``TRANSIT_SPACING`` East of A) heading North at ``TRANSIT_SPEED`` from
    (N, E, D) = (0, 0, 2): trajectory.csv and summary.json of a straight 200 m transit, yaw 0, level."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, TRANSIT_DURATION + dt / 2, dt)
    zero, one = np.zeros_like(t), np.ones_like(t)
    header, cols = ["t"], [t[:, None]]
    for name, east in (("A", 0.0), ("B", TRANSIT_SPACING)):
        header += [f"{name}.{f}" for f in MODULE_FIELDS]
        pose = [TRANSIT_SPEED * t, east * one, 2.0 * one, one, zero, zero, zero]
        velocity = [TRANSIT_SPEED * one, zero, zero, zero, zero, zero]
        cols.append(np.column_stack([*pose, zero, zero, zero, *velocity]))
    write_table(folder / "trajectory.csv", header, np.hstack(cols))
    summary = {
        "name": "transit",
        "kind": "simulate",
        "duration": TRANSIT_DURATION,
        "modules": {"A": {"size": list(TRANSIT_SIZE)}, "B": {"size": list(TRANSIT_SIZE)}},
    }
    (folder / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return folder


def write_sweep_result(folder: Path) -> Path:
    """A sweep folder with only bands.csv and metrics.csv (percentiles of a known Gaussian spread)."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.linspace(0.0, 5.0, 51)
    mean = np.sin(t)
    sigma = 0.1 + 0.02 * t
    z95 = 1.6448536269514722  # standard normal 95th percentile
    write_table(
        folder / "bands.csv",
        ["t", "A.x.p05", "A.x.p50", "A.x.p95"],
        np.column_stack([t, mean - z95 * sigma, mean, mean + z95 * sigma]),
    )
    rng = np.random.default_rng(1)
    write_table(
        folder / "metrics.csv",
        ["sample", "docking_time", "max_bearing"],
        np.column_stack([np.arange(40), rng.normal(10.0, 1.0, 40), rng.uniform(0.1, 0.5, 40)]),
    )
    (folder / "summary.json").write_text(json.dumps({"name": "sweep-demo", "kind": "sweep", "samples": 40}))
    return folder


# --- four vehicles assembling a 2x2 block (the report's formation timeline) ---------------------------------

FINAL = {"v1": (0.4, 0.0), "v2": (0.4, 0.4), "v3": (0.0, 0.0), "v4": (0.0, 0.4)}
"""N, E (m) of each vehicle in the block."""
START = {"v1": (2.4, -1.0), "v2": (2.0, 1.9), "v3": (-1.6, -1.2), "v4": (-1.5, 1.8)}
"""N, E (m) of the scattered starts."""
T_ARRIVE = {"v1": 2.0, "v2": 1.5, "v3": 3.0, "v4": 2.5}
"""s: when each vehicle reaches its corner."""
CAPTURES = [("v1.starboard-v2.port", ("v1", "v2"), 2.0), ("v3.starboard-v4.port", ("v3", "v4"), 3.0),
            ("v1.back-v3.front", ("v1", "v3"), 4.0), ("v2.back-v4.front", ("v2", "v4"), None)]  # fmt: skip
FORMATION_DURATION, FORMATION_DT = 5.0, 0.05  # s


def formation_positions(name: str, t: np.ndarray) -> np.ndarray:
    """(n, 2) N, E of a vehicle of the formation fixture: linear from START to FINAL over [0, T_ARRIVE], then at rest."""
    s = np.clip(t / T_ARRIVE[name], 0.0, 1.0)[:, None]
    return (1 - s) * np.array(START[name]) + s * np.array(FINAL[name])


def write_formation_result(folder: Path, formation: list[dict[str, Any]] | None = None) -> Path:
    """trajectory.csv and summary.json of four vehicles assembling a 2x2 block (FINAL, START, T_ARRIVE), with
    the ``formation`` entries of CAPTURES (or ``formation`` as given), hull gaps and the smallest clearance."""
    folder.mkdir(parents=True)
    t = np.arange(0.0, FORMATION_DURATION + FORMATION_DT / 2, FORMATION_DT)
    header, cols = ["t"], [t[:, None]]
    zero, one = np.zeros_like(t), np.ones_like(t)
    for v in FINAL:
        p = formation_positions(v, t)
        header += [f"{v}.{f}" for f in MODULE_FIELDS]
        cols.append(np.column_stack([p[:, 0], p[:, 1], zero, one, zero, zero, zero, *[zero] * 9]))
    write_table(folder / "trajectory.csv", header, np.hstack(cols))
    rows = formation or [
        {"t": tc, "pair": label, "between": list(between), "ports": ["x", "y"], "welded": tc is not None}
        for label, between, tc in CAPTURES
    ]
    summary = {
        "name": "block", "kind": "dock", "duration": FORMATION_DURATION, "docking_time": "not docked",
        "events": [{"t": tc, "type": "docked", "between": list(b)} for _, b, tc in CAPTURES if tc is not None],
        "formation": rows, "hull_gaps": {"v1~v4": 0.17, "v1~v2": 0.0}, "min_clearance": 0.17, "clearance": 0.05,
    }  # fmt: skip
    (folder / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    return folder
