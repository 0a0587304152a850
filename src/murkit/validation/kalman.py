"""Velocities from measured poses: kinematic Kalman filter and RTS smoother (spec 04).

Constant-velocity model (spec 04, "Velocity from pose: kinematic Kalman filter"), state ``x = [p, v]`` with
``p`` the ``d`` measured coordinates (``d = 2`` for the horizontal plane, ``d = 1`` for heading)::

    F = [[1, dt], [0, 1]] (x) I_d          H = [I_d, 0]
    x- = F x                               P- = F P F^T + Q
    y = z - H x-    S = H P- H^T + R       K = P- H^T S^-1
    x = x- + K y                           P = (I - K H) P- (I - K H)^T + K R K^T      (Joseph form)

The spec leaves ``Q`` open; murkit uses the continuous white-noise-acceleration model with spectral density
``q`` (unit^2/s^3), ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (x) I_d``, which composes exactly over several
steps, so a longer interval and several short prediction steps give the same prior. ``R = sigma^2 I_d``.

The filter runs on the measurement timestamps with the step ``dt_k = t_k - t_{k-1}`` of each sample. Tracker
dropouts are predicted through, never updated: a missing sample (a gap in the timestamps) is a longer
prediction step, and a row whose measurement is NaN gets the prediction step only. The recursions are those of
``filterpy.kalman.KalmanFilter`` (its ``update`` is the Joseph form above) and its ``rts_smoother``
(Rauch-Tung-Striebel, for offline use).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from murkit.errors import DataError
from murkit.validation.messages import number


@dataclass(frozen=True, kw_only=True, slots=True)
class KinematicNoise:
    """Noise model of the constant-velocity filter (spec 04).

    Parameters
    ----------
    measurement_std : float
        Standard deviation of one measured coordinate, in the signal's unit (m for positions, rad for
        heading).
    accel_psd : float
        Spectral density ``q`` of the white acceleration driving the model, unit^2/s^3.
    initial_rate_std : float
        Standard deviation of the initial rate guess (zero), unit/s.
    """

    measurement_std: float
    accel_psd: float
    initial_rate_std: float = 1.0

    def __post_init__(self) -> None:
        for field in ("measurement_std", "accel_psd", "initial_rate_std"):
            value = getattr(self, field)
            if not (np.isfinite(value) and value > 0.0):
                raise DataError(f"{field} must be a positive finite number, got {number(value)}", key=field)


POSITION_NOISE = KinematicNoise(measurement_std=1e-3, accel_psd=0.05, initial_rate_std=1.0)
"""Default for tracker positions: 1 mm noise, accelerations of a few 0.1 m/s^2 (a BlueROV in a tank)."""

HEADING_NOISE = KinematicNoise(measurement_std=np.deg2rad(0.3), accel_psd=0.2, initial_rate_std=1.0)
"""Default for tracker heading: 0.3 deg noise, angular accelerations up to about 1 rad/s^2."""


@dataclass(frozen=True, kw_only=True, slots=True)
class KinematicEstimate:
    """Filtered or smoothed constant-velocity states at the measurement times.

    Parameters
    ----------
    t : (N,) array
        Sample times, s.
    position : (N, d) array
        Estimated coordinates, in the measurement's unit (m, or rad for an unwrapped heading).
    rate : (N, d) array
        Estimated rates, unit/s (NED velocity in m/s, or yaw rate in rad/s).
    covariance : (N, 2d, 2d) array
        State covariances, state order ``[p, v]``.
    updated : (N,) bool array
        Whether a measurement was used at the sample (False at dropouts).
    smoothed : bool
        True for RTS-smoothed, False for filtered estimates.
    """

    t: np.ndarray
    position: np.ndarray
    rate: np.ndarray
    covariance: np.ndarray
    updated: np.ndarray
    smoothed: bool


def cv_model(dt: float, dim: int, accel_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition ``F`` and process noise ``Q`` of the constant-velocity model over one step (spec 04).

    Parameters
    ----------
    dt : float
        Step, s (>= 0).
    dim : int
        Number of measured coordinates ``d``.
    accel_psd : float
        White-acceleration spectral density ``q``, unit^2/s^3.

    Returns
    -------
    F : (2d, 2d) array
        ``[[1, dt], [0, 1]] (x) I_d``.
    Q : (2d, 2d) array
        ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (x) I_d``.
    """
    eye = np.eye(dim)
    F = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), eye)
    Q = accel_psd * np.kron(np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]]), eye)
    return F, Q


