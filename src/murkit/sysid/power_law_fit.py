"""Fit of the asymmetric, voltage-dependent power-law thruster map on steady points (issue 16).

The model is :class:`murkit.propulsion.power_law.PowerLawMap`: per direction ``y = k (max(x - e, 0) /
100 us)^n`` with ``x = |PWM - neutral|`` and ``log k``, ``e``, ``n`` polynomials in ``dv = V - V_nom`` of
degree ``min(2, number of voltages - 1)`` (one voltage: no voltage dependence; two: linear; three or more:
quadratic). Each direction is fitted on its own points (``PWM > neutral`` forward, ``< neutral`` reverse,
zero-thrust rows of the dead band included) by bounded least squares (:mod:`murkit.sysid.lsq`: Student-t
intervals on every coefficient, the outlier rule), the current the same way where the data have it.

**Repeated runs.** Where a table has two or more rows at the same PWM and voltage (runs of one point), the
rows are fused as the drag fit fuses its runs (:mod:`murkit.sysid.replicates`): a run-to-run scatter
proportional to the thrust (one coefficient of variation ``kappa`` pooled over every point), each point
weighted by ``1 / (kappa^2 y_j^2 / n_j)``, its runs' scatter kept as the pure error (so the intervals use the
degrees of freedom of both). A point near zero (the dead band) takes the scatter of
:data:`REPLICATE_FLOOR` of the peak instead of a vanishing one. Without repeated rows the fit is the plain
unweighted one, as before (a manufacturer's table: one mean per point).

Fits that cannot be physical are refused (:class:`PowerLawFitError`, the cause named): ``R^2`` below the
floor, an exponent on its bound, or a direction with too few points for the coefficients.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.propulsion.power_law import DIRECTIONS, REFERENCE_US, PowerLaw, PowerLawMap
from murkit.sysid.defaults import DEFAULT_CONFIDENCE, DEFAULT_OUTLIER_ALPHA, DEFAULT_R2_FLOOR
from murkit.sysid.fusion import RunPoint
from murkit.sysid.lsq import LsqFit, SolverOptions, fit_least_squares
from murkit.sysid.replicates import pool_groups

EXPONENT_BOUNDS: tuple[float, float] = (0.2, 5.0)
"""Bounds of the shape exponent ``n`` at the nominal voltage (a fit on a bound is refused)."""
EDGE_BOUNDS_US: tuple[float, float] = (-200.0, 300.0)
"""Bounds of the edge ``e`` at the nominal voltage, us from neutral (a fit on a bound is refused)."""
SIGN_TOLERANCE = 0.05
"""A thrust against its command's direction larger than this fraction of the peak is refused (noise near
the edge may cross zero; a sign convention error does not stay that small)."""
REPLICATE_FLOOR = 0.01
"""Fraction of the peak ``|y|`` below which a replicated point's run-to-run scatter is that of the floor (a
dead-band zero measured twice has no relative scatter, and would otherwise get an infinite weight)."""
FULL_COMMAND_US = 400.0
"""``|PWM - neutral|`` at full command (1100 and 1900 us), where the reverse/forward ratio is taken."""


class PowerLawFitError(ValueError):
    """The power-law map cannot be fitted, or its fit cannot be physical (the message says why)."""


def _columns(degree: int) -> list[tuple[int, int]]:
    """(quantity, power of dv) of each coefficient: quantity 0 = log k, 1 = e, 2 = n."""
    return [(q, j) for q in range(3) for j in range(degree + 1)]


def _unpack(theta: np.ndarray, dv: np.ndarray, degree: int) -> tuple[np.ndarray, ...]:
    vals = [np.zeros_like(dv) for _ in range(3)]
    for c, (q, j) in zip(theta, _columns(degree), strict=True):
        vals[q] = vals[q] + c * dv**j
    return vals[0], vals[1], vals[2]


def law_model(degree: int) -> tuple:  # type: ignore[type-arg]
    """Model and Jacobian of one direction for :func:`murkit.sysid.lsq.fit_least_squares`.

    ``x`` is (n, 2): ``|PWM - neutral|`` (us) and ``dv`` (V). Returns ``(model, jacobian)``.
    """

    def model(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        log_k, e, n = _unpack(theta, x[:, 1], degree)
        u = np.clip(x[:, 0] - e, 0.0, None) / REFERENCE_US
        return np.asarray(np.exp(log_k) * u**n)

    def jacobian(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        dv = x[:, 1]
        log_k, e, n = _unpack(theta, dv, degree)
        u = np.clip(x[:, 0] - e, 0.0, None) / REFERENCE_US
        pos = u > 0.0
        safe = np.where(pos, u, 1.0)
        y = np.exp(log_k) * np.where(pos, safe**n, 0.0)
        d_e = np.where(pos, -np.exp(log_k) * n * safe ** (n - 1.0) / REFERENCE_US, 0.0)
        d_n = np.where(pos, y * np.log(safe), 0.0)
        base = (y, d_e, d_n)
        return np.column_stack([base[q] * dv**j for q, j in _columns(degree)])

    return model, jacobian


def _start(x: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    """Starting coefficients: a one-voltage fit on the points nearest the nominal voltage."""
    near = np.abs(x[:, 1]) <= np.min(np.abs(x[:, 1])) + 1e-9
    m0, j0 = law_model(0)
    first = fit_least_squares(
        m0,
        j0,
        x[near],
        y[near],
        names=("log_k", "e", "n"),
        x0=np.array([np.log(max(float(np.max(y[near])), 1e-6) / 4.0), 20.0, 1.5]),
        lower=np.array([-np.inf, EDGE_BOUNDS_US[0], EXPONENT_BOUNDS[0]]),
        upper=np.array([np.inf, EDGE_BOUNDS_US[1], EXPONENT_BOUNDS[1]]),
        outlier_alpha=None,
    )
    theta = np.zeros(3 * (degree + 1))
    theta[0 :: degree + 1] = first.params
    return theta


@dataclass(frozen=True, kw_only=True, slots=True)
class DirectionFit:
    """One direction's law fitted on one quantity (thrust or current).

    Attributes
    ----------
    direction : str
        ``"forward"`` or ``"reverse"``.
    quantity : str
        ``"thrust"`` (N) or ``"current"`` (A).
    degree : int
        Polynomial degree in the voltage.
    fit : LsqFit
        Names ``log_k_0.. e_0.. n_0..`` (``_j``: coefficient of ``dv^j``); data ``x = [|dPWM|, dv]`` and
        ``|y|``.
    """

    direction: str
    quantity: str
    degree: int
    fit: LsqFit

    def law(self) -> PowerLaw:
        """The fitted coefficients as a :class:`PowerLaw`."""
        p = np.zeros(9)
        for c, (q, j) in zip(self.fit.params, _columns(self.degree), strict=True):
            p[3 * q + j] = c
        return PowerLaw(
            gain=float(np.exp(p[0])),
            gain_per_V=float(p[1]),
            gain_per_V2=float(p[2]),
            edge_us=float(p[3]),
            edge_per_V=float(p[4]),
            edge_per_V2=float(p[5]),
            exponent=float(p[6]),
            exponent_per_V=float(p[7]),
            exponent_per_V2=float(p[8]),
        )


def _has_replicates(x: np.ndarray) -> bool:
    """Whether some (|dPWM|, dv) row occurs more than once (repeated runs of a point)."""
    return bool(np.unique(np.round(x, 9), axis=0).shape[0] < x.shape[0])


def _fused(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Replicated rows fused into points (module docstring, "Repeated runs").

    Returns the points' ``x`` (m, 2) and means (m,), and the ``variances`` and ``pure_error`` arguments of
    :func:`murkit.sysid.lsq.fit_least_squares`.
    """
    keys, inverse = np.unique(np.round(x, 9), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    groups = [
        [
            RunPoint(label=str(i), speed=0.0, mean=float(y[i]), variance=0.0)
            for i in np.flatnonzero(inverse == j)
        ]
        for j in range(keys.shape[0])
    ]
    pooled = pool_groups(groups, floor=REPLICATE_FLOOR * float(np.max(np.abs(y), initial=0.0)))
    xs = np.array([x[inverse == j].mean(axis=0) for j in range(keys.shape[0])])
    means = np.array([p.mean for p in pooled.points])
    variances = np.array([p.variance for p in pooled.points])
    if not np.all(variances > 0.0):  # runs that agree exactly: no scatter to weigh by
        return xs, means, {}
    return xs, means, {"variances": variances, "pure_error": (pooled.pure_error_ss, pooled.pure_error_dof)}


def fit_direction(
    x_us: np.ndarray,
    dv: np.ndarray,
    y: np.ndarray,
    *,
    direction: str,
    quantity: str,
    degree: int,
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    r2_floor: float = DEFAULT_R2_FLOOR,
    pool_replicates: bool = True,
) -> DirectionFit:
    """Fit one direction's law (module docstring) and refuse what cannot be physical.

    Parameters
    ----------
    x_us : (n,) array
        ``|PWM - neutral|``, us.
    dv : (n,) array
        ``V - V_nom``, V.
    y : (n,) array
        Magnitudes of thrust (N) or current (A).
    direction, quantity : str
        For the result and the messages.
    degree : int
        Polynomial degree in the voltage (0, 1 or 2).
    outlier_alpha, confidence : float
        As in :func:`murkit.sysid.lsq.fit_least_squares`.
    r2_floor : float
        Smallest acceptable ``R^2``.
    pool_replicates : bool
        Fuse repeated rows of a point (module docstring, "Repeated runs"); False: the plain unweighted fit of
        every row (the method before issue 16, kept for comparison).

    Returns
    -------
    DirectionFit

    Raises
    ------
    PowerLawFitError
        Too few points, ``R^2`` below the floor, exponent or edge on a bound.
    """
    p = 3 * (degree + 1)
    if y.size < p + 2:
        raise PowerLawFitError(
            f"{direction} {quantity}: {y.size} points for {p} coefficients; need at least {p + 2}"
        )
    x = np.column_stack([x_us, dv])
    weighting: dict[str, Any] = {}
    if pool_replicates and _has_replicates(x):
        x, y, weighting = _fused(x, y)
    model, jac = law_model(degree)
    lower = np.full(p, -np.inf)
    upper = np.full(p, np.inf)
    lower[degree + 1], upper[degree + 1] = EDGE_BOUNDS_US
    lower[2 * (degree + 1)], upper[2 * (degree + 1)] = EXPONENT_BOUNDS
    names = [f"{('log_k', 'e', 'n')[q]}_{j}" for q, j in _columns(degree)]
    fit = fit_least_squares(
        model,
        jac,
        x,
        y,
        names=names,
        x0=_start(x, y, degree),
        lower=lower,
        upper=upper,
        outlier_alpha=outlier_alpha,
        confidence=confidence,
        solver=SolverOptions(x_scale="jac", max_nfev=5000),
        **weighting,
    )
    if not fit.r2 >= r2_floor:
        raise PowerLawFitError(
            f"{direction} {quantity}: R^2 = {fit.r2:.3f} is below the floor {r2_floor:g}: the points do not "
            "follow a power law of the PWM (a wrong column, mixed units or mixed thrusters?)"
        )
    for k in (degree + 1, 2 * (degree + 1)):
        if fit.at_bound[k]:
            raise PowerLawFitError(
                f"{direction} {quantity}: '{names[k]}' = {fit.params[k]:.4g} ended on its bound "
                f"[{lower[k]:g}, {upper[k]:g}]: not a physical thruster map"
            )
    return DirectionFit(direction=direction, quantity=quantity, degree=degree, fit=fit)


@dataclass(frozen=True, kw_only=True, slots=True)
class PowerLawMapFit:
    """The fitted map with its fits and figures of merit.

    Attributes
    ----------
    model : PowerLawMap
    thrust_fits : tuple of DirectionFit
        Forward, reverse.
    current_fits : tuple of DirectionFit
        Forward, reverse (empty without current data).
    voltages : tuple of float
        Distinct supply voltages of the data, V.
    rms_fraction : dict of float to float
        RMS thrust error at each voltage as a fraction of that voltage's peak ``|thrust|``.
    reverse_ratio_fit, reverse_ratio_data : dict of float to float
        ``|tau(neutral - 400 us)| / tau(neutral + 400 us)`` of the map and of the data (where both full
        commands are in the data) at each voltage.
    """

    model: PowerLawMap
    thrust_fits: tuple[DirectionFit, ...]
    current_fits: tuple[DirectionFit, ...]
    voltages: tuple[float, ...]
    rms_fraction: dict[float, float]
    reverse_ratio_fit: dict[float, float]
    reverse_ratio_data: dict[float, float]


def _split(pwm: np.ndarray, neutral: float) -> dict[str, np.ndarray]:
    return {"forward": pwm > neutral, "reverse": pwm < neutral}


def fit_power_law_map(
    pwm_us: np.ndarray,
    thrust: np.ndarray,
    *,
    voltage_V: np.ndarray | float,
    current_A: np.ndarray | None = None,
    nominal_voltage_V: float | None = None,
    neutral_us: float = 1500.0,
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    r2_floor: float = DEFAULT_R2_FLOOR,
) -> PowerLawMapFit:
    """Fit the asymmetric, voltage-dependent map on steady points (module docstring).

    Parameters
    ----------
    pwm_us : (n,) array
        Commands, us.
    thrust : (n,) array
        Steady thrusts, N (signed).
    voltage_V : (n,) array or float
        Supply voltage of each point, V.
    current_A : (n,) array, optional
        Current of each point, A (gives the current laws).
    nominal_voltage_V : float, optional
        Voltage the coefficients are centred on (default the median of the distinct voltages).
    neutral_us : float
        Neutral PWM, us.
    outlier_alpha, confidence, r2_floor
        As in :func:`fit_direction`.

    Returns
    -------
    PowerLawMapFit

    Raises
    ------
    PowerLawFitError
        See :func:`fit_direction`; also thrusts whose sign disagrees with the direction of the command.
    """
    pwm = np.asarray(pwm_us, dtype=float)
    tau = np.asarray(thrust, dtype=float)
    volts = np.broadcast_to(np.asarray(voltage_V, dtype=float), pwm.shape).copy()
    distinct = tuple(float(v) for v in np.unique(np.round(volts, 6)))
    v_nom = float(np.median(distinct)) if nominal_voltage_V is None else float(nominal_voltage_V)
    degree = min(2, len(distinct) - 1)
    dv = volts - v_nom
    sides = _split(pwm, neutral_us)
    against = (sides["forward"] & (tau < 0.0)) | (sides["reverse"] & (tau > 0.0))
    wrong = against & (np.abs(tau) > SIGN_TOLERANCE * float(np.max(np.abs(tau), initial=0.0)))
    if np.any(wrong):
        k = int(np.flatnonzero(wrong)[0])
        raise PowerLawFitError(
            f"thrust {tau[k]:.4g} N at {pwm[k]:g} us has the wrong sign for its direction (thrust must be "
            f"positive above {neutral_us:g} us, negative below): {int(wrong.sum())} such points"
        )
    settings: dict[str, Any] = {
        "outlier_alpha": outlier_alpha,
        "confidence": confidence,
        "r2_floor": r2_floor,
    }
    x = np.abs(pwm - neutral_us)
    sign = {"forward": 1.0, "reverse": -1.0}
    thrust_fits = tuple(
        fit_direction(
            x[m], dv[m], sign[d] * tau[m], direction=d, quantity="thrust", degree=degree, **settings
        )
        for d, m in sides.items()
    )
    current_fits: tuple[DirectionFit, ...] = ()
    if current_A is not None:
        cur = np.asarray(current_A, dtype=float)
        current_fits = tuple(
            fit_direction(x[m], dv[m], cur[m], direction=d, quantity="current", degree=degree, **settings)
            for d, m in sides.items()
        )
    model = PowerLawMap.from_laws(
        thrust_fits[0].law(),
        thrust_fits[1].law(),
        forward_current=current_fits[0].law() if current_fits else None,
        reverse_current=current_fits[1].law() if current_fits else None,
        neutral_us=neutral_us,
        nominal_voltage_V=v_nom,
        voltage_min_V=min(distinct[0], v_nom),
        voltage_max_V=max(distinct[-1], v_nom),
    )
    rms, ratio_fit, ratio_data = map_figures(model, pwm, tau, volts)
    return PowerLawMapFit(
        model=model,
        thrust_fits=thrust_fits,
        current_fits=current_fits,
        voltages=distinct,
        rms_fraction=rms,
        reverse_ratio_fit=ratio_fit,
        reverse_ratio_data=ratio_data,
    )


def map_figures(
    model: PowerLawMap, pwm_us: np.ndarray, thrust: np.ndarray, voltage_V: np.ndarray
) -> tuple[dict[float, float], dict[float, float], dict[float, float]]:
    """Per-voltage RMS error (fraction of peak ``|thrust|``) and reverse/forward ratios of map and data.

    Parameters
    ----------
    model : PowerLawMap
    pwm_us, thrust, voltage_V : (n,) arrays
        Steady points: us, N (signed), V.

    Returns
    -------
    rms_fraction, reverse_ratio_fit, reverse_ratio_data : dict of voltage to float
        The data ratio only where both full commands (``neutral -+ 400 us``) are among the points.
    """
    from murkit.backend import NUMPY
    from murkit.propulsion.power_law import power_law_thrust

    rms: dict[float, float] = {}
    ratio_fit: dict[float, float] = {}
    ratio_data: dict[float, float] = {}
    for v in np.unique(np.round(voltage_V, 6)):
        m = np.abs(voltage_V - v) <= 1e-6
        pred = power_law_thrust(NUMPY, pwm_us[m], model, float(v))
        rms[float(v)] = float(np.sqrt(np.mean((pred - thrust[m]) ** 2)) / np.max(np.abs(thrust[m])))
        ends = model.neutral_us + np.array([-FULL_COMMAND_US, FULL_COMMAND_US])
        f = power_law_thrust(NUMPY, ends, model, float(v))
        ratio_fit[float(v)] = float(-f[0] / f[1])
        lo = m & (np.abs(pwm_us - ends[0]) < 1e-6)
        hi = m & (np.abs(pwm_us - ends[1]) < 1e-6)
        if lo.any() and hi.any():
            ratio_data[float(v)] = float(-np.mean(thrust[lo]) / np.mean(thrust[hi]))
    return rms, ratio_fit, ratio_data


def cross_voltage_rms(
    pwm_us: np.ndarray,
    thrust: np.ndarray,
    voltage_V: np.ndarray,
    train_voltages: Sequence[float],
    **options: float | None,
) -> dict[float, float]:
    """Fit on some voltages, predict the others: RMS error at each held-out voltage (fraction of its peak).

    Parameters
    ----------
    pwm_us, thrust, voltage_V : (n,) arrays
        Steady points: us, N (signed), V.
    train_voltages : sequence of float
        Voltages the map is fitted on.
    **options
        Passed to :func:`fit_power_law_map`.

    Returns
    -------
    dict of held-out voltage to RMS fraction
    """
    volts = np.asarray(voltage_V, dtype=float)
    train = np.isin(np.round(volts, 6), np.round(np.asarray(train_voltages, dtype=float), 6))
    fitted = fit_power_law_map(pwm_us[train], thrust[train], voltage_V=volts[train], **options)  # type: ignore[arg-type]
    rms, _, _ = map_figures(fitted.model, pwm_us[~train], thrust[~train], volts[~train])
    return rms


__all__ = [
    "DIRECTIONS",
    "DirectionFit",
    "PowerLawFitError",
    "PowerLawMapFit",
    "cross_voltage_rms",
    "fit_direction",
    "fit_power_law_map",
    "map_figures",
]
