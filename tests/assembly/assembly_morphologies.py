"""Morphologies of docked BlueROVs (preset bluerov-tank) built by one helper, for the assembly tests.

Geometry: the vehicles' side ports sit at y = -+0.169 m (half the 0.338 m frame width), so side-by-side
vehicles are 0.338 m apart; nose-to-tail vehicles 0.5 m apart. Welds at the midpoint between the CoMs.
"""

from __future__ import annotations

import numpy as np

from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import quat_from_euler
from murkit.multibody.morphology import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset

WIDTH = 0.338
"""Centre distance of two BlueROVs docked side by side, m (the ports of the bluerov-tank preset)."""

#: (position N, E, D in m; yaw in rad) per vehicle, and the welded pairs, of every test morphology.
LAYOUTS: dict[str, tuple[list[tuple[tuple[float, float, float], float]], list[tuple[int, int]]]] = {
    "single": ([((0.0, 0.0, 0.0), 0.0)], []),
    "side-pair": ([((0.0, 0.0, 0.0), 0.0), ((0.0, WIDTH, 0.0), 0.0)], [(0, 1)]),
    "nose-pair": ([((0.0, 0.0, 0.0), 0.0), ((0.5, 0.0, 0.0), 0.0)], [(0, 1)]),
    "side-triple": (
        [((0.0, 0.0, 0.0), 0.0), ((0.0, WIDTH, 0.0), 0.0), ((0.0, 2 * WIDTH, 0.0), 0.0)],
        [(0, 1), (1, 2)],
    ),
    "l-triple": (
        [((0.0, 0.0, 0.0), 0.0), ((0.0, WIDTH, 0.0), 0.0), ((0.45, WIDTH, 0.0), np.pi / 2)],
        [(0, 1), (1, 2)],
    ),
    "ring4": (
        [
            ((0.0, 0.0, 0.0), 0.0),
            ((0.8, 0.0, 0.0), np.pi / 2),
            ((0.8, 0.8, 0.0), np.pi),
            ((0.0, 0.8, 0.0), -np.pi / 2),
        ],
        [(0, 1), (1, 2), (2, 3), (3, 0)],
    ),
}


def build(layout: str, depth: float = 0.0) -> tuple[Morphology, np.ndarray]:
    """Morphology and initial state (at rest) of one of :data:`LAYOUTS`, vehicles named v0, v1, ..."""
    preset = load_preset("bluerov-tank")
    poses, pairs = LAYOUTS[layout]
    mods = tuple(
        Module(name=f"v{i}", params=preset.params, thrusters=preset.thrusters, ports=dict(preset.ports))
        for i in range(len(poses))
    )
    X = np.array([state_vector(np.add(p, (0, 0, depth)), quat_from_euler(0.0, 0.0, yaw)) for p, yaw in poses])
    conns = tuple(
        connection_from_poses(
            f"v{a}", f"v{b}", X[a, :3], X[a, 3:7], X[b, :3], X[b, 3:7], 0.5 * (X[a, :3] + X[b, :3])
        )
        for a, b in pairs
    )
    return Morphology(modules=mods, connections=conns), X
