"""Docking detection on dock points: hand-computed relative pose and speed (issue 5, "Docking detection")."""

from __future__ import annotations

import numpy as np

from murkit.docking.capture import CaptureMonitor, check_capture
from murkit.docking.setup import CaptureSpec, VehicleSpec

SPEC = CaptureSpec(between=("a", "b"), position_tol=0.05, heading_tol=np.radians(5.0), speed_tol=0.05)


def _vehicle(name: str, dock_y: float) -> VehicleSpec:
    return VehicleSpec(
        name=name, M_diag=[10, 10, 1], D_diag=[30, 30, 1], u_max=[5, 5, 1.5], x0=np.zeros(6),
        P=[1, 1, 1], W=[1, 1, 1], R=[1, 1, 1], dock_point=[0.0, dock_y],
    )  # fmt: skip


A, B = _vehicle("a", -0.2), _vehicle("b", 0.2)


def test_side_by_side_dock_points_coincide() -> None:
    """a at the origin heading North, port dock point (0, -0.2) -> N, E = (0, -0.2); b 0.4 m to the West with
    its starboard dock point (0, +0.2) -> also (0, -0.2): captured although the origins are 0.4 m apart."""
    xa = np.zeros(6)
    xb = np.array([0.0, -0.4, 0.0, 0.0, 0.0, 0.0])
    c = check_capture(SPEC, A, xa, B, xb)
    assert c.distance < 1e-12 and c.heading_error == 0.0 and c.within


def test_yaw_rate_moves_the_dock_point() -> None:
    """A yaw rate r moves a dock point at d = (0, -0.2) with v = r x d: speed 0.2 r (hand-computed). r = 0.1
    rad/s gives 0.02 m/s (captured); r = 0.5 rad/s gives 0.1 m/s (not captured)."""
    xb = np.array([0.0, -0.4, 0.0, 0.0, 0.0, 0.0])
    slow = check_capture(SPEC, A, np.array([0, 0, 0, 0, 0, 0.1]), B, xb)
    fast = check_capture(SPEC, A, np.array([0, 0, 0, 0, 0, 0.5]), B, xb)
    np.testing.assert_allclose([slow.relative_speed, fast.relative_speed], [0.02, 0.1], atol=1e-12)
    assert slow.within and not fast.within


def test_heading_and_distance_limits_and_latching() -> None:
    """6° heading difference or 6 cm offset refuse capture; the first capture time is kept afterwards."""
    xb = np.array([0.0, -0.4, 0.0, 0.0, 0.0, 0.0])
    turned = xb.copy()
    turned[2] = np.radians(6.0)
    assert not check_capture(SPEC, A, np.zeros(6), B, turned).within
    assert not check_capture(SPEC, A, np.array([0.06, 0, 0, 0, 0, 0]), B, xb).within
    mon = CaptureMonitor((SPEC,), {"a": A, "b": B})
    mon.update(1.0, {"a": np.array([1.0, 0, 0, 0, 0, 0]), "b": xb})
    assert not mon.all_docked
    mon.update(2.0, {"a": np.zeros(6), "b": xb})
    mon.update(3.0, {"a": np.array([1.0, 0, 0, 0, 0, 0]), "b": xb})
    assert mon.all_docked and mon.docked_at[("a", "b")] == 2.0
