"""The position hold after a lost link (issue 8, item 2), on the planar model of spec 01."""

from __future__ import annotations

import numpy as np

from murkit.backend import NUMPY
from murkit.control.discretisation import RK4, discrete_step
from murkit.docking.agents.hold import hold_gains, hold_input
from murkit.docking.setup import VehicleSpec
from murkit.dynamics.planar import planar_rhs

P7_VEHICLE = VehicleSpec(
    name="v1",
    M_diag=np.array([10.0, 10.0, 1.0]),
    D_diag=np.array([30.0, 30.0, 1.0]),
    u_max=np.array([5.0, 5.0, 1.5]),
    x0=np.zeros(6),
    P=np.ones(3),
    W=np.ones(3),
    R=np.ones(3),
)
"""Table P7's planar model."""
OMEGA = 1.0
SETTLE_TOL = 2e-3
"""m / rad after 15 s: the slowest pole of the over-damped surge axis (M s² + D s + Mω² with D = 30, M = 10,
ω = 1) is at -0.38 1/s, so an error of 0.2 m decays to about 7e-4 m."""


def test_no_input_at_rest_on_the_hold_pose_and_bounded_inputs() -> None:
    """At rest on the hold pose the law gives exactly zero; far from it every input saturates at ±u_max."""
    pose = np.array([1.0, -2.0, 0.3])
    np.testing.assert_array_equal(
        hold_input(np.array([1.0, -2.0, 0.3, 0, 0, 0]), pose, P7_VEHICLE, OMEGA), 0.0
    )
    u = hold_input(np.array([50.0, 40.0, -2.5, 0, 0, 0]), pose, P7_VEHICLE, OMEGA)
    assert np.all(np.abs(u) <= P7_VEHICLE.u_max) and np.any(np.abs(u) == P7_VEHICLE.u_max)


def test_gains_give_critical_damping_where_the_vehicle_allows() -> None:
    """K_p = M ω²; K_d tops D up to 2 M ω: surge/sway D = 30 > 20 need none, yaw 1 + 1 = 2 = 2·1·1."""
    kp, kd = hold_gains(P7_VEHICLE, OMEGA)
    np.testing.assert_array_equal(kp, [10.0, 10.0, 1.0])
    np.testing.assert_array_equal(kd, [0.0, 0.0, 1.0])


def test_moving_vehicle_comes_to_rest_at_the_hold_pose() -> None:
    """A vehicle moving at 0.2 m/s surge, 0.1 m/s sway and 0.3 rad/s yaw when the link is lost: under the hold
    law on the planar plant (RK4, 50 ms) it stops and returns to the pose it had (SETTLE_TOL), and it never
    runs more than its coasting distance past that pose (the law brakes)."""
    x = np.array([0.0, 0.0, 0.5, 0.2, 0.1, 0.3])
    pose = x[0:3].copy()

    def rhs(xx: np.ndarray, uu: np.ndarray) -> np.ndarray:
        return np.asarray(planar_rhs(NUMPY, xx, uu, P7_VEHICLE.M_diag, P7_VEHICLE.D_diag))

    F = discrete_step(rhs, 0.05, RK4, 1)
    far = 0.0
    for _ in range(300):
        x = np.asarray(F(x, hold_input(x, pose, P7_VEHICLE, OMEGA)))
        far = max(far, float(np.hypot(*(x[0:2] - pose[0:2]))))
    coast = np.hypot(0.2, 0.1) * 10.0 / 30.0  # M/D · speed: where the vehicle would drift with no input
    assert far < coast
    assert np.hypot(*(x[0:2] - pose[0:2])) < SETTLE_TOL and abs(x[2] - pose[2]) < SETTLE_TOL
    assert np.all(np.abs(x[3:6]) < SETTLE_TOL)
