"""Drawing geometry: camera cones, module boxes, replay framing and sample thinning against hand computations."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from report_fixtures import GAP
from scipy.spatial.transform import Rotation

from murkit.kinematics.rotations import quat_from_euler
from murkit.report import load_result
from murkit.report.geometry import (
    CONE_ARC_POINTS,
    CONE_TARGET_MARGIN,
    FRAMING_MARGIN,
    box_corners_b,
    box_corners_n,
    camera_cone_ne,
    cone_length,
    downsample_indices,
    hull_corners_n,
    replay_framing,
)
from murkit.report.result_data import ModuleTrack

EXACT = 1e-12  # pure trigonometry on O(1) numbers


def test_camera_cone_hand_case() -> None:
    """Heading East (psi = 90 deg), camera 45 deg to port, half angle 30 deg, length 2 from (N, E) = (1, 2).

    Axis at 45 deg (North-East): edges at 15 and 75 deg from North, e.g. the first far corner is
    (1 + 2 cos 15°, 2 + 2 sin 15°).
    """
    cone = camera_cone_ne(np.array([1.0, 2.0]), math.pi / 2, -math.pi / 4, math.pi / 6, 2.0)
    assert cone.shape == (CONE_ARC_POINTS + 2, 2)
    np.testing.assert_allclose(cone[0], [1.0, 2.0], atol=EXACT)
    np.testing.assert_allclose(cone[-1], [1.0, 2.0], atol=EXACT)
    a, b = math.radians(15), math.radians(75)
    np.testing.assert_allclose(cone[1], [1 + 2 * math.cos(a), 2 + 2 * math.sin(a)], atol=EXACT)
    np.testing.assert_allclose(cone[-2], [1 + 2 * math.cos(b), 2 + 2 * math.sin(b)], atol=EXACT)
    np.testing.assert_allclose(np.linalg.norm(cone[1:-1] - [1.0, 2.0], axis=1), 2.0, atol=EXACT)


def test_box_corner_yawed_90_degrees_by_hand() -> None:
    """Yaw +90 deg maps body x to East and body y to South: (+l/2, +w/2, +h/2) -> (-w/2, +l/2, +h/2)."""
    size = (0.6, 0.4, 0.2)
    q = quat_from_euler(0.0, 0.0, math.pi / 2)
    corners = box_corners_n(np.array([1.0, 2.0, 3.0]), q, size)
    np.testing.assert_allclose(corners[7], [1.0 - 0.2, 2.0 + 0.3, 3.0 + 0.1], atol=EXACT)
    np.testing.assert_allclose(corners[0], [1.0 + 0.2, 2.0 - 0.3, 3.0 - 0.1], atol=EXACT)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1),
    st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3),
)
def test_box_corners_match_scipy_rotation(q: list[float], p: list[float]) -> None:
    """Corners equal p + R c_b with R from SciPy's Rotation (an independent quaternion implementation)."""
    q_nb = np.asarray(q) / np.linalg.norm(q)
    size = (0.5, 0.3, 0.2)
    R = Rotation.from_quat([q_nb[1], q_nb[2], q_nb[3], q_nb[0]]).as_matrix()
    expected = np.asarray(p) + box_corners_b(size) @ R.T
    np.testing.assert_allclose(box_corners_n(np.asarray(p), q_nb, size), expected, atol=1e-12)


