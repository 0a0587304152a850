"""Alignment of 50 Hz commands and 200 Hz poses on timestamps (spec 04, "Data logs")."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.validation.align import (
    align_commands_and_poses,
    common_grid,
    resample_linear,
    resample_zoh,
)

EXACT_TOL = 1e-9
"""Linear interpolation of a linear signal is exact up to round-off of O(10) values."""


def test_zero_order_hold_by_hand():
    """Commands at 0, 0.02, 0.04 s: a grid time takes the last command issued at or before it."""
    t = np.array([0.0, 0.02, 0.04])
    pwm = np.array([1500.0, 1600.0, 1700.0])
    grid = np.array([-0.01, 0.0, 0.005, 0.02, 0.035, 0.04, 0.1])
    out = resample_zoh(t, pwm, grid)
    assert np.isnan(out[0])
    assert np.array_equal(out[1:], [1500.0, 1500.0, 1600.0, 1600.0, 1700.0, 1700.0])


def test_linear_resampling_and_angles():
    """A linear pose is reproduced exactly; a heading that wraps at +-pi is interpolated across the wrap."""
    t = np.arange(0.0, 1.0, 0.005)
    grid = np.linspace(0.1, 0.9, 37)
    assert np.allclose(resample_linear(t, 2.0 + 0.3 * t, grid), 2.0 + 0.3 * grid, atol=EXACT_TOL)
    psi = 3.0 + 1.0 * t  # passes pi at t ~ 0.14
    wrapped = np.angle(np.exp(1j * psi))
    assert np.allclose(resample_linear(t, wrapped, grid, angle=True), 3.0 + grid, atol=EXACT_TOL)
    # NaN samples (dropouts) are bridged, or refused beyond max_gap
    x = 0.3 * t
    x[40:60] = np.nan
    assert np.allclose(resample_linear(t, x, grid), 0.3 * grid, atol=EXACT_TOL)
    gapped = resample_linear(t, x, grid, max_gap=0.05)
    inside = (grid > t[39]) & (grid < t[60])
    assert np.isnan(gapped[inside]).all() and np.isfinite(gapped[~inside]).all()


def test_align_50hz_commands_and_200hz_poses_on_offset_clocks():
    """Commands at 50 Hz on a clock 0.013 s behind the tracker, poses at 200 Hz: after alignment the held PWM
    switches at the grid time of the step (command clock + offset) and the poses are the analytic ones."""
    t_pose = 100.0 + np.arange(0.0, 4.0, 0.005)
    x = 0.25 * (t_pose - 100.0)
    t_cmd = 100.0 - 0.013 + np.arange(0.0, 4.5, 0.02)
    pwm = np.where(t_cmd + 0.013 >= 101.0, 1700.0, 1500.0)
    out = align_commands_and_poses(t_cmd, {"A.pwm1": pwm}, t_pose, {"A.x": x}, cmd_clock_offset=0.013)
    grid = out["t"]
    assert grid[0] == pytest.approx(100.0) and np.allclose(np.diff(grid), 0.005)
    assert np.allclose(out["A.x"], 0.25 * (grid - 100.0), atol=EXACT_TOL)
    switch = grid[np.argmax(out["A.pwm1"] > 1600.0)]
    assert switch == pytest.approx(101.0, abs=1e-6)
    assert set(np.unique(out["A.pwm1"])) == {1500.0, 1700.0}


def test_refuses_non_monotonic_time_and_no_overlap():
    """Time going backwards, mismatched lengths, or disjoint streams are DataErrors naming the column."""
    t = np.array([0.0, 0.1, 0.05, 0.2])
    with pytest.raises(DataError) as err:
        align_commands_and_poses(t, {"c": np.zeros(4)}, np.arange(4) * 0.1, {"x": np.zeros(4)})
    assert err.value.key == "t_cmd" and "strictly increasing" in str(err.value)
    with pytest.raises(DataError) as err:
        align_commands_and_poses(
            np.arange(4) * 0.1, {"c": np.zeros(3)}, np.arange(4) * 0.1, {"x": np.zeros(4)}
        )
    assert err.value.key == "c"
    with pytest.raises(DataError, match="overlap"):
        common_grid([np.array([0.0, 1.0]), np.array([2.0, 3.0])], 0.1)
