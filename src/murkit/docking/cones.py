"""Camera line-of-sight cones (spec 05, "Line-of-sight cones").

Camera k of vehicle i points along ``ξ = ψ_i + φ_k`` (φ_k its mounting angle) with half-angle α. A target at
relative position ``e = p_target - p_i`` (North, East; m) is in view, i.e. its bearing from the camera axis
lies in ``[-α, α]``, exactly when both half-plane conditions hold:

``n⁺ᵀ e ≤ 0`` with ``n⁺ = [-sin(ξ+α), cos(ξ+α)]`` and ``n⁻ᵀ e ≤ 0`` with ``n⁻ = [sin(ξ-α), -cos(ξ-α)]``

(``n⁺ᵀ e = |e| sin(β - α)``, ``n⁻ᵀ e = -|e| sin(β + α)`` for a target at bearing β; valid for α < 90°).
Stacking the normals as rows gives ``A(ψ) e ≤ 0``, linear in the positions once the heading is fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from murkit.backend import Array, Ops

if TYPE_CHECKING:
    from murkit.docking.setup import DockingScenario


def cone_matrix(ops: Ops, xi: Array, alpha: float) -> Array:
    """Rows ``n⁺ᵀ`` and ``n⁻ᵀ`` of the cone about axis ``xi`` (spec 05, "Line-of-sight cones").

    Parameters
    ----------
    ops : backend
    xi : scalar
        Camera axis angle in the NED horizontal plane (from North towards East), rad.
    alpha : float
        Half-angle used for the constraint, rad, in (0, π/2).

    Returns
    -------
    (2, 2) matrix ``A`` with the target in view where ``A e ≤ 0``, ``e = [ΔN, ΔE]``.
    """
    return ops.mat(
        [
            [-ops.sin(xi + alpha), ops.cos(xi + alpha)],
            [ops.sin(xi - alpha), -ops.cos(xi - alpha)],
        ]
    )


def cone_matrices(xi: np.ndarray, alpha: float) -> np.ndarray:
    """Cone matrices of a sequence of axis angles (NumPy), ``(n, 2, 2)``; see :func:`cone_matrix`.

    Parameters
    ----------
    xi : (n,) camera axis angles, rad.
    alpha : float
        Half-angle, rad.
    """
    xi = np.asarray(xi, dtype=float)
    out = np.empty((xi.size, 2, 2))
    out[:, 0, 0] = -np.sin(xi + alpha)
    out[:, 0, 1] = np.cos(xi + alpha)
    out[:, 1, 0] = np.sin(xi - alpha)
    out[:, 1, 1] = -np.cos(xi - alpha)
    return out


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``[-π, π)``, rad."""
    return np.asarray((np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi)


def bearing(e: np.ndarray, xi: np.ndarray | float) -> np.ndarray:
    """Bearing of a target relative to the camera axis, rad, wrapped to ``[-π, π)``.

    Parameters
    ----------
    e : (..., 2) relative position ``p_target - p_camera`` (North, East), m.
    xi : (...) camera axis angle, rad.

    Returns
    -------
    (...) bearing; positive towards the camera's starboard (clockwise seen from above, NED). NaN where
    ``|e| = 0`` (no direction).
    """
    e = np.asarray(e, dtype=float)
    b = wrap_angle(np.arctan2(e[..., 1], e[..., 0]) - np.asarray(xi, dtype=float))
    return np.where(np.hypot(e[..., 0], e[..., 1]) > 0.0, b, np.nan)


@dataclass(frozen=True, kw_only=True, slots=True)
class ConeViolation:
    """A camera whose target lies outside its cone at the initial states (issue 18, item 5).

    Parameters
    ----------
    vehicle, camera, target : str
        The camera's vehicle, the camera, and the vehicle or object it must keep in view.
    bearing : float
        Bearing of the target from the camera axis, rad (NaN when the target sits at the camera's position).
    limit : float
        Largest allowed ``|bearing|``: the half-angle less the cone margin, rad.
    """

    vehicle: str
    camera: str
    target: str
    bearing: float
    limit: float


def initial_cone_violations(scenario: DockingScenario) -> list[ConeViolation]:
    """Cameras whose target is outside the constrained cone at the scenario's initial states (spec 05).

    The constrained cone is the one the controller imposes: half-angle α less ``controller.cone_margin``,
    about the axis ``ξ = ψ_i + φ`` at the initial heading; a target at ``e = p_target - p_i`` is outside when
    ``|β| > α - margin`` (:func:`bearing`) or has no bearing (``e = 0``). The controller cannot bring it back
    in one sample: an object cone is a hard constraint from the first predicted stage on, a negotiated cone
    starts its multipliers at zero, and the run would end undocked with the cone violated.

    Parameters
    ----------
    scenario : DockingScenario

    Returns
    -------
    list of ConeViolation
        In file order of the vehicles and cameras; empty when every target is in view.
    """
    positions = {v.name: np.asarray(v.x0[0:2]) for v in scenario.vehicles}
    positions.update({k: np.asarray(p) for k, p in scenario.objects.items()})
    margin = scenario.controller.cone_margin
    out: list[ConeViolation] = []
    for v in scenario.vehicles:
        for cam in v.cameras:
            b = float(bearing(positions[cam.target] - v.x0[0:2], v.x0[2] + cam.mounting_angle))
            limit = cam.half_angle - margin
            if not abs(b) <= limit:  # NaN (no direction) counts as outside
                out.append(
                    ConeViolation(vehicle=v.name, camera=cam.name, target=cam.target, bearing=b, limit=limit)
                )
    return out