def test_cone_reaches_past_the_target(circle_result: Path) -> None:
    """B stays GAP from A, so A's cone (target B) is CONE_TARGET_MARGIN * GAP long at every sample."""
    data = load_result(circle_result)
    cam = data.cameras[0]
    for k in (0, data.t.size // 2, data.t.size - 1):
        assert math.isclose(cone_length(data, cam, k), CONE_TARGET_MARGIN * GAP, rel_tol=1e-9)


@settings(deadline=None)  # Hypothesis' default 200 ms per example is a wall-clock assertion
@given(st.integers(1, 20000), st.integers(2, 3000))
def test_downsample_keeps_ends_and_spreads_evenly(n: int, cap: int) -> None:
    """Exactly min(n, cap) indices, increasing, first and last kept, gaps at most ceil((n-1)/(cap-1))."""
    idx = downsample_indices(n, cap)
    assert idx.size == min(n, cap)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert np.all(np.diff(idx) > 0)
    if n > cap:
        assert np.max(np.diff(idx)) <= math.ceil((n - 1) / (cap - 1))


def _track(name: str, p: np.ndarray, q: np.ndarray, size: tuple[float, float, float]) -> ModuleTrack:
    n = p.shape[0]
    return ModuleTrack(
        name=name, p_nb_n=p, q_nb=q, euler=np.zeros((n, 3)), nu=np.zeros((n, 6)), pwm=np.zeros((n, 0)),
        thrust=np.zeros((n, 0)), size=size,
    )  # fmt: skip


def test_hull_corners_of_a_track_are_the_corners_of_each_sample() -> None:
    """The vectorised corners equal box_corners_n sample by sample (itself checked against SciPy above)."""
    rng = np.random.default_rng(3)
    q = rng.normal(size=(7, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.normal(size=(7, 3)) * 10.0
    size = (0.6, 0.4, 0.2)
    corners = hull_corners_n(p, q, size)
    assert corners.shape == (7, 8, 3)
    for k in range(7):
        np.testing.assert_allclose(corners[k], box_corners_n(p[k], q[k], size), atol=1e-12)


def test_follow_radius_of_one_tumbling_module_is_its_half_diagonal() -> None:
    """Any rotation keeps a box corner at |c_b| = sqrt(l^2 + w^2 + h^2) / 2 from the body origin (the centroid of
    one module), so the follow radius is FRAMING_MARGIN times that, however far the module goes."""
    size = (0.457, 0.338, 0.254)
    angles = np.linspace(0.0, 6.0, 40)
    q = np.array([quat_from_euler(a, 0.5 * a, -a) for a in angles])
    p = np.column_stack([200.0 * angles, -50.0 + 0 * angles, 3.0 * angles])
    framing = replay_framing([_track("A", p, q, size)], np.arange(angles.size))
    assert math.isclose(framing.follow_radius, FRAMING_MARGIN * 0.5 * math.hypot(*size), rel_tol=1e-12)


def test_two_modules_in_line_and_a_transit_box_by_hand() -> None:
    """Two level modules D apart on North, heading North, travelling L North: the farthest corner from the
    midpoint is sqrt((D/2 + l/2)^2 + (w/2)^2 + (h/2)^2); all hulls of the run fill the box North
    [-l/2, L + D + l/2], East +-w/2, Down +-h/2 about the depth."""
    l, w, h = size = (0.6, 0.4, 0.2)
    D, L, depth = 3.0, 100.0, 5.0
    s = np.linspace(0.0, L, 11)
    level = np.tile([1.0, 0.0, 0.0, 0.0], (s.size, 1))
    a = _track("A", np.column_stack([s, 0 * s, depth + 0 * s]), level, size)
    b = _track("B", np.column_stack([s + D, 0 * s, depth + 0 * s]), level, size)
    framing = replay_framing([a, b], np.arange(s.size))
    far = math.sqrt((D / 2 + l / 2) ** 2 + (w / 2) ** 2 + (h / 2) ** 2)
    assert math.isclose(framing.follow_radius, FRAMING_MARGIN * far, rel_tol=1e-12)
    np.testing.assert_allclose(framing.run_centre_n, [(L + D) / 2, 0.0, depth], atol=EXACT)
    diagonal = math.sqrt((L + D + l) ** 2 + w**2 + h**2)
    assert math.isclose(framing.run_radius, FRAMING_MARGIN * diagonal / 2, rel_tol=1e-12)
