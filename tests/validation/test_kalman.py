"""Kinematic Kalman filter and RTS smoother (spec 04, "Velocity from pose")."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from murkit.errors import DataError
from murkit.validation.kalman import (
    KinematicNoise,
    cv_model,
    estimate_planar_motion,
    kalman_filter_cv,
    rts_smoother_cv,
)

EXACT_TOL = 1e-12
"""Float evaluation of rational hand computations: a few ulps of O(1) numbers."""

COMPOSE_TOL = 1e-9
"""Two algebraically equal filter runs differ only by round-off accumulated over a few hundred steps."""

VELOCITY_RMS_BOUND = 0.015
"""m/s: 5 % of the 0.3 m/s track speed; 1 mm tracker noise at 200 Hz gives about 0.009 m/s smoothed."""

YAW_RATE_RMS_BOUND = 0.05
"""rad/s: 10 % of the 0.5 rad/s turn rate; 0.3 deg heading noise at 200 Hz gives about 0.02 rad/s smoothed."""

SPEED_RMS_BOUND = 0.01
"""m/s: 2.5 % of the 0.4 m/s speed; the position noise alone gives well under 0.01 m/s."""

MEAN_VELOCITY_BOUND = 2e-3
"""m/s: the run-averaged smoothed velocity is an average of ~2000 estimates, far tighter than each one."""


# ----------------------------------------------------------------------------------------------------------
# Hand computation: the spec-04 equations written out for one axis with exact rational arithmetic. The planar
# model is two decoupled copies of this (F, Q, H, R are Kronecker products with I2).
# ----------------------------------------------------------------------------------------------------------
def _mat_mul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(len(B))) for j in range(len(B[0]))] for i in range(len(A))]


def _transpose(A):
    return [list(r) for r in zip(*A, strict=True)]


def _hand_axis(p0, v0, P0, zs, dt, q, r):
    """Exact filter for one axis: prior (p0, v0, P0 2x2), measurements zs at t = k dt; step 0 update-only."""
    x = [[p0], [v0]]
    P = [row[:] for row in P0]
    out = []
    for k, z in enumerate(zs):
        if k > 0:
            F = [[1, dt], [0, 1]]
            Q = [[q * dt**3 / 3, q * dt**2 / 2], [q * dt**2 / 2, q * dt]]
            x = _mat_mul(F, x)
            FP = _mat_mul(F, P)
            P = [
                [FP_ij + Q_ij for FP_ij, Q_ij in zip(a, b, strict=True)]
                for a, b in zip(_mat_mul(FP, _transpose(F)), Q, strict=True)
            ]
        # H = [1, 0]: S = P00 + r, K = [P00, P10] / S
        S = P[0][0] + r
        K = [P[0][0] / S, P[1][0] / S]
        y = z - x[0][0]
        x = [[x[0][0] + K[0] * y], [x[1][0] + K[1] * y]]
        # (I - K H) P-, equal to the Joseph form for the optimal gain in exact arithmetic
        IKH = [[1 - K[0], 0], [-K[1], 1]]
        P = _mat_mul(IKH, P)
        out.append((x[0][0], x[1][0], P))
    return out


def test_filter_matches_hand_computed_two_steps():
    """Two planar steps (update at t=0, predict 0.5 s + update) equal the exact rational hand computation.

    First update by hand: prior variance 1, R = 1/4 -> K = 4/5, so p = 4/5 z0 and the posterior variance
    is 1/5.
    """
    dt, q, sigma = Fraction(1, 2), Fraction(6, 5), Fraction(1, 2)
    z = [(Fraction(1, 5), Fraction(-1, 10)), (Fraction(9, 10), Fraction(-2, 5))]
    v0 = (Fraction(1), Fraction(-1))
    P0 = [[Fraction(1), Fraction(0)], [Fraction(0), Fraction(1)]]
    noise = KinematicNoise(measurement_std=float(sigma), accel_psd=float(q))
    est = kalman_filter_cv(
        np.array([0.0, float(dt)]),
        np.array([[float(a) for a in row] for row in z]),
        noise,
        x0=np.array([0.0, 0.0, float(v0[0]), float(v0[1])]),
        P0=np.eye(4),
    )
    for axis in range(2):
        hand = _hand_axis(Fraction(0), v0[axis], P0, [row[axis] for row in z], dt, q, sigma**2)
        for k, (p, v, P) in enumerate(hand):
            assert est.position[k, axis] == pytest.approx(float(p), abs=EXACT_TOL)
            assert est.rate[k, axis] == pytest.approx(float(v), abs=EXACT_TOL)
            idx = [axis, 2 + axis]
            got = est.covariance[k][np.ix_(idx, idx)]
            assert np.allclose(got, np.array(P, dtype=float), atol=EXACT_TOL, rtol=0)
    # the literal first step
    assert est.position[0, 0] == pytest.approx(0.8 * 0.2, abs=EXACT_TOL)
    assert est.covariance[0][0, 0] == pytest.approx(0.2, abs=EXACT_TOL)
    assert est.rate[0, 0] == pytest.approx(1.0, abs=EXACT_TOL)  # no position-velocity correlation yet


def test_cv_model_is_spec_kronecker_form():
    """F = [[1, dt], [0, 1]] (x) I2 and Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (x) I2, written out by hand."""
    F, Q = cv_model(0.2, 2, 3.0)
    F_hand = np.array([[1, 0, 0.2, 0], [0, 1, 0, 0.2], [0, 0, 1, 0], [0, 0, 0, 1]])
    q11, q12, q22 = 3.0 * 0.008 / 3, 3.0 * 0.04 / 2, 3.0 * 0.2
    Q_hand = np.array([[q11, 0, q12, 0], [0, q11, 0, q12], [q12, 0, q22, 0], [0, q12, 0, q22]])
    assert np.allclose(F, F_hand, atol=EXACT_TOL)
    assert np.allclose(Q, Q_hand, atol=EXACT_TOL)


def test_dropout_rows_are_predicted_not_updated():
    """At a NaN row the posterior is the pure prediction F x, F P F^T + Q of the previous posterior."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 1.0, 0.005)
    z = np.column_stack([0.3 * t, -0.1 * t]) + rng.normal(0.0, 1e-3, (t.size, 2))
    z[50:60] = np.nan
    noise = KinematicNoise(measurement_std=1e-3, accel_psd=0.05)
    est = kalman_filter_cv(t, z, noise)
    assert not est.updated[50:60].any() and est.updated[:50].all()
    F, Q = cv_model(0.005, 2, 0.05)
    x_prev = np.concatenate([est.position[49], est.rate[49]])
    x_pred = F @ x_prev
    P_pred = F @ est.covariance[49] @ F.T + Q
    assert np.allclose(np.concatenate([est.position[50], est.rate[50]]), x_pred, atol=COMPOSE_TOL)
    assert np.allclose(est.covariance[50], P_pred, atol=COMPOSE_TOL)
    # the uncertainty grows through the dropout and shrinks at the first update after it
    assert est.covariance[59][0, 0] > est.covariance[50][0, 0] > est.covariance[49][0, 0]
    assert est.covariance[60][0, 0] < est.covariance[59][0, 0]


