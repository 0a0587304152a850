"""The thruster identification of spec 03 (step 5) on time series, as ``murkit identify thruster`` runs it.

Every block of constant PWM (and, for a tow, constant set speed) is a step; its steady thrust, RPM and speed
are taken. Bollard-pull steps give the PWM -> RPM map and the two static maps; tow steps give thrust
``tau = f_B + f_hull - f_D`` (per thruster: divided by the number of engaged thrusters and the cosine between
thruster axis and tow axis), inflow ``u_a = u cos``, ``J`` and ``K_T``, and the ``K_T(J)`` fit; then the
thrust-loss map. The hull drag's own uncertainty is common to every step at one speed, so the residual scatter
cannot show it: its covariance is propagated into the ``K_T(J)`` parameters to first order
(``Cov + G Cov_hull G^T``, ``G`` the sensitivity of the refit to the hull coefficients).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from murkit.sysid.bookkeeping import BracketDrag, thrust_from_tow
from murkit.sysid.data import BollardRun, TowRun
from murkit.sysid.defaults import DEFAULT_OUTLIER_ALPHA
from murkit.sysid.drag_fit import DragFit
from murkit.sysid.segments import DEFAULT_STEADY, SegmentRecord, SteadyOptions
from murkit.sysid.steady import NoSteadySegmentError, drop_settling, set_speed_mask
from murkit.sysid.thruster_fit import (
    T200_DIAMETER,
    KtFit,
    RpmMapFit,
    StaticMapComparison,
    ThrustLossMap,
    advance_ratio,
    fit_kt,
    fit_rpm_map,
    fit_static_maps,
    pwm_offset,
    thrust_coefficient,
    thrust_loss_map,
)


def _blocks(values: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of runs of equal consecutive values."""
    change = np.flatnonzero(np.diff(values) != 0.0) + 1
    edges = np.concatenate([[0], change, [values.size]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges)]


def _step_record(
    label: str,
    t: np.ndarray,
    y: np.ndarray,
    mask: np.ndarray,
    pwm: float,
    rpm: np.ndarray | None,
    speed: np.ndarray | None,
    steady: SteadyOptions,
) -> SegmentRecord:
    try:
        seg = steady.find(t, y, mask)
    except NoSteadySegmentError as err:
        return SegmentRecord(label=label, used=False, reason=str(err), pwm_us=pwm)
    sl = slice(seg.start, seg.stop)
    rpm_mean = rpm_var = None
    if rpm is not None:
        vals = rpm[sl]
        rpm_mean = float(np.mean(vals))
        rpm_var = float(np.var(vals, ddof=1) / vals.size)
    return SegmentRecord(
        label=label,
        used=True,
        segment=seg,
        speed=None if speed is None else float(np.mean(speed[sl])),
        value=seg.mean,
        variance=seg.var_of_mean,
        pwm_us=pwm,
        rpm=rpm_mean,
        rpm_variance=rpm_var,
    )


DEAD_ZONE_REASON = "inside the dead zone (no thrust)"


def bollard_step_records(
    runs: Sequence[BollardRun], *, steady: SteadyOptions = DEFAULT_STEADY
) -> list[SegmentRecord]:
    """Steady thrust and RPM of every constant-PWM block of bollard-pull records.

    Parameters
    ----------
    runs : sequence of BollardRun
    steady : SteadyOptions

    Returns
    -------
    list of SegmentRecord (``value`` = thrust, N)
    """
    out = []
    for run in runs:
        for a, b in _blocks(run.pwm_us):
            mask = np.zeros(run.t.size, dtype=bool)
            mask[a:b] = True
            pwm = float(run.pwm_us[a])
            label = f"{run.label}@{pwm:g}"
            if pwm_offset(np.array(pwm)) <= 0.0:
                out.append(SegmentRecord(label=label, used=False, reason=DEAD_ZONE_REASON, pwm_us=pwm))
                continue
            out.append(_step_record(label, run.t, run.thrust, mask, pwm, run.rpm, None, steady))
    return out


