"""Scoring a simulated run against a measured one (spec 04)."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.validation.compare import compare_runs, default_signals, format_table
from murkit.validation.markers import BRACKET_MARKER_OFFSET_B

ZERO_TOL = 1e-12
"""Identical series resampled onto the same grid differ only by round-off."""

ESTIMATE_MU_BOUND = 0.01
"""m/s: DTW mu of surge estimated from 1 mm tracker noise (smoothed error ~0.005 m/s) against truth."""


def _run(t, delay=0.0, yaw0=0.2):
    """A straight run: 3 s at rest, then a first-order surge response to 0.4 m/s, and a slow yaw drift.

    Velocities are analytic; positions are their trapezoid integral (error O(dt^2), below 1e-6 m here).
    """
    s = t - delay
    u = np.where(s > 3.0, 0.4 * (1.0 - np.exp(-(s - 3.0) / 1.2)), 0.0)
    r = 0.02 * np.ones_like(t)
    yaw = yaw0 + 0.02 * s
    vx, vy = u * np.cos(yaw), u * np.sin(yaw)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * np.diff(t))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (vy[1:] + vy[:-1]) * np.diff(t))])
    z = np.zeros_like(t)
    return {
        "t": t, "A.x": x, "A.y": y, "A.z": z, "A.roll": z, "A.pitch": z, "A.yaw": yaw,
        "A.u": u, "A.v": z, "A.w": z, "A.p": z, "A.q": z, "A.r": r,
    }  # fmt: skip


def test_identical_runs_score_perfectly_and_constant_is_undefined():
    """A run against itself: mu = 0, MSE = 0, R = 1; the constant roll has no variance, so R is undefined."""
    t = np.arange(0.0, 12.0, 0.01)
    run = _run(t)
    c = compare_runs(run, run, ["A.u", "A.yaw", "A.speed", "A.roll"])
    for name in ("A.u", "A.yaw", "A.speed"):
        s = c.signal(name)
        assert s.dtw.mean_distance < ZERO_TOL and s.mse < ZERO_TOL
        assert s.pearson.r == pytest.approx(1.0, abs=1e-9)
    roll = c.signal("A.roll")
    assert roll.pearson.r is None and "variance" in roll.pearson.undefined_reason
    assert "undefined" in format_table(c) and "nan" not in format_table(c).lower()
    assert c.to_dict()["signals"]["A.roll"]["pearson_r"] is None
    assert c.signal("A.speed").unit == "m/s" and c.signal("A.yaw").unit == "rad"


def test_delayed_measurement_dtw_below_plain_error():
    """A measured run 0.3 s late: DTW's mu is far below the pointwise RMS error, which sees the delay."""
    t = np.arange(0.0, 12.0, 0.01)
    c = compare_runs(_run(t), _run(t, delay=0.3), ["A.u"])
    s = c.signal("A.u")
    assert s.dtw.mean_distance < 0.2 * np.sqrt(s.mse)
    assert s.pearson.r > 0.95


def test_measured_pose_only_gets_estimated_velocities():
    """A 200 Hz tracker log with only x, y, yaw (1 mm, 0.3 deg noise): u, v, r are estimated and match the
    analytic run; the yaw column wrapped to (-pi, pi] and offset by a turn compares equal."""
    t_sim = np.arange(0.0, 12.0, 0.02)
    t_meas = np.arange(0.0, 12.0, 0.005)
    truth = _run(t_meas, yaw0=0.2)
    rng = np.random.default_rng(2)
    measured = {
        "t": t_meas,
        "A.x": truth["A.x"] + rng.normal(0, 1e-3, t_meas.size),
        "A.y": truth["A.y"] + rng.normal(0, 1e-3, t_meas.size),
        "A.yaw": truth["A.yaw"] + 2 * np.pi + rng.normal(0, np.deg2rad(0.3), t_meas.size),
    }
    sim = _run(t_sim)
    assert default_signals(sim, measured) == ["A.yaw", "A.u", "A.v", "A.speed", "A.r"]
    c = compare_runs(sim, measured)
    assert set(c.estimated) == {"A.u", "A.v", "A.r"}
    assert c.dt == pytest.approx(0.02)
    assert c.signal("A.u").dtw.mean_distance < ESTIMATE_MU_BOUND
    assert c.signal("A.speed").dtw.mean_distance < ESTIMATE_MU_BOUND
    assert c.signal("A.yaw").dtw.mean_distance < np.deg2rad(0.5)  # one turn removed, noise of 0.3 deg left


def test_marker_offset_moves_simulated_velocities():
    """A turning body seen at the marker has u_Q = u - r p_y, v_Q = v + r p_x (rigid-body kinematics): with
    the bracket offset the simulated run matches that measured one exactly, without it it does not."""
    t = np.arange(0.0, 5.0, 0.01)
    sim = _run(t)
    sim["A.r"] = 0.3 + 0.1 * np.sin(t)
    sim["A.qw"], sim["A.qx"] = np.cos(sim["A.yaw"] / 2), np.zeros_like(t)
    sim["A.qy"], sim["A.qz"] = np.zeros_like(t), np.sin(sim["A.yaw"] / 2)
    px, py, _ = BRACKET_MARKER_OFFSET_B
    measured = {"t": t, "A.u": sim["A.u"] - sim["A.r"] * py, "A.v": sim["A.v"] + sim["A.r"] * px}
    moved = compare_runs(sim, measured, ["A.u", "A.v"], marker_offsets={"A": BRACKET_MARKER_OFFSET_B})
    raw = compare_runs(sim, measured, ["A.u", "A.v"])
    for name in ("A.u", "A.v"):
        assert moved.signal(name).mse < ZERO_TOL
        assert raw.signal(name).mse > 1e-3


def test_bad_requests_are_data_errors():
    """A missing signal names the measured file; disjoint time ranges and malformed names are refused."""
    t = np.arange(0.0, 2.0, 0.01)
    run = _run(t)
    with pytest.raises(DataError) as err:
        compare_runs(run, {"t": t, "A.u": run["A.u"]}, ["A.yaw"], measured_file="meas.csv")
    assert err.value.file == "meas.csv" and err.value.key == "A.yaw"
    with pytest.raises(DataError, match="overlap"):
        compare_runs(run, {**run, "t": t + 100.0}, ["A.u"])
    with pytest.raises(DataError, match="module"):
        compare_runs(run, run, ["speed"])
    c = compare_runs(run, {**run, "t": t + 100.0}, ["A.u"], measured_time_shift=-100.0)
    assert c.signal("A.u").mse < ZERO_TOL
