"""Marker lever-arm transform (spec 04, "Motion-capture kinematics")."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.validation.markers import (
    BRACKET_MARKER_OFFSET_B,
    marker_columns,
    marker_position,
    marker_velocity,
)

EXACT_TOL = 1e-12
"""Products of exact trigonometric values (cos 90 deg ~ 6e-17) and short decimals."""

FD_TOL = 1e-6
"""Central differences with h = 1e-4 s of motions with O(1) second derivatives: error ~ h^2."""

RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
RX90 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def test_position_yaw_90_by_hand():
    """Yaw 90 deg maps body [a, b, 0] to NED [-b, a, 0]: bracket [0.2415, -0.165, 0] -> [0.165, 0.2415, 0]."""
    p = marker_position(np.array([1.0, 2.0, 0.5]), RZ90, BRACKET_MARKER_OFFSET_B)
    assert np.allclose(p, [1.0 + 0.165, 2.0 + 0.2415, 0.5], atol=EXACT_TOL)


def test_position_roll_90_by_hand():
    """Roll 90 deg maps body y to NED z (down): offset [0, 1, 0] -> [0, 0, 1]."""
    assert np.allclose(marker_position(np.zeros(3), RX90, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=EXACT_TOL)


def test_velocity_yaw_rate_by_hand():
    """v_Q = v + omega x (R p_Q) by hand: omega = [0, 0, 0.5], R p_Q = [0.165, 0.2415, 0].

    omega x a = [-0.5 a_y, 0.5 a_x, 0] = [-0.12075, 0.0825, 0].
    """
    v = marker_velocity(np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 0.5]), RZ90, BRACKET_MARKER_OFFSET_B)
    assert np.allclose(v, [0.1 - 0.12075, 0.0825, 0.0], atol=EXACT_TOL)


def _turning_columns(t):
    """A body moving with constant body velocity (0.3, 0.1) m/s and yaw rate 0.4 rad/s (planar, analytic)."""
    u, v, r = 0.3, 0.1, 0.4
    psi = 0.2 + r * t
    # integral of R(psi) [u, v]: x = (u sin psi + v cos psi)/r, y = (-u cos psi + v sin psi)/r (+ const)
    x = (u * np.sin(psi) + v * np.cos(psi)) / r
    y = (-u * np.cos(psi) + v * np.sin(psi)) / r
    zeros = np.zeros_like(t)
    cols = {"t": t, "A.x": x, "A.y": y, "A.z": zeros, "A.roll": zeros, "A.pitch": zeros, "A.yaw": psi}
    cols.update(
        {"A.u": zeros + u, "A.v": zeros + v, "A.w": zeros, "A.p": zeros, "A.q": zeros, "A.r": zeros + r}
    )
    cols.update({"A.qw": np.cos(psi / 2), "A.qx": zeros, "A.qy": zeros, "A.qz": np.sin(psi / 2)})
    return cols


def test_marker_columns_velocity_is_derivative_of_marker_position():
    """The moved u, v are the time derivative of the moved position, seen in the body frame (kinematics)."""
    h = 1e-4
    t = np.array([1.0 - h, 1.0, 1.0 + h, 3.0 - h, 3.0, 3.0 + h])
    out = marker_columns(_turning_columns(t), "A", BRACKET_MARKER_OFFSET_B)
    for k in (1, 4):
        dx = (out["A.x"][k + 1] - out["A.x"][k - 1]) / (2 * h)
        dy = (out["A.y"][k + 1] - out["A.y"][k - 1]) / (2 * h)
        psi = out["A.yaw"][k]
        u_fd = np.cos(psi) * dx + np.sin(psi) * dy
        v_fd = -np.sin(psi) * dx + np.cos(psi) * dy
        assert out["A.u"][k] == pytest.approx(u_fd, abs=FD_TOL)
        assert out["A.v"][k] == pytest.approx(v_fd, abs=FD_TOL)
    # body frame: v_b + omega_b x p_Q = [0.3 + 0.4*0.165, 0.1 + 0.4*0.2415]
    assert out["A.u"][1] == pytest.approx(0.3 + 0.4 * 0.165, abs=EXACT_TOL)
    assert out["A.v"][1] == pytest.approx(0.1 + 0.4 * 0.2415, abs=EXACT_TOL)
    assert np.array_equal(out["A.yaw"], _turning_columns(t)["A.yaw"])  # attitude unchanged


def test_euler_only_columns_and_missing_attitude():
    """Without quaternions the Euler columns are used (same result); without either it is a DataError."""
    t = np.array([0.0, 1.0])
    cols = _turning_columns(t)
    no_quat = {k: v for k, v in cols.items() if k not in ("A.qw", "A.qx", "A.qy", "A.qz")}
    a = marker_columns(cols, "A", BRACKET_MARKER_OFFSET_B)
    b = marker_columns(no_quat, "A", BRACKET_MARKER_OFFSET_B)
    assert np.allclose(a["A.x"], b["A.x"], atol=EXACT_TOL) and np.allclose(a["A.v"], b["A.v"], atol=EXACT_TOL)
    bare = {k: v for k, v in no_quat.items() if k not in ("A.roll", "A.pitch", "A.yaw")}
    with pytest.raises(DataError):
        marker_columns(bare, "A", BRACKET_MARKER_OFFSET_B)