def _as_measurements(t: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    if t.ndim != 1 or z.ndim != 2 or z.shape[0] != t.shape[0]:
        raise DataError(
            f"times (shape {' x '.join(map(str, t.shape))}) and measurements (shape "
            f"{' x '.join(map(str, z.shape))}) do not match",
            key="t",
        )
    if t.size < 2:
        raise DataError(f"need at least 2 samples, got {t.size}", key="t")
    if not np.all(np.isfinite(t)):
        raise DataError("time stamps must be finite", key="t")
    if np.any(np.diff(t) <= 0.0):
        k = int(np.argmax(np.diff(t) <= 0.0))
        raise DataError(
            f"time is not strictly increasing at sample {k + 1} (t = {number(t[k + 1], 's')})", key="t"
        )
    if not np.any(np.all(np.isfinite(z), axis=1)):
        raise DataError("no valid measurement (every row has NaN)", key="z")
    return t, z


def _run_filter(
    t: np.ndarray,
    z: np.ndarray,
    noise: KinematicNoise,
    x0: np.ndarray | None,
    P0: np.ndarray | None,
) -> tuple[KalmanFilter, np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray]:
    n, d = z.shape
    valid = np.all(np.isfinite(z), axis=1)
    kf = KalmanFilter(dim_x=2 * d, dim_z=d)
    kf.H = np.hstack([np.eye(d), np.zeros((d, d))])
    kf.R = noise.measurement_std**2 * np.eye(d)
    if x0 is None:
        x0 = np.concatenate([z[int(np.argmax(valid))], np.zeros(d)])
        if P0 is None:
            var = np.concatenate(
                [np.full(d, noise.measurement_std**2), np.full(d, noise.initial_rate_std**2)]
            )
            P0 = np.diag(var)
    if P0 is None:
        raise DataError("an initial covariance P0 is needed with an explicit initial state x0", key="P0")
    kf.x = np.asarray(x0, dtype=float).reshape(2 * d).copy()
    kf.P = np.asarray(P0, dtype=float).reshape(2 * d, 2 * d).copy()
    dts = np.concatenate([[0.0], np.diff(t)])
    Fs, Qs = zip(*(cv_model(float(dt), d, noise.accel_psd) for dt in dts), strict=True)
    zs = [z[k] if valid[k] else None for k in range(n)]
    means, covs, _, _ = kf.batch_filter(zs, Fs=list(Fs), Qs=list(Qs))
    return kf, np.asarray(means), np.asarray(covs), list(Fs), list(Qs), valid


def kalman_filter_cv(
    t: np.ndarray,
    z: np.ndarray,
    noise: KinematicNoise,
    *,
    x0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
) -> KinematicEstimate:
    """Constant-velocity Kalman filter with Joseph-form update on measured coordinates (spec 04).

    Parameters
    ----------
    t : (N,) array
        Strictly increasing sample times, s. Gaps (missing samples) are predicted through.
    z : (N,) or (N, d) array
        Measured coordinates (m, or rad); a row with NaN is a dropout: predicted, not updated.
    noise : KinematicNoise
        Measurement and process noise.
    x0 : (2d,) array, optional
        Initial state ``[p, v]`` at ``t[0]`` before the first update. Default: the first valid measurement and
        zero rate, with ``P0 = diag(sigma^2, initial_rate_std^2)``.
    P0 : (2d, 2d) array, optional
        Initial covariance (required with ``x0``).

    Returns
    -------
    KinematicEstimate
        Filtered states at ``t``.

    Raises
    ------
    DataError
        If times are not strictly increasing, shapes disagree or no sample is valid.
    """
    t, z = _as_measurements(t, z)
    d = z.shape[1]
    _, means, covs, _, _, valid = _run_filter(t, z, noise, x0, P0)
    return KinematicEstimate(
        t=t, position=means[:, :d], rate=means[:, d:], covariance=covs, updated=valid, smoothed=False
    )


def rts_smoother_cv(
    t: np.ndarray,
    z: np.ndarray,
    noise: KinematicNoise,
    *,
    x0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
) -> KinematicEstimate:
    """Rauch-Tung-Striebel smoother over :func:`kalman_filter_cv` (spec 04: offline, the better tool).

    Backward pass ``P-_{k+1} = F P_k F^T + Q``, ``C_k = P_k F^T (P-_{k+1})^-1``,
    ``x_k^s = x_k + C_k (x_{k+1}^s - F x_k)``, ``P_k^s = P_k + C_k (P_{k+1}^s - P-_{k+1}) C_k^T`` with the
    step's own ``F``, ``Q`` (``filterpy.kalman.KalmanFilter.rts_smoother``).

    Parameters
    ----------
    t : (N,) array
        Strictly increasing sample times, s.
    z : (N,) or (N, d) array
        Measured coordinates; NaN rows are dropouts.
    noise : KinematicNoise
        Measurement and process noise.
    x0, P0 : arrays, optional
        As for :func:`kalman_filter_cv`.

    Returns
    -------
    KinematicEstimate
        Smoothed states at ``t``.
    """
    t, z = _as_measurements(t, z)
    d = z.shape[1]
    kf, means, covs, Fs, Qs, valid = _run_filter(t, z, noise, x0, P0)
    xs, Ps, _, _ = kf.rts_smoother(means, covs, Fs=Fs, Qs=Qs)
    return KinematicEstimate(
        t=t, position=xs[:, :d], rate=xs[:, d:], covariance=Ps, updated=valid, smoothed=True
    )


def unwrap_finite(angle: np.ndarray) -> np.ndarray:
    """Unwrap an angle series (rad) across its finite samples, leaving NaN dropouts in place.

    Parameters
    ----------
    angle : (N,) array
        Angle, rad, possibly wrapped to (-pi, pi] and with NaN rows.

    Returns
    -------
    (N,) array
        Continuous angle, rad.
    """
    a = np.asarray(angle, dtype=float).copy()
    ok = np.isfinite(a)
    a[ok] = np.unwrap(a[ok])
    return a


def estimate_planar_motion(
    t: np.ndarray,
    x_n: np.ndarray,
    y_n: np.ndarray,
    yaw: np.ndarray,
    *,
    position_noise: KinematicNoise = POSITION_NOISE,
    heading_noise: KinematicNoise = HEADING_NOISE,
    smooth: bool = True,
) -> dict[str, np.ndarray]:
    """Planar velocities and yaw rate from a tracked pose (spec 04: estimate velocities from measured poses).

    The NED position ``(x, y)`` and the unwrapped heading are filtered (or RTS-smoothed) separately with the
    constant-velocity model; the NED velocity is rotated into the body frame by the estimated heading,
    ``u = cos(psi) x_dot + sin(psi) y_dot``, ``v = -sin(psi) x_dot + cos(psi) y_dot`` (planar motion: roll and
    pitch held near zero, spec 04).

    Parameters
    ----------
    t : (N,) array
        Sample times, s.
    x_n, y_n : (N,) arrays
        Tracked position in NED, m (NaN at dropouts).
    yaw : (N,) array
        Tracked heading, rad (NaN at dropouts; wrapping is undone).
    position_noise, heading_noise : KinematicNoise
        Noise models of the two filters.
    smooth : bool
        RTS-smooth (offline, default) or only filter (causal).

    Returns
    -------
    dict of str to (N,) array
        ``x``, ``y`` (m), ``yaw`` (rad, unwrapped), ``u``, ``v`` (body frame, m/s), ``r`` (rad/s),
        ``x_dot``, ``y_dot`` (NED, m/s).
    """
    estimator = rts_smoother_cv if smooth else kalman_filter_cv
    pos = estimator(t, np.column_stack([x_n, y_n]), position_noise)
    head = estimator(t, unwrap_finite(yaw), heading_noise)
    psi = head.position[:, 0]
    xd, yd = pos.rate[:, 0], pos.rate[:, 1]
    return {
        "x": pos.position[:, 0],
        "y": pos.position[:, 1],
        "yaw": psi,
        "u": np.cos(psi) * xd + np.sin(psi) * yd,
        "v": -np.sin(psi) * xd + np.cos(psi) * yd,
        "r": head.rate[:, 0],
        "x_dot": xd,
        "y_dot": yd,
    }
