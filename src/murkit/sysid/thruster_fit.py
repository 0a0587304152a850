"""Thruster identification (spec 03, "Propulsion chain" and identification step 5; table P6).

- **PWM -> RPM** (the ESC holds RPM regardless of inflow): ``RPM = a (PWM - 1525)^b + c`` forward, mirrored in
  reverse, fitted on ``x = |PWM - 1500| - 25`` and ``|RPM|`` outside the dead zone (points inside it are left
  out). Bounded nonlinear least squares (``a > 0``, ``0 < b <= 3``); intervals first order.
- **Thrust coefficient** ``K_T = 4 pi^2 tau / (rho |omega| omega D^4) = tau / (rho |n| n D^4)`` (``n`` in
  rev/s) and advance ratio ``J = 2 pi u_a / (omega D) = u_a / (n D)``; ``K_T(J) = alpha0 + alpha1 J`` by
  linear least squares with Student-t intervals.
- **Thrust-loss map**: with ``tau = rho D^4 n^2 (alpha0 + alpha1 J)`` the loss against bollard pull at the
  same PWM is ``L(PWM, u_a) = -alpha1 rho D^3 n(PWM) u_a`` (N), relative loss ``-alpha1 J / alpha0``; bands by
  the delta method over ``(alpha0, alpha1, a, b, c)``, the two fits taken as independent, with the Student-t
  quantile of the smaller residual degrees of freedom (conservative).
- **Static maps** on bollard-pull data, compared by ``R^2`` on the same points: ``tau = K_T0 rho D^4 |n| n``
  (spec's ``tau = K_T rho D^4 |omega| omega`` with ``omega`` in rev/s, consistent with the ``K_T`` definition
  above) and ``tau = K_L dPWM + K_Q |dPWM| dPWM``, ``dPWM = PWM - 1500`` (``K_L, K_Q >= 0``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from murkit.sysid.defaults import DEFAULT_CONFIDENCE, DEFAULT_OUTLIER_ALPHA
from murkit.sysid.lsq import LsqFit, fit_least_squares, prediction_band

NEUTRAL_US = 1500.0
"""Neutral PWM, us (table P6)."""
DEAD_ZONE_US = 25.0
"""Dead-zone half width, us (table P6)."""
T200_DIAMETER = 0.076
"""T200 propeller diameter, m (manufacturer's figure, spec 03)."""
DELTA_STEP = 1e-6
"""Relative step of the central differences in the delta method (smooth functions of a few parameters)."""


# --- PWM -> RPM ---------------------------------------------------------------------------------------------
def pwm_offset(
    pwm_us: np.ndarray, *, neutral_us: float = NEUTRAL_US, dead_zone_us: float = DEAD_ZONE_US
) -> np.ndarray:
    """Distance beyond the dead-zone edge ``x = |PWM - neutral| - dead_zone``, us (negative inside it)."""
    return np.asarray(np.abs(np.asarray(pwm_us, dtype=float) - neutral_us) - dead_zone_us)


def rpm_model(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``|RPM| = a x^b + c`` for (3,) ``theta = [a, b, c]`` and (n,) ``x >= 0`` (us); returns (n,) RPM."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, None)
    return np.asarray(theta[0] * x ** theta[1] + theta[2])


def rpm_jacobian(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``d|RPM|/d[a, b, c] = [x^b, a x^b ln x, 1]`` (0 for the log term at ``x = 0``), shape (n, 3)."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, None)
    xb = x ** theta[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        dlog = np.where(x > 0.0, theta[0] * xb * np.log(np.where(x > 0.0, x, 1.0)), 0.0)
    return np.column_stack([xb, dlog, np.ones_like(x)])


@dataclass(frozen=True, kw_only=True, slots=True)
class RpmMapFit:
    """Fitted ``RPM = a (|PWM - neutral| - dead_zone)^b + c`` (mirrored in reverse).

    Attributes
    ----------
    fit : LsqFit
        Names ``("a", "b", "c")``; data ``x`` (us) and ``|RPM|``.
    neutral_us, dead_zone_us : float
        The PWM convention used.
    """

    fit: LsqFit
    neutral_us: float = NEUTRAL_US
    dead_zone_us: float = DEAD_ZONE_US

    def rpm(self, pwm_us: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Signed RPM at the given PWMs (0 inside the dead zone); ``theta`` overrides the fit's parameters."""
        th = self.fit.params if theta is None else theta
        pwm = np.asarray(pwm_us, dtype=float)
        x = pwm_offset(pwm, neutral_us=self.neutral_us, dead_zone_us=self.dead_zone_us)
        mag = rpm_model(th, x)
        return np.asarray(np.where(x > 0.0, np.sign(pwm - self.neutral_us) * mag, 0.0))

    def band(self, pwm_us: np.ndarray) -> tuple[np.ndarray, ...]:
        """``|RPM|`` with its confidence band at (m,) PWMs outside the dead zone."""
        x = pwm_offset(pwm_us, neutral_us=self.neutral_us, dead_zone_us=self.dead_zone_us)
        return prediction_band(self.fit, rpm_jacobian, rpm_model, x)


def fit_rpm_map(
    pwm_us: np.ndarray,
    rpm: np.ndarray,
    *,
    variances: np.ndarray | None = None,
    neutral_us: float = NEUTRAL_US,
    dead_zone_us: float = DEAD_ZONE_US,
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
) -> RpmMapFit:
    """Fit the PWM -> RPM map on steady points outside the dead zone (module docstring).

    Parameters
    ----------
    pwm_us : (n,) array
        Commands, us (forward and/or reverse).
    rpm : (n,) array
        Measured shaft speeds, rev/min (signed or magnitudes; magnitudes are fitted).
    variances : (n,) array, optional
        Variances of the RPM points.
    neutral_us, dead_zone_us : float
        PWM convention.
    outlier_alpha, confidence : float
        As in :func:`murkit.sysid.lsq.fit_least_squares`.

    Returns
    -------
    RpmMapFit
    """
    x = pwm_offset(pwm_us, neutral_us=neutral_us, dead_zone_us=dead_zone_us)
    y = np.abs(np.asarray(rpm, dtype=float))
    keep = x > 0.0
    if keep.sum() < 4:
        raise ValueError(f"{int(keep.sum())} points outside the dead zone; the RPM map needs at least 4")
    xs, ys = x[keep], y[keep]
    var = None if variances is None else np.asarray(variances, dtype=float)[keep]
    # Start: b = 0.5, then a and c by linear least squares.
    A = np.column_stack([xs**0.5, np.ones_like(xs)])
    a0, c0 = np.linalg.lstsq(A, ys, rcond=None)[0]
    fit = fit_least_squares(
        rpm_model,
        rpm_jacobian,
        xs,
        ys,
        names=("a", "b", "c"),
        x0=np.array([max(a0, 1e-3), 0.5, c0]),
        lower=np.array([1e-9, 1e-6, -np.inf]),
        upper=np.array([np.inf, 3.0, np.inf]),
        variances=var,
        outlier_alpha=outlier_alpha,
        confidence=confidence,
    )
    return RpmMapFit(fit=fit, neutral_us=neutral_us, dead_zone_us=dead_zone_us)


# --- K_T(J) -------------------------------------------------------------------------------------------------
def thrust_coefficient(
    thrust: np.ndarray | float, rpm: np.ndarray | float, rho: float, diameter: float
) -> np.ndarray:
    """``K_T = tau / (rho |n| n D^4)``, ``n = RPM / 60`` rev/s (module docstring); arrays broadcast."""
    n = np.asarray(rpm, dtype=float) / 60.0
    return np.asarray(np.asarray(thrust, dtype=float) / (rho * np.abs(n) * n * diameter**4))


def advance_ratio(u_a: np.ndarray | float, rpm: np.ndarray | float, diameter: float) -> np.ndarray:
    """``J = u_a / (n D)``, ``n = RPM / 60`` (inflow ``u_a`` in m/s along the thruster axis)."""
    n = np.asarray(rpm, dtype=float) / 60.0
    return np.asarray(np.asarray(u_a, dtype=float) / (n * diameter))


def kt_model(alpha: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``K_T = alpha0 + alpha1 J`` for (2,) ``alpha`` and (n,) ``J``."""
    return np.asarray(alpha[0] + alpha[1] * np.asarray(J, dtype=float))


def kt_jacobian(alpha: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``d K_T / d alpha = [1, J]``, shape (n, 2)."""
    J = np.asarray(J, dtype=float)
    return np.column_stack([np.ones_like(J), J])


@dataclass(frozen=True, kw_only=True, slots=True)
class KtFit:
    """Fitted ``K_T(J) = alpha0 + alpha1 J``.

    Attributes
    ----------
    fit : LsqFit
        Names ``("alpha0", "alpha1")``; data ``J`` and ``K_T``.
    """

    fit: LsqFit

    def band(self, J: np.ndarray) -> tuple[np.ndarray, ...]:
        """``K_T`` with its confidence band at (m,) advance ratios."""
        return prediction_band(self.fit, kt_jacobian, kt_model, np.asarray(J, dtype=float))


def fit_kt(
    J: np.ndarray,
    KT: np.ndarray,
    *,
    variances: np.ndarray | None = None,
    exclude: Sequence[int] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
) -> KtFit:
    """Fit ``K_T(J) = alpha0 + alpha1 J`` (linear least squares, Student-t intervals).

    Parameters
    ----------
    J : (n,) array
        Advance ratios.
    KT : (n,) array
        Thrust coefficients.
    variances : (n,) array, optional
        Variances of the ``K_T`` points.
    exclude, outlier_alpha, confidence
        As in :func:`murkit.sysid.lsq.fit_least_squares`.

    Returns
    -------
    KtFit
    """
    J = np.asarray(J, dtype=float)
    KT = np.asarray(KT, dtype=float)
    start = np.linalg.lstsq(kt_jacobian(np.zeros(2), J), KT, rcond=None)[0]
    fit = fit_least_squares(
        kt_model,
        kt_jacobian,
        J,
        KT,
        names=("alpha0", "alpha1"),
        x0=start,
        variances=variances,
        exclude=exclude,
        outlier_alpha=outlier_alpha,
        confidence=confidence,
    )
    return KtFit(fit=fit)


# --- thrust-loss map ----------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True, slots=True)
class ThrustLossMap:
    """Thrust loss against bollard pull on a grid of (PWM, inflow).

    Attributes
    ----------
    pwm_us : (m,) array
        PWM grid, us.
    u_a : (k,) array
        Inflow grid, m/s.
    loss, loss_low, loss_high : (m, k) arrays
        Loss ``-alpha1 rho D^3 n u_a`` (N) and its confidence band.
    relative, relative_low, relative_high : (m, k) arrays
        Relative loss ``-alpha1 J / alpha0`` (fraction of bollard thrust) and its band.
    confidence : float
    """

    pwm_us: np.ndarray
    u_a: np.ndarray
    loss: np.ndarray
    loss_low: np.ndarray
    loss_high: np.ndarray
    relative: np.ndarray
    relative_low: np.ndarray
    relative_high: np.ndarray
    confidence: float


def _delta_band(
    func: Callable[[np.ndarray], np.ndarray], theta: np.ndarray, cov: np.ndarray, t_crit: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value and ``+- t sqrt(g^T Cov g)`` band of a vector function of ``theta`` (central differences)."""
    value = func(theta)
    grads = []
    for k in range(theta.size):
        h = DELTA_STEP * max(1.0, abs(float(theta[k])))
        tp, tm = theta.copy(), theta.copy()
        tp[k] += h
        tm[k] -= h
        grads.append((func(tp) - func(tm)) / (2.0 * h))
    G = np.stack([g.reshape(-1) for g in grads], axis=1)
    var = np.einsum("ij,jk,ik->i", G, cov, G).reshape(value.shape)
    half = t_crit * np.sqrt(np.clip(var, 0.0, None))
    return value, value - half, value + half


def thrust_loss_map(
    rpm_fit: RpmMapFit,
    kt_fit: KtFit,
    pwm_us: np.ndarray,
    u_a: np.ndarray,
    *,
    rho: float,
    diameter: float = T200_DIAMETER,
) -> ThrustLossMap:
    """Thrust loss vs (PWM, u_a) with delta-method bands (module docstring).

    Parameters
    ----------
    rpm_fit : RpmMapFit
    kt_fit : KtFit
    pwm_us : (m,) array
        PWM grid outside the dead zone, us.
    u_a : (k,) array
        Inflow grid along the thruster axis, m/s.
    rho : float
        Water density, kg/m^3.
    diameter : float
        Propeller diameter, m.

    Returns
    -------
    ThrustLossMap
    """
    pwm = np.asarray(pwm_us, dtype=float)
    ua = np.asarray(u_a, dtype=float)
    theta = np.concatenate([kt_fit.fit.params, rpm_fit.fit.params])
    cov = np.zeros((5, 5))
    cov[:2, :2] = kt_fit.fit.cov
    cov[2:, 2:] = rpm_fit.fit.cov
    dof = min(kt_fit.fit.dof, rpm_fit.fit.dof)
    confidence = kt_fit.fit.confidence
    t_crit = float(stats.t.ppf(0.5 + confidence / 2.0, dof))

    def n_of(th: np.ndarray) -> np.ndarray:
        return np.asarray(np.abs(rpm_fit.rpm(pwm, th[2:])) / 60.0)

    def loss(th: np.ndarray) -> np.ndarray:
        return np.asarray(-th[1] * rho * diameter**3 * n_of(th)[:, None] * ua[None, :])

    def relative(th: np.ndarray) -> np.ndarray:
        J = ua[None, :] / (n_of(th)[:, None] * diameter)
        return np.asarray(-th[1] * J / th[0])

    lv, llo, lhi = _delta_band(loss, theta, cov, t_crit)
    rv, rlo, rhi = _delta_band(relative, theta, cov, t_crit)
    return ThrustLossMap(
        pwm_us=pwm,
        u_a=ua,
        loss=lv,
        loss_low=llo,
        loss_high=lhi,
        relative=rv,
        relative_low=rlo,
        relative_high=rhi,
        confidence=confidence,
    )


# --- static maps --------------------------------------------------------------------------------------------
def pwm_map_model(k: np.ndarray, dpwm: np.ndarray) -> np.ndarray:
    """``tau = K_L dPWM + K_Q |dPWM| dPWM`` for (2,) ``k = [K_L, K_Q]`` and (n,) ``dPWM`` (us)."""
    d = np.asarray(dpwm, dtype=float)
    return np.asarray(k[0] * d + k[1] * np.abs(d) * d)


def pwm_map_jacobian(k: np.ndarray, dpwm: np.ndarray) -> np.ndarray:
    """``[dPWM, |dPWM| dPWM]``, shape (n, 2)."""
    d = np.asarray(dpwm, dtype=float)
    return np.column_stack([d, np.abs(d) * d])


def _quadratic_rpm_model(k: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.asarray(k[0] * np.asarray(q, dtype=float))


def _quadratic_rpm_jacobian(k: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.asarray(q, dtype=float).reshape(-1, 1)


@dataclass(frozen=True, kw_only=True, slots=True)
class StaticMapComparison:
    """The two static thrust maps fitted on the same bollard-pull points.

    Attributes
    ----------
    quadratic_rpm : LsqFit or None
        ``tau = K_T0 rho D^4 |n| n``: names ``("K_T0",)``; data ``x = rho D^4 |n| n``. ``None`` without RPM.
    pwm : LsqFit
        ``tau = K_L dPWM + K_Q |dPWM| dPWM``: names ``("K_L", "K_Q")``; data ``dPWM``.
    r2_quadratic_rpm, r2_pwm : float
        Coefficients of determination on the same points (NaN where not fitted).
    better : str
        ``"pwm"`` or ``"quadratic_rpm"`` (higher ``R^2``).
    rho, diameter : float
        Used to form the regressor of the first map.
    """

    quadratic_rpm: LsqFit | None
    pwm: LsqFit
    r2_quadratic_rpm: float
    r2_pwm: float
    better: str
    rho: float
    diameter: float


def fit_static_maps(
    pwm_us: np.ndarray,
    thrust: np.ndarray,
    rpm: np.ndarray | None,
    *,
    rho: float,
    diameter: float = T200_DIAMETER,
    variances: np.ndarray | None = None,
    neutral_us: float = NEUTRAL_US,
    dead_zone_us: float = DEAD_ZONE_US,
    confidence: float = DEFAULT_CONFIDENCE,
) -> StaticMapComparison:
    """Fit both static maps on bollard-pull steady points outside the dead zone and compare ``R^2``.

    Parameters
    ----------
    pwm_us : (n,) array
        Commands, us.
    thrust : (n,) array
        Steady thrusts, N (signed: negative in reverse).
    rpm : (n,) array or None
        Steady shaft speeds, rev/min (signed); ``None`` fits only the PWM map.
    rho : float
        Water density, kg/m^3.
    diameter : float
        Propeller diameter, m.
    variances : (n,) array, optional
        Variances of the thrust points.
    neutral_us, dead_zone_us : float
        PWM convention.
    confidence : float
        Interval level.

    Returns
    -------
    StaticMapComparison
    """
    pwm = np.asarray(pwm_us, dtype=float)
    tau = np.asarray(thrust, dtype=float)
    keep = pwm_offset(pwm, neutral_us=neutral_us, dead_zone_us=dead_zone_us) > 0.0
    if keep.sum() < 4:
        raise ValueError(f"{int(keep.sum())} points outside the dead zone; the static maps need at least 4")
    var = None if variances is None else np.asarray(variances, dtype=float)[keep]
    dpwm = pwm[keep] - neutral_us
    y = tau[keep]
    start = np.linalg.lstsq(pwm_map_jacobian(np.zeros(2), dpwm), y, rcond=None)[0]
    pwm_fit = fit_least_squares(
        pwm_map_model,
        pwm_map_jacobian,
        dpwm,
        y,
        names=("K_L", "K_Q"),
        x0=np.maximum(start, 0.0),
        lower=np.zeros(2),
        upper=np.full(2, np.inf),
        variances=var,
        outlier_alpha=None,
        confidence=confidence,
    )
    rpm_fit: LsqFit | None = None
    r2_rpm = float("nan")
    if rpm is not None:
        n = np.asarray(rpm, dtype=float)[keep] / 60.0
        q = rho * diameter**4 * np.abs(n) * n
        rpm_fit = fit_least_squares(
            _quadratic_rpm_model,
            _quadratic_rpm_jacobian,
            q,
            y,
            names=("K_T0",),
            x0=np.array([float(q @ y / (q @ q))]),
            variances=var,
            outlier_alpha=None,
            confidence=confidence,
        )
        r2_rpm = rpm_fit.r2
    better = "quadratic_rpm" if rpm_fit is not None and r2_rpm > pwm_fit.r2 else "pwm"
    return StaticMapComparison(
        quadratic_rpm=rpm_fit,
        pwm=pwm_fit,
        r2_quadratic_rpm=r2_rpm,
        r2_pwm=pwm_fit.r2,
        better=better,
        rho=rho,
        diameter=diameter,
    )