def test_missing_timestamps_equal_nan_rows():
    """A gap in the timestamps is predicted through: same estimates as NaN rows at the missing stamps.

    The white-noise-acceleration Q composes exactly (F(a) Q(b) F(a)^T + Q(a) = Q(a + b)), so one long
    prediction and several short ones give the same prior.
    """
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 2.0, 0.005)
    z = np.column_stack([np.sin(t), 0.2 * t]) + rng.normal(0.0, 1e-3, (t.size, 2))
    gap = slice(100, 140)
    z_nan = z.copy()
    z_nan[gap] = np.nan
    keep = np.ones(t.size, bool)
    keep[gap] = False
    noise = KinematicNoise(measurement_std=1e-3, accel_psd=0.5)
    with_nan = kalman_filter_cv(t, z_nan, noise)
    with_gap = kalman_filter_cv(t[keep], z[keep], noise)
    assert np.allclose(with_nan.position[keep], with_gap.position, atol=COMPOSE_TOL)
    assert np.allclose(with_nan.rate[keep], with_gap.rate, atol=COMPOSE_TOL)
    smoothed_nan = rts_smoother_cv(t, z_nan, noise)
    smoothed_gap = rts_smoother_cv(t[keep], z[keep], noise)
    assert np.allclose(smoothed_nan.rate[keep], smoothed_gap.rate, atol=COMPOSE_TOL)


