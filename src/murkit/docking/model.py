"""Symbolic pieces shared by the docking controllers (spec 05, "The docking controller of the source").

The prediction model is the planar model of :func:`murkit.dynamics.planar.planar_rhs` discretised by a
Runge–Kutta tableau; the cone rows come from :func:`murkit.docking.cones.cone_matrix`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.control.discretisation import ButcherTableau, discrete_step
from murkit.docking.cones import cone_matrix
from murkit.docking.setup import VehicleSpec
from murkit.dynamics.planar import planar_rhs

NX = 6
"""Planar state size ``[N, E, ψ, u, v, r]``."""
NU = 3
"""Planar input size ``[X, Y, N]``."""
NTHETA = 3
"""Consensus pose size ``[N, E, ψ]``."""


def planar_step(vehicle: VehicleSpec, dt: float, tableau: ButcherTableau) -> Any:
    """Discrete planar model ``x_{k+1} = F(x_k, u_k)`` of a vehicle for CasADi symbols (spec 05).

    Parameters
    ----------
    vehicle : VehicleSpec
    dt : float
        Sample time, s.
    tableau : ButcherTableau

    Returns
    -------
    callable ``F(x (6,), u (3,)) -> (6,)`` on CasADi expressions.
    """
    M = ca.DM(vehicle.M_diag)
    D = ca.DM(vehicle.D_diag)
    return discrete_step(lambda x, u: planar_rhs(CASADI, x, u, M, D), dt, tableau)


def dock_pose(x: Any, dock_point: np.ndarray, offset: float = 0.0) -> Any:
    """Pose ``[N, E, ψ + offset]`` of a point of a vehicle from its planar state (CasADi), m and rad.

    ``p_dock = p + R_z(ψ) d`` with ``d`` the point in the body frame; equal to ``η`` for ``d = 0`` and no
    offset. A port of a target morphology is such a point with its facing (plus π at a pair's head end) as the
    offset (:mod:`murkit.docking.target`).
    """
    if not np.any(dock_point):
        return x[0:3] if offset == 0.0 else ca.vertcat(x[0], x[1], x[2] + offset)
    c, s = ca.cos(x[2]), ca.sin(x[2])
    d = dock_point
    return ca.vertcat(x[0] + c * d[0] - s * d[1], x[1] + s * d[0] + c * d[1], x[2] + offset)


def dock_pose_np(x: np.ndarray, dock_point: np.ndarray, offset: float = 0.0) -> np.ndarray:
    """NumPy :func:`dock_pose` for states ``(..., 6)``; returns ``(..., 3)``."""
    x = np.asarray(x, dtype=float)
    c, s = np.cos(x[..., 2]), np.sin(x[..., 2])
    d = np.asarray(dock_point, dtype=float)
    return np.stack(
        [x[..., 0] + c * d[0] - s * d[1], x[..., 1] + s * d[0] + c * d[1], x[..., 2] + offset], axis=-1
    )


def dock_velocity_np(x: np.ndarray, dock_point: np.ndarray) -> np.ndarray:
    """Velocity of a vehicle's dock point in NED (N, E), m/s, for states ``(..., 6)``."""
    x = np.asarray(x, dtype=float)
    c, s = np.cos(x[..., 2]), np.sin(x[..., 2])
    u, v, r = x[..., 3], x[..., 4], x[..., 5]
    d = np.asarray(dock_point, dtype=float)
    vb_x = u - r * d[1]
    vb_y = v + r * d[0]
    return np.stack([c * vb_x - s * vb_y, s * vb_x + c * vb_y], axis=-1)


def quadratic(e: Any, weights: np.ndarray) -> Any:
    """``eᵀ diag(weights) e`` on CasADi expressions."""
    return ca.dot(e, ca.DM(weights) * e)


def cone_rows(psi: Any, mounting_angle: float, alpha: float, e: Any) -> Any:
    """``A(ψ + φ, α) e`` (2,) on CasADi expressions: ≤ 0 where the target is in view (spec 05)."""
    return cone_matrix(CASADI, psi + mounting_angle, alpha) @ e
