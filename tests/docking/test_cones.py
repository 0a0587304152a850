"""Line-of-sight cone half-planes against the bearing computed independently with atan2 (spec 05)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from murkit.backend import CASADI, NUMPY
from murkit.docking.cones import bearing, cone_matrices, cone_matrix

EDGE_MARGIN = 1e-6
"""Bearings this close to the cone edge (rad) are skipped: there the sign of n·e is round-off."""


@settings(max_examples=200, deadline=None)
@given(
    xi=st.floats(-np.pi, np.pi),
    alpha=st.floats(0.05, 1.5),
    beta=st.floats(-np.pi, np.pi),
    r=st.floats(0.01, 100.0),
)
def test_half_planes_equal_bearing_test(xi: float, alpha: float, beta: float, r: float) -> None:
    """A e ≤ 0 exactly when the target's bearing from the camera axis is within ±α (spec 05 normals)."""
    e = r * np.array([np.cos(xi + beta), np.sin(xi + beta)])
    b = float(bearing(e, xi))
    if abs(abs(b) - alpha) < EDGE_MARGIN:
        return
    inside = bool(np.all(cone_matrix(NUMPY, xi, alpha) @ e <= 0.0))
    assert inside == (abs(b) <= alpha)


def test_cone_rows_are_the_spec_normals_in_both_backends() -> None:
    """Rows are n⁺ = [-sin(ξ+α), cos(ξ+α)] and n⁻ = [sin(ξ-α), -cos(ξ-α)]; CasADi and the batch form agree."""
    xi, alpha = 0.7, 0.4
    expected = np.array(
        [[-np.sin(xi + alpha), np.cos(xi + alpha)], [np.sin(xi - alpha), -np.cos(xi - alpha)]]
    )
    np.testing.assert_allclose(cone_matrix(NUMPY, xi, alpha), expected, atol=1e-15)
    np.testing.assert_allclose(np.asarray(cone_matrix(CASADI, xi, alpha)), expected, atol=1e-15)
    np.testing.assert_allclose(cone_matrices(np.array([xi, xi]), alpha)[1], expected, atol=1e-15)


def test_bearing_of_p7_initial_state() -> None:
    """Table P7 start: every target is inside its 25° cone (spec 05); values hand-computed with atan2."""
    v1, v2, oa = np.array([4.0, 3.0]), np.array([1.0, -2.0]), np.array([6.1, 3.0])
    b_front = bearing(oa - v1, -0.2 + 0.0)
    b_port = bearing(v2 - v1, -0.2 - np.pi / 2)
    b_star = bearing(v1 - v2, -0.58 + np.pi / 2)
    np.testing.assert_allclose(b_front, 0.2, atol=1e-12)
    np.testing.assert_allclose(b_port, np.arctan2(-5.0, -3.0) + 0.2 + np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(b_star, np.arctan2(5.0, 3.0) + 0.58 - np.pi / 2, atol=1e-12)
    assert max(abs(b_front), abs(b_port), abs(b_star)) < np.radians(25.0)
