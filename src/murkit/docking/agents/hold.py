"""Holding position after a lost link (issue 8, item 2: "hold position safely and report the lost link").

A vehicle that has lost a neighbour stops negotiating with it and keeps the pose it had when the link was
lost, with a saturated PD law on the planar model ``M ν̇ + D ν = u`` (spec 01, "Planar reduction"): per axis
``u = sat(M ω² e - max(0, 2 ζ M ω - D) ν, u_max)``, the body-frame pose error ``e = [R(ψ)ᵀ (p_hold - p),
wrap(ψ_hold - ψ)]``. Unsaturated and linearised about the hold pose each axis is
``M ë + (D + K_d) ė + M ω² e = 0``: critically damped at ω when the vehicle's own damping allows
(``D ≤ 2 M ω``), over-damped otherwise, so the vehicle comes to rest at the hold pose without oscillating.
"""

from __future__ import annotations

import numpy as np

from murkit.docking.cones import wrap_angle
from murkit.docking.setup import VehicleSpec

DAMPING_RATIO = 1.0
"""ζ of the hold law (critical damping)."""


def hold_gains(vehicle: VehicleSpec, natural_frequency: float) -> tuple[np.ndarray, np.ndarray]:
    """Gains ``K_p = M ω²`` and ``K_d = max(0, 2 ζ M ω - D)`` (3,) of the hold law (module docstring)."""
    M, D = np.asarray(vehicle.M_diag, dtype=float), np.asarray(vehicle.D_diag, dtype=float)
    w = float(natural_frequency)
    return M * w**2, np.maximum(0.0, 2.0 * DAMPING_RATIO * M * w - D)


def hold_input(
    x: np.ndarray, hold_pose: np.ndarray, vehicle: VehicleSpec, natural_frequency: float
) -> np.ndarray:
    """Input (3,) that holds the pose ``hold_pose`` (N, E, ψ; m, rad).

    Parameters
    ----------
    x : (6,) measured planar state ``[N, E, ψ, u, v, r]`` (NED position, body velocities).
    hold_pose : (3,) pose to hold, NED, rad.
    vehicle : VehicleSpec
        Model (M, D) and input bounds.
    natural_frequency : float
        ω, rad/s.

    Returns
    -------
    (3,) ``[X, Y, N]`` (N, N, N m), body frame, within ``±u_max``.
    """
    x = np.asarray(x, dtype=float).reshape(6)
    pose = np.asarray(hold_pose, dtype=float).reshape(3)
    c, s = np.cos(x[2]), np.sin(x[2])
    dn, de = pose[0] - x[0], pose[1] - x[1]
    e = np.array([c * dn + s * de, -s * dn + c * de, float(wrap_angle(pose[2] - x[2]))])
    kp, kd = hold_gains(vehicle, natural_frequency)
    u = kp * e - kd * x[3:6]
    return np.asarray(np.clip(u, -vehicle.u_max, vehicle.u_max))