def tow_step_records(
    runs: Sequence[TowRun], *, steady: SteadyOptions = DEFAULT_STEADY
) -> list[SegmentRecord]:
    """Steady total force, speed and RPM of every constant-PWM block at the set speed of thruster tows.

    Parameters
    ----------
    runs : sequence of TowRun
        With ``pwm_us``.
    steady : SteadyOptions

    Returns
    -------
    list of SegmentRecord (``value`` = total force ``f_D``, N)
    """
    out = []
    for run in runs:
        if run.pwm_us is None:
            raise ValueError(f"run '{run.label}' has no PWM column")
        at_speed = drop_settling(run.t, set_speed_mask(run.t, run.speed), steady.settle_s)
        for a, b in _blocks(run.pwm_us):
            mask = np.zeros(run.t.size, dtype=bool)
            mask[a:b] = True
            mask &= at_speed
            pwm = float(run.pwm_us[a])
            label = f"{run.label}@{pwm:g}"
            if pwm_offset(np.array(pwm)) <= 0.0:
                out.append(SegmentRecord(label=label, used=False, reason=DEAD_ZONE_REASON, pwm_us=pwm))
                continue
            if not mask.any():
                out.append(
                    SegmentRecord(
                        label=label, used=False, reason="the carriage is not at its set speed", pwm_us=pwm
                    )
                )
                continue
            out.append(_step_record(label, run.t, run.force, mask, pwm, run.rpm, run.speed, steady))
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class KtPoint:
    """One tow step reduced to ``(J, K_T)``.

    Attributes
    ----------
    label : str
    pwm_us, speed, u_a, rpm, thrust, J, KT, variance : float
        PWM (us), tow speed and inflow (m/s), RPM, thrust per thruster (N), advance ratio, thrust coefficient
        and the variance of ``K_T``.
    rpm_measured : bool
        False if the RPM came from the fitted PWM -> RPM map.
    """

    label: str
    pwm_us: float
    speed: float
    u_a: float
    rpm: float
    thrust: float
    J: float
    KT: float
    variance: float
    rpm_measured: bool


@dataclass(frozen=True, kw_only=True, slots=True)
class HullDrag:
    """Hull drag along the tow axis ``c1 |u| u + c2 u`` with the covariance of ``(c1, c2)``.

    Attributes
    ----------
    coefficients : (2,) array
        ``[c1, c2]`` (kg/m, kg/s).
    cov : (2, 2) array
        Their covariance (zeros when taken as exact).
    """

    coefficients: np.ndarray
    cov: np.ndarray

    @staticmethod
    def of(hull: DragFit | tuple[float, float]) -> HullDrag:
        """From a drag fit (with its covariance) or exact coefficients."""
        if isinstance(hull, DragFit):
            return HullDrag(coefficients=np.array(hull.fit.params, dtype=float), cov=np.array(hull.fit.cov))
        return HullDrag(coefficients=np.array(hull, dtype=float), cov=np.zeros((2, 2)))


HULL_FD_STEP = 1e-4
"""Relative step of the K_T fit's sensitivity to the hull-drag coefficients (the fit is linear in them)."""


def _kt_points(
    used: Sequence[SegmentRecord],
    c_hull: np.ndarray,
    bracket: BracketDrag,
    scale: float,
    axis_cos: float,
    rpm_fit: RpmMapFit | None,
    rho: float,
    diameter: float,
) -> list[KtPoint]:
    """Tow steps to ``(J, K_T)`` points for given hull-drag coefficients (module docstring)."""
    out = []
    for r in used:
        assert r.speed is not None and r.value is not None and r.variance is not None and r.pwm_us is not None
        f_hull = c_hull[0] * abs(r.speed) * r.speed + c_hull[1] * r.speed
        tau = float(thrust_from_tow(r.value, r.speed, f_hull, bracket)) / scale
        if r.rpm is not None:
            rpm_v, measured = r.rpm, True
        elif rpm_fit is not None:
            rpm_v, measured = float(rpm_fit.rpm(np.array([r.pwm_us]))[0]), False
        else:
            raise ValueError(f"step '{r.label}' has no RPM and no PWM -> RPM map could be fitted")
        u_a = r.speed * axis_cos
        out.append(
            KtPoint(
                label=r.label,
                pwm_us=r.pwm_us,
                speed=r.speed,
                u_a=u_a,
                rpm=rpm_v,
                thrust=tau,
                J=float(advance_ratio(u_a, rpm_v, diameter)),
                KT=float(thrust_coefficient(tau, rpm_v, rho, diameter)),
                variance=float(r.variance / scale**2 / (rho * (rpm_v / 60.0) ** 2 * diameter**4) ** 2),
                rpm_measured=measured,
            )
        )
    return out


