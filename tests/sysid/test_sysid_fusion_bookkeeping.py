"""WLS fusion of repeated runs (spec 03 step 2) and the rig's force bookkeeping (step 3) against hand
computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from murkit.errors import ParameterError
from murkit.sysid.bookkeeping import BracketDrag, hull_drag, thrust_from_tow, total_force
from murkit.sysid.fusion import RunPoint, fuse_runs, group_by_speed, scale_factor, wls_fuse

EXACT_TOL = 1e-12
"""Hand-computed small cases: round-off only."""


def test_wls_fusion_of_three_scalars_hand_case() -> None:
    """mu = (1, 2, 4), P = (1, 2, 4): P = 1 / (1 + 1/2 + 1/4) = 4/7, x = P (1 + 1 + 1) = 12/7."""
    x, P = wls_fuse(np.array([1.0, 2.0, 4.0]), np.array([1.0, 2.0, 4.0]))
    assert float(P) == pytest.approx(4.0 / 7.0, abs=EXACT_TOL)
    assert float(x) == pytest.approx(12.0 / 7.0, abs=EXACT_TOL)


def test_wls_fusion_of_two_vectors_hand_case() -> None:
    """P1 = diag(1, 2), P2 = [[2, 1], [1, 2]]; mu1 = (1, 0), mu2 = (0, 3).

    P1^-1 = diag(1, 1/2), P2^-1 = [[2, -1], [-1, 2]] / 3, sum = [[5/3, -1/3], [-1/3, 7/6]], det = 35/18 - 1/9
    = 11/6, P = (6/11) [[7/6, 1/3], [1/3, 5/3]] = [[7/11, 2/11], [2/11, 10/11]];
    P1^-1 mu1 + P2^-1 mu2 = (1, 0) + (-1, 2) = (0, 2), x = P (0, 2) = (4/11, 20/11).
    """
    mu = np.array([[1.0, 0.0], [0.0, 3.0]])
    cov = np.array([[[1.0, 0.0], [0.0, 2.0]], [[2.0, 1.0], [1.0, 2.0]]])
    x, P = wls_fuse(mu, cov)
    np.testing.assert_allclose(P, np.array([[7, 2], [2, 10]]) / 11.0, atol=EXACT_TOL)
    np.testing.assert_allclose(x, np.array([4, 20]) / 11.0, atol=EXACT_TOL)


def test_exact_runs_dominate_fusion() -> None:
    """A zero-variance run is exact: the fused value is its value and P = 0."""
    x, P = wls_fuse(np.array([3.0, 5.0]), np.array([0.0, 1.0]))
    assert float(x) == 3.0 and float(P) == 0.0


def test_scale_factor_hand_case_and_inflated_fusion() -> None:
    """mu = (0, 2), P = (1, 1): x = 1, chi^2 = 2, S^2 = 2; fused P = 0.5 x 2 = 1 (PDG scale factor)."""
    assert scale_factor(np.array([0.0, 2.0]), np.array([1.0, 1.0]), 1.0) == pytest.approx(math.sqrt(2.0))
    pts = [
        RunPoint(label="a", speed=0.5, mean=0.0, variance=1.0),
        RunPoint(label="b", speed=0.5, mean=2.0, variance=1.0),
    ]
    (inflated,) = fuse_runs(pts)
    (plain,) = fuse_runs(pts, inflate=False)
    assert inflated.mean == pytest.approx(1.0) and plain.mean == pytest.approx(1.0)
    assert plain.variance == pytest.approx(0.5) and inflated.variance == pytest.approx(1.0)
    # consistent runs are not deflated (S < 1 leaves P alone)
    (consistent,) = fuse_runs([RunPoint(label="a", speed=0.5, mean=1.0, variance=1.0),
                               RunPoint(label="b", speed=0.5, mean=1.1, variance=1.0)])  # fmt: skip
    assert consistent.variance == pytest.approx(0.5)


def test_group_by_speed_joins_runs_within_tolerance() -> None:
    """0.200, 0.203 and 0.205 m/s are one speed (3 % tolerance); 0.35 another."""
    pts = [RunPoint(label=str(u), speed=u, mean=1.0, variance=1.0) for u in (0.35, 0.2, 0.205, 0.203)]
    groups = group_by_speed(pts)
    assert [sorted(p.speed for p in g) for g in groups] == [[0.2, 0.203, 0.205], [0.35]]


def test_total_force_hand_case() -> None:
    """f_m1 = 3, f_m2 = 2, f_m3 = 4 N at phi = 60 deg: 3 + 2 - 4 cos 60 = 3 N."""
    assert float(
        total_force(np.array(3.0), np.array(2.0), np.array(4.0), math.radians(60.0))
    ) == pytest.approx(3.0)


def test_bracket_drag_table_p6_hand_values() -> None:
    """f_B(0.5) = 25.06 x 0.25 + 4 x 0.5 = 8.265 N, odd in u."""
    br = BracketDrag()
    assert float(br.force(0.5)) == pytest.approx(8.265, abs=EXACT_TOL)
    assert float(br.force(-0.5)) == pytest.approx(-8.265, abs=EXACT_TOL)


def test_hull_drag_and_thrust_bookkeeping_hand_case() -> None:
    """At 0.5 m/s: total 20 N -> hull 20 - 8.265 = 11.735 N; a tow reading 5 N with 11.735 N of hull drag means
    tau = 8.265 + 11.735 - 5 = 15 N of thrust."""
    br = BracketDrag()
    assert float(hull_drag(20.0, 0.5, br)) == pytest.approx(11.735, abs=EXACT_TOL)
    assert float(thrust_from_tow(5.0, 0.5, 11.735, br)) == pytest.approx(15.0, abs=EXACT_TOL)


def test_negative_bracket_coefficients_are_refused() -> None:
    """Bracket drag coefficients are magnitudes (>= 0)."""
    with pytest.raises(ParameterError):
        BracketDrag(quadratic=-1.0)
