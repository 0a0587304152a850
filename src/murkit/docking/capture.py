"""Docking detection (issue 5, "Docking detection").

Two vehicles are captured when their dock points are within ``position_tol`` of each other, their headings
within ``heading_tol`` and the relative velocity of the dock points below ``speed_tol``. Capture latches: from
the first capture on the pair is reported docked (and can be joined by a connection in the morphology
simulator).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from murkit.docking.cones import wrap_angle
from murkit.docking.model import dock_pose_np, dock_velocity_np
from murkit.docking.setup import CaptureSpec, VehicleSpec


@dataclass(frozen=True, kw_only=True, slots=True)
class CaptureCheck:
    """Relative state of a capture pair at one instant.

    Parameters
    ----------
    between : (str, str)
    distance : float
        Distance between the dock points, m.
    heading_error : float
        Absolute wrapped heading difference, rad.
    relative_speed : float
        Speed of one dock point relative to the other, m/s.
    within : bool
        All three within the tolerances.
    """

    between: tuple[str, str]
    distance: float
    heading_error: float
    relative_speed: float
    within: bool


def _capture_points(
    spec: CaptureSpec, a: VehicleSpec, b: VehicleSpec
) -> tuple[np.ndarray, float, np.ndarray, float]:
    """Body-frame points and heading offsets compared: the dock points, or the pair's ports (facing + π)."""
    if spec.ports is None:
        return a.dock_point, 0.0, b.dock_point, 0.0
    pa, pb = a.port(spec.ports[0]), b.port(spec.ports[1])
    return pa.position, pa.facing, pb.position, pb.facing + np.pi


def check_capture(
    spec: CaptureSpec, a: VehicleSpec, x_a: np.ndarray, b: VehicleSpec, x_b: np.ndarray
) -> CaptureCheck:
    """Compare two planar states ``(6,)`` with the capture tolerances.

    Without ports the dock points and headings are compared; with a target pair's ports, the port positions
    and the port facings from opposite (``|wrap(ψ_a + φ_a - ψ_b - φ_b - π)|``).
    """
    da, oa, db, ob = _capture_points(spec, a, b)
    qa, qb = dock_pose_np(x_a, da, oa), dock_pose_np(x_b, db, ob)
    distance = float(np.hypot(*(qa[0:2] - qb[0:2])))
    heading = float(abs(wrap_angle(qa[2] - qb[2])))
    speed = float(np.hypot(*(dock_velocity_np(x_a, da) - dock_velocity_np(x_b, db))))
    within = distance <= spec.position_tol and heading <= spec.heading_tol and speed <= spec.speed_tol
    return CaptureCheck(
        between=spec.between, distance=distance, heading_error=heading, relative_speed=speed, within=within
    )


class CaptureMonitor:
    """Latches the first capture time of every pair.

    Parameters
    ----------
    specs : tuple of CaptureSpec
    vehicles : mapping name -> VehicleSpec
    """

    def __init__(self, specs: tuple[CaptureSpec, ...], vehicles: Mapping[str, VehicleSpec]) -> None:
        self.specs = specs
        self.vehicles = vehicles
        self.docked_at: dict[tuple[str, str], float] = {}

    def update(self, t: float, states: Mapping[str, np.ndarray]) -> list[CaptureCheck]:
        """Check every pair at time ``t`` (s); returns the checks and records new captures."""
        checks = []
        for spec in self.specs:
            a, b = spec.between
            check = check_capture(spec, self.vehicles[a], states[a], self.vehicles[b], states[b])
            if check.within and spec.between not in self.docked_at:
                self.docked_at[spec.between] = t
            checks.append(check)
        return checks

    @property
    def all_docked(self) -> bool:
        """Whether every pair has been captured (False when there are no pairs)."""
        return bool(self.specs) and all(s.between in self.docked_at for s in self.specs)