def _with_hull_uncertainty(kt: KtFit, hull: HullDrag, points: Callable[[np.ndarray], list[KtPoint]]) -> KtFit:
    """Add the hull-drag covariance to the ``K_T(J)`` one: ``Cov + G Cov_hull G^T``, ``G = d alpha / d c``.

    The hull-drag error is common to every point at one speed, so the residual scatter cannot show it; its
    effect on ``alpha`` is propagated to first order (central differences of the refit, same included points,
    outlier rule off).
    """
    if not np.any(hull.cov):
        return kt
    fit = kt.fit
    excluded = [int(i) for i in np.flatnonzero(~fit.included)]
    G = np.zeros((2, 2))
    for j in range(2):
        h = HULL_FD_STEP * max(abs(float(hull.coefficients[j])), 1.0)
        alphas = []
        for sign in (1.0, -1.0):
            c = hull.coefficients.copy()
            c[j] += sign * h
            pts = points(c)
            refit = fit_kt(
                np.array([p.J for p in pts]),
                np.array([p.KT for p in pts]),
                variances=np.array([p.variance for p in pts]),
                exclude=excluded,
                outlier_alpha=None,
            )
            alphas.append(refit.fit.params)
        G[:, j] = (alphas[0] - alphas[1]) / (2.0 * h)
    cov = fit.cov + G @ hull.cov @ G.T
    half = fit.t_crit * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return KtFit(fit=dataclasses.replace(fit, cov=cov, ci_low=fit.params - half, ci_high=fit.params + half))


@dataclass(frozen=True, kw_only=True, slots=True)
class ThrusterResult:
    """Thruster identification (module docstring).

    Attributes
    ----------
    bollard_records, tow_records : tuple of SegmentRecord
    rpm_fit : RpmMapFit or None
        From every step with RPM outside the dead zone (bollard and tow: the ESC holds RPM regardless of
        inflow).
    static_maps : StaticMapComparison or None
        From bollard steps.
    kt_points : tuple of KtPoint
    kt_fit : KtFit or None
        From tow steps.
    loss_map : ThrustLossMap or None
    rho, diameter, thruster_count, axis_cos : float
        Settings used.
    """

    bollard_records: tuple[SegmentRecord, ...]
    tow_records: tuple[SegmentRecord, ...]
    rpm_fit: RpmMapFit | None
    static_maps: StaticMapComparison | None
    kt_points: tuple[KtPoint, ...]
    kt_fit: KtFit | None
    loss_map: ThrustLossMap | None
    rho: float
    diameter: float
    thruster_count: int
    axis_cos: float
    notes: tuple[str, ...] = field(default_factory=tuple)


def _fit_rpm(
    b_recs: Sequence[SegmentRecord], t_recs: Sequence[SegmentRecord], outlier_alpha: float | None
) -> RpmMapFit | None:
    """The PWM -> RPM map from every used step with RPM, bollard and tow alike (the ESC holds RPM).

    Parameters
    ----------
    b_recs, t_recs : sequence of SegmentRecord
        Bollard and tow steps.
    outlier_alpha : float or None
        Outlier rule of the fit.

    Returns
    -------
    RpmMapFit or None
        None with fewer than 4 such steps outside the dead zone.
    """
    rpm_pwm, rpm_val, rpm_var = [], [], []
    for r in (*b_recs, *t_recs):
        if r.used and r.rpm is not None and r.pwm_us is not None:
            rpm_pwm.append(r.pwm_us)
            rpm_val.append(r.rpm)
            rpm_var.append(r.rpm_variance)
    if rpm_pwm and int(np.sum(pwm_offset(np.array(rpm_pwm)) > 0.0)) >= 4:
        return fit_rpm_map(
            np.array(rpm_pwm), np.array(rpm_val), variances=np.array(rpm_var), outlier_alpha=outlier_alpha
        )
    return None


def _fit_static(b_recs: Sequence[SegmentRecord], rho: float, diameter: float) -> StaticMapComparison | None:
    """The two static maps from the used bollard steps (the RPM one only when every step logged RPM).

    Parameters
    ----------
    b_recs : sequence of SegmentRecord
        Bollard steps.
    rho : float
        Water density, kg/m^3.
    diameter : float
        Propeller diameter, m.

    Returns
    -------
    StaticMapComparison or None
        None without a used bollard step.
    """
    used_b = [r for r in b_recs if r.used]
    if not used_b:
        return None
    pwm = np.array([r.pwm_us for r in used_b], dtype=float)
    thrust = np.array([r.value for r in used_b], dtype=float)
    rpm = np.array([r.rpm for r in used_b], dtype=float) if all(r.rpm is not None for r in used_b) else None
    return fit_static_maps(
        pwm, thrust, rpm, rho=rho, diameter=diameter, variances=np.array([r.variance for r in used_b])
    )