def test_rts_smoother_beats_filter_and_recovers_velocity():
    """Noisy constant-velocity track with dropouts: the smoother's velocity error is below the filter's, and
    the smoother recovers the true velocity (reference: the track's known constant velocity)."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 10.0, 0.005)
    v_true = np.array([0.3, -0.1])
    p_true = np.array([1.0, 2.0]) + np.outer(t, v_true)
    z = p_true + rng.normal(0.0, 1e-3, p_true.shape)
    z[500:520] = np.nan  # NaN rows
    keep = np.ones(t.size, bool)
    keep[1000:1040] = False  # missing samples
    noise = KinematicNoise(measurement_std=1e-3, accel_psd=0.05)
    filt = kalman_filter_cv(t[keep], z[keep], noise)
    smooth = rts_smoother_cv(t[keep], z[keep], noise)
    settled = filt.t > 1.0  # after the filter's initial transient from the zero-velocity prior
    err_f = np.sqrt(np.mean((filt.rate[settled] - v_true) ** 2))
    err_s = np.sqrt(np.mean((smooth.rate[settled] - v_true) ** 2))
    assert err_s < 0.75 * err_f
    assert err_s < VELOCITY_RMS_BOUND
    assert np.all(np.abs(np.mean(smooth.rate, axis=0) - v_true) < MEAN_VELOCITY_BOUND)
    pos_err_s = np.sqrt(np.mean((smooth.position - p_true[keep]) ** 2))
    assert pos_err_s < 1e-3  # 1 mm: smoothing also reduces the position noise below the tracker's 1 mm


def test_planar_motion_on_a_circle_through_yaw_wrap():
    """A circle at constant speed V and yaw rate w: u = V, v = 0, r = w (kinematics), across +-pi wraps."""
    V, w = 0.4, 0.5
    t = np.arange(0.0, 16.0, 0.005)
    psi = -3.0 + w * t  # passes through +pi, so the wrapped heading jumps
    x = (V / w) * np.sin(psi)
    y = -(V / w) * np.cos(psi)
    rng = np.random.default_rng(11)
    noisy = dict(
        x=x + rng.normal(0, 1e-3, t.size),
        y=y + rng.normal(0, 1e-3, t.size),
        yaw=np.angle(np.exp(1j * (psi + rng.normal(0, np.deg2rad(0.3), t.size)))),
    )
    est = estimate_planar_motion(t, noisy["x"], noisy["y"], noisy["yaw"])
    inner = (t > 0.5) & (t < 15.5)  # away from the smoother's end effects
    assert np.sqrt(np.mean((est["u"][inner] - V) ** 2)) < SPEED_RMS_BOUND
    assert np.sqrt(np.mean(est["v"][inner] ** 2)) < SPEED_RMS_BOUND
    assert np.sqrt(np.mean((est["r"][inner] - w) ** 2)) < YAW_RATE_RMS_BOUND
    assert est["yaw"][-1] - est["yaw"][0] == pytest.approx(w * t[-1], abs=0.01)  # unwrapped


def test_bad_time_is_refused():
    """Non-increasing times and all-NaN measurements give a DataError, never a silent result."""
    noise = KinematicNoise(measurement_std=1e-3, accel_psd=0.05)
    with pytest.raises(DataError, match="strictly increasing"):
        kalman_filter_cv(np.array([0.0, 0.1, 0.1]), np.zeros(3), noise)
    with pytest.raises(DataError, match="no valid"):
        kalman_filter_cv(np.array([0.0, 0.1]), np.full(2, np.nan), noise)
    with pytest.raises(DataError):
        KinematicNoise(measurement_std=0.0, accel_psd=1.0)
