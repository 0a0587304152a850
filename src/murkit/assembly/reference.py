"""Reference poses for station keeping and waypoint tracking: piecewise-linear paths in position and yaw.

A path starts at a pose and time and visits waypoints in order along straight segments at a cruise speed
(position) and a yaw-rate limit (heading), whichever takes longer, then holds each waypoint for its hold time.
After the last waypoint it holds that pose. Positions in {n} (m), yaw in rad (unwrapped along the path).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.errors import ScenarioError


@dataclass(frozen=True, kw_only=True, slots=True)
class Waypoint:
    """One waypoint of a path.

    Attributes
    ----------
    position : (3,) array
        Target of the assembly's combined CoM in {n}, m.
    yaw : float or None
        Heading of the assembly frame, rad (None: keep the previous heading).
    hold : float
        Time to stay at the waypoint before moving on, s.
    """

    position: np.ndarray
    yaw: float | None = None
    hold: float = 0.0


@dataclass(frozen=True, kw_only=True)
class ReferencePath:
    """Knots of a piecewise-linear reference (time, position, yaw); constant after the last knot.

    Attributes
    ----------
    times : (k,) array
        Knot times, s, non-decreasing.
    positions : (k, 3) array
        Positions in {n}, m.
    yaws : (k,) array
        Yaw angles, rad (unwrapped).
    """

    times: np.ndarray
    positions: np.ndarray
    yaws: np.ndarray

    def at(self, t: float) -> tuple[np.ndarray, float, np.ndarray, float]:
        """Reference at time t: position (3,) m, yaw rad, velocity (3,) m/s in {n}, yaw rate rad/s."""
        ts = self.times
        if t <= ts[0] or ts.size == 1:
            return self.positions[0].copy(), float(self.yaws[0]), np.zeros(3), 0.0
        if t >= ts[-1]:
            return self.positions[-1].copy(), float(self.yaws[-1]), np.zeros(3), 0.0
        k = int(np.searchsorted(ts, t, side="right")) - 1
        dt = ts[k + 1] - ts[k]
        if dt <= 0.0:
            return self.positions[k + 1].copy(), float(self.yaws[k + 1]), np.zeros(3), 0.0
        s = (t - ts[k]) / dt
        p = self.positions[k] + s * (self.positions[k + 1] - self.positions[k])
        yaw = self.yaws[k] + s * (self.yaws[k + 1] - self.yaws[k])
        return (
            p,
            float(yaw),
            (self.positions[k + 1] - self.positions[k]) / dt,
            float((self.yaws[k + 1] - self.yaws[k]) / dt),
        )

    @property
    def end_time(self) -> float:
        """Time of the last knot, s."""
        return float(self.times[-1])


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi], rad."""
    return float(np.arctan2(np.sin(a), np.cos(a)))


def hold_path(position: np.ndarray, yaw: float, t0: float = 0.0) -> ReferencePath:
    """A constant reference (station keeping at a pose)."""
    return ReferencePath(
        times=np.array([t0]), positions=np.asarray(position, dtype=float).reshape(1, 3), yaws=np.array([yaw])
    )


def waypoint_path(
    start: np.ndarray,
    start_yaw: float,
    t0: float,
    waypoints: Sequence[Waypoint],
    *,
    speed: float,
    yaw_rate: float,
) -> ReferencePath:
    """Path from a start pose through waypoints (module docstring).

    Parameters
    ----------
    start : (3,) start position in {n}, m
    start_yaw : start heading, rad
    t0 : start time, s
    waypoints : sequence of Waypoint
    speed : cruise speed, m/s (> 0)
    yaw_rate : heading rate limit, rad/s (> 0)
    """
    if not (speed > 0.0 and yaw_rate > 0.0):
        raise ScenarioError("'speed' and 'yaw_rate' must be positive", key="controller.speed")
    times = [t0]
    pos = [np.asarray(start, dtype=float)]
    yaws = [float(start_yaw)]
    for wp in waypoints:
        p = np.asarray(wp.position, dtype=float)
        yaw = yaws[-1] if wp.yaw is None else yaws[-1] + wrap_angle(wp.yaw - yaws[-1])
        dist = float(np.linalg.norm(p - pos[-1]))
        duration = max(dist / speed, abs(yaw - yaws[-1]) / yaw_rate)
        times.append(times[-1] + duration)
        pos.append(p)
        yaws.append(yaw)
        if wp.hold > 0.0:
            times.append(times[-1] + wp.hold)
            pos.append(p)
            yaws.append(yaw)
    return ReferencePath(times=np.array(times), positions=np.array(pos), yaws=np.array(yaws))