def identify_thruster(
    bollard_runs: Sequence[BollardRun],
    tow_runs: Sequence[TowRun],
    *,
    hull: HullDrag | DragFit | tuple[float, float] | None = None,
    bracket: BracketDrag | None = None,
    rho: float = 1000.0,
    diameter: float = T200_DIAMETER,
    thruster_count: int = 1,
    axis_cos: float = 1.0,
    steady: SteadyOptions = DEFAULT_STEADY,
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    loss_pwm_us: np.ndarray | None = None,
    loss_u_a: np.ndarray | None = None,
) -> ThrusterResult:
    """Step 5 (module docstring).

    Parameters
    ----------
    bollard_runs : sequence of BollardRun
    tow_runs : sequence of TowRun
        Thruster tows (with ``pwm_us``).
    hull : HullDrag, DragFit or (c1, c2), optional
        Hull drag along the tow axis (its covariance is propagated into ``K_T(J)``); required with tow runs.
    bracket : BracketDrag, optional
        Default table P6.
    rho : float
        Water density, kg/m^3.
    diameter : float
        Propeller diameter, m.
    thruster_count : int
        Engaged thrusters (all at the same PWM).
    axis_cos : float
        Cosine between each thruster's axis and the tow axis (e.g. 0.7071 for vectored thrusters at 45 deg).
    steady : SteadyOptions
    outlier_alpha : float or None
        Outlier rule of the RPM and ``K_T`` fits.
    loss_pwm_us, loss_u_a : arrays, optional
        Grid of the thrust-loss map (default the forward PWMs and inflows of the tow steps).

    Returns
    -------
    ThrusterResult

    Raises
    ------
    ValueError
        Missing hull drag for tow data, or too few usable steps.
    """
    br = BracketDrag() if bracket is None else bracket
    if not bollard_runs and not tow_runs:
        raise ValueError("no thruster data given")
    if thruster_count < 1 or not 0.0 < axis_cos <= 1.0:
        raise ValueError("thruster_count must be >= 1 and axis_cos in (0, 1]")
    notes: list[str] = []
    b_recs = bollard_step_records(bollard_runs, steady=steady)
    t_recs = tow_step_records(tow_runs, steady=steady)

    rpm_fit = _fit_rpm(b_recs, t_recs, outlier_alpha)
    if rpm_fit is None:
        notes.append("PWM -> RPM map not fitted: fewer than 4 steps with RPM outside the dead zone")
    static = _fit_static(b_recs, rho, diameter)

    kt_points: list[KtPoint] = []
    kt_fit = None
    loss = None
    used_t = [r for r in t_recs if r.used]
    if tow_runs:
        if hull is None:
            raise ValueError(
                "thruster tows need the hull drag along the tow axis (a drag fit or coefficients)"
            )
        hd = hull if isinstance(hull, HullDrag) else HullDrag.of(hull)
        scale = thruster_count * axis_cos

        def points(c_hull: np.ndarray) -> list[KtPoint]:
            return _kt_points(used_t, c_hull, br, scale, axis_cos, rpm_fit, rho, diameter)

        kt_points = points(hd.coefficients)
        if len(kt_points) < 3:
            raise ValueError(
                f"{len(kt_points)} usable tow steps outside the dead zone; K_T(J) needs at least 3"
            )
        kt_fit = fit_kt(
            np.array([p.J for p in kt_points]),
            np.array([p.KT for p in kt_points]),
            variances=np.array([p.variance for p in kt_points]),
            outlier_alpha=outlier_alpha,
        )
        kt_fit = _with_hull_uncertainty(kt_fit, hd, points)
        if rpm_fit is not None:
            grid_pwm = (
                np.unique([p.pwm_us for p in kt_points])
                if loss_pwm_us is None
                else np.asarray(loss_pwm_us, dtype=float)
            )
            grid_ua = (
                np.unique([p.u_a for p in kt_points])
                if loss_u_a is None
                else np.asarray(loss_u_a, dtype=float)
            )
            grid_ua = np.unique(np.round(grid_ua, 6))
            loss = thrust_loss_map(rpm_fit, kt_fit, grid_pwm, grid_ua, rho=rho, diameter=diameter)
        else:
            notes.append("thrust-loss map not computed: no PWM -> RPM map")
    return ThrusterResult(
        bollard_records=tuple(b_recs),
        tow_records=tuple(t_recs),
        rpm_fit=rpm_fit,
        static_maps=static,
        kt_points=tuple(kt_points),
        kt_fit=kt_fit,
        loss_map=loss,
        rho=rho,
        diameter=diameter,
        thruster_count=thruster_count,
        axis_cos=axis_cos,
        notes=tuple(notes),
    )
