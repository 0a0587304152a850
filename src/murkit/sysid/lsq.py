"""Bounded (weighted) nonlinear least squares with confidence intervals, shared by every fit in this package.

Spec 03, "Identification from tank experiments", steps 4-6: bounded least squares with 95 % confidence
intervals on the parameters and on the fitted curve, and points that can be excluded by rule or by hand.

Statistics (standard regression results, e.g. Seber & Wild, *Nonlinear Regression*, ch. 2 and 5):

- Weighted residuals ``r_i = sqrt(w_i) (y_i - f(x_i; c))`` with ``w_i = 1 / var_i`` normalised to mean 1; the
  weights fix only the *relative* accuracy of the points, the scale comes from the residuals:
  ``s^2 = sum r_i^2 / (n - p)``. Where the points are means of replicates (runs at one speed), the
  replicates' scatter about their means (the *pure error*, weighted the same way, with ``sum (n_j - 1)``
  degrees of freedom) is independent of the means' residuals and is pooled with them:
  ``s^2 = (sum r_i^2 + SS_pe) / (n - p + dof_pe)`` (Draper & Smith, *Applied Regression Analysis*, 3rd ed.,
  sec. 2.1, "pure error"), the intervals and the outlier rule then use ``n - p + dof_pe`` degrees of freedom.
- Parameter covariance ``Cov = s^2 (J^T J)^-1`` with ``J`` the Jacobian of the weighted residuals at the
  optimum (exact for models linear in the parameters, first order otherwise).
- Parameter interval ``c_k +- t_{1-a/2, n-p} sqrt(Cov_kk)`` (Student t), clipped to the bounds.
- Curve band (delta method): ``f(x; c) +- t sqrt(g^T Cov g)``, ``g = d f / d c`` at ``x``.
- Outlier rule (Bonferroni test on externally studentised residuals, Cook & Weisberg 1982): with leverages
  ``h_i`` from the hat matrix of the weighted Jacobian's columns of the free parameters (a parameter on its
  bound counts as fixed; ``p`` below is the number of free parameters),
  ``t_i = r_i / (s_(i) sqrt(1 - h_i))``, ``s_(i)^2 = ((n - p) s^2 - r_i^2 / (1 - h_i)) / (n - p - 1)``,
  ``t_i ~ Student t(n - p - 1)``. The point with the largest ``|t_i|`` is excluded if its two-sided p-value
  times ``n`` is below ``outlier_alpha`` (default 0.01); the fit is repeated until no point is excluded or
  only ``p + 2`` points are left. With a pure error the points' weights rest on a scatter estimated from
  ``dof_pe`` degrees of freedom (:mod:`murkit.sysid.replicates`), which widens the tails of ``t_i``; the
  test then refers ``t_i`` to Student t with ``min(n - p - 1 + dof_pe, dof_pe)`` degrees of freedom, a
  conservative allowance (measured: two runs at each of five speeds, 1 % scatter, 2000 seeds: good points
  dropped in 1.75 % of fits at ``outlier_alpha = 0.01`` without it, 0.55 % with it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from murkit.sysid.defaults import DEFAULT_CONFIDENCE, DEFAULT_OUTLIER_ALPHA

ModelFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``model(params, x) -> y``: params (p,), x (n,) or (n, k) -> y (n,)."""
JacobianFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``jac(params, x) -> dy/dparams``: (n, p)."""

SOLVER_TOLERANCE = 1e-12
"""``ftol``, ``xtol`` and ``gtol`` of :func:`scipy.optimize.least_squares` (tiny problems: converge fully)."""
EXACT_FIT_RTOL = 1e-9
"""Residual RMS below this fraction of ``max |y|`` counts as an exact fit: round-off, no outlier test."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SolverOptions:
    """Settings of :func:`scipy.optimize.least_squares` (method ``trf``) for one fit.

    Attributes
    ----------
    tolerance : float
        ``ftol``, ``xtol`` and ``gtol``.
    max_nfev : int
        Most model evaluations (a simulation-based model keeps this small).
    x_scale : float, str or (p,) array
        Characteristic scale of each parameter (``"jac"``: from the Jacobian's columns).
    """

    tolerance: float = SOLVER_TOLERANCE
    max_nfev: int = 2000
    x_scale: float | str | np.ndarray = 1.0


@dataclass(frozen=True, kw_only=True, slots=True)
class Exclusion:
    """A data point left out of a fit.

    Attributes
    ----------
    index : int
        Index of the point in the data given to the fit.
    reason : str
        ``"by hand"`` or the outlier rule's statement (statistic and p-value).
    """

    index: int
    reason: str


@dataclass(frozen=True, kw_only=True, slots=True)
class LsqFit:
    """Result of :func:`fit_least_squares`.

    Attributes
    ----------
    names : tuple of str
        Parameter names, in the order of ``params``.
    params : (p,) array
        Optimum.
    cov : (p, p) array
        Parameter covariance ``s^2 (J^T J)^-1``.
    ci_low, ci_high : (p,) arrays
        Confidence interval of each parameter (clipped to the bounds).
    at_bound : (p,) bool array
        Parameters that ended on a bound (their interval is one-sided in effect).
    confidence : float
        Confidence level of the intervals (0.95).
    dof : int
        Degrees of freedom of ``s2`` and of the intervals: ``n - p`` (included points) plus those of the pure
        error.
    s2 : float
        Residual variance of the weighted residuals, pooled with the pure error where given (units of ``y^2``
        with weights normalised to mean 1).
    t_crit : float
        Student-t quantile ``t_{1-a/2, dof}`` used for the intervals.
    x : (n,) or (n, k) array
        All data abscissae given to the fit (included and excluded).
    y : (n,) array
        All data ordinates.
    weights : (n,) array
        Normalised weights ``w_i`` (1 where no variances were given).
    included : (n,) bool array
        Points used in the final fit.
    exclusions : tuple of Exclusion
        Points left out, by hand or by rule, in the order they were excluded.
    r2 : float
        Coefficient of determination ``1 - SS_res / SS_tot`` of the included points (unweighted).
    cost : float
        Final ``0.5 sum r_i^2``.
    nfev, njev : int
        Model and Jacobian evaluations of the solver (all passes of the outlier rule together).
    pure_error_dof : int
        Degrees of freedom of the pure error pooled into ``s2`` (0: none).
    """

    names: tuple[str, ...]
    params: np.ndarray
    cov: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    at_bound: np.ndarray
    confidence: float
    dof: int
    s2: float
    t_crit: float
    x: np.ndarray
    y: np.ndarray
    weights: np.ndarray
    included: np.ndarray
    exclusions: tuple[Exclusion, ...]
    r2: float
    cost: float
    nfev: int = 0
    njev: int = 0
    pure_error_dof: int = 0

    @property
    def stderr(self) -> np.ndarray:
        """Standard errors ``sqrt(diag(cov))``, shape (p,)."""
        return np.asarray(np.sqrt(np.clip(np.diag(self.cov), 0.0, None)))

    def as_dict(self) -> dict[str, dict[str, float | bool]]:
        """Parameters with intervals as a JSON-ready mapping ``{name: {value, ci_low, ci_high, stderr}}``."""
        out: dict[str, dict[str, float | bool]] = {}
        for k, name in enumerate(self.names):
            out[name] = {
                "value": float(self.params[k]),
                "ci_low": float(self.ci_low[k]),
                "ci_high": float(self.ci_high[k]),
                "stderr": float(self.stderr[k]),
                "at_bound": bool(self.at_bound[k]),
            }
        return out


def normalised_weights(variances: np.ndarray | None, n: int) -> np.ndarray:
    """Weights ``1 / var`` normalised to mean 1 (all ones if variances are absent or any is not positive).

    Parameters
    ----------
    variances : (n,) array or None
        Variance of each point (any unit; only ratios matter).
    n : int
        Number of points.

    Returns
    -------
    (n,) array
    """
    if variances is None:
        return np.ones(n)
    var = np.asarray(variances, dtype=float).reshape(-1)
    if var.shape != (n,):
        raise ValueError(f"{var.size} variances for {n} points")
    if not np.all(np.isfinite(var)) or np.any(var <= 0.0):
        return np.ones(n)
    w = 1.0 / var
    return np.asarray(w / w.mean())


def _solve(
    model: ModelFn,
    jac: JacobianFn,
    x: np.ndarray,
    y: np.ndarray,
    sqrt_w: np.ndarray,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    solver: SolverOptions,
) -> tuple[np.ndarray, int, int]:
    def residual(c: np.ndarray) -> np.ndarray:
        return np.asarray(sqrt_w * (y - model(c, x)), dtype=float)

    def residual_jac(c: np.ndarray) -> np.ndarray:
        return np.asarray(-sqrt_w[:, None] * jac(c, x), dtype=float)

    start = np.clip(x0, lower, upper)
    sol = optimize.least_squares(
        residual,
        start,
        jac=residual_jac,
        bounds=(lower, upper),
        method="trf",
        ftol=solver.tolerance,
        xtol=solver.tolerance,
        gtol=solver.tolerance,
        max_nfev=solver.max_nfev,
        x_scale=solver.x_scale,
    )
    return np.asarray(sol.x, dtype=float), int(sol.nfev), int(sol.njev or 0)


def _statistics(
    model: ModelFn,
    jac: JacobianFn,
    x: np.ndarray,
    y: np.ndarray,
    sqrt_w: np.ndarray,
    params: np.ndarray,
    free: np.ndarray,
    pure_error: tuple[float, int],
) -> tuple[np.ndarray, np.ndarray, float, int, np.ndarray, int]:
    """Weighted residuals, covariance, s^2, dof, leverages and dof of the free parameters at ``params``.

    ``s^2`` and both dofs include the pure error ``(SS_pe, dof_pe)`` (weighted as the residuals are).

    The covariance uses every column of the Jacobian (a parameter on its bound gets the spread it would have
    off the bound); the leverages, used by the outlier rule, use only the free parameters' columns, as the
    fit moved only those.
    """
    r = sqrt_w * (y - model(params, x))
    J = -sqrt_w[:, None] * jac(params, x)
    n, p = J.shape
    ss_pe, dof_pe = pure_error
    dof = n - p + dof_pe
    s2 = float((r @ r + ss_pe) / dof)
    cov = s2 * np.linalg.pinv(J.T @ J)
    Jf = J[:, free]
    leverage = np.einsum("ij,jk,ik->i", Jf, np.linalg.pinv(Jf.T @ Jf), Jf) if Jf.shape[1] else np.zeros(n)
    return r, cov, s2, dof, leverage, n - int(free.sum()) + dof_pe


def studentized_residuals(r: np.ndarray, leverage: np.ndarray, s2: float, dof: int) -> np.ndarray:
    """Externally studentised residuals ``t_i = r_i / (s_(i) sqrt(1 - h_i))`` (module docstring).

    Parameters
    ----------
    r : (n,) array
        Weighted residuals.
    leverage : (n,) array
        Diagonal of the hat matrix.
    s2 : float
        Residual variance with all points.
    dof : int
        ``n - p`` with all points (must be >= 2).

    Returns
    -------
    (n,) array (``inf`` where a point has leverage 1 or the deleted variance vanishes)
    """
    one_minus_h = np.clip(1.0 - leverage, 1e-15, None)
    s2_del = (dof * s2 - r**2 / one_minus_h) / (dof - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = r / np.sqrt(np.clip(s2_del, 0.0, None) * one_minus_h)
    return np.where(np.isfinite(t), t, np.where(np.abs(r) > 0.0, np.inf, 0.0))


def _normalised_pure_error(
    pure_error: tuple[np.ndarray, np.ndarray] | None, variances: np.ndarray | None, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per-point pure error in the units of the normalised weights (``SS_pe / mean(1 / var)``) and its dofs.

    Without variances the sums are taken as given (unweighted); with variances that give no weights (a zero
    or non-finite one: :func:`normalised_weights` falls back to ones) the pure error is not comparable and is
    dropped.
    """
    if pure_error is None:
        return np.zeros(n), np.zeros(n, dtype=int)
    ss = np.asarray(pure_error[0], dtype=float).reshape(-1)
    dof = np.asarray(pure_error[1]).reshape(-1)
    if ss.shape != (n,) or dof.shape != (n,):
        raise ValueError(f"pure error given for {ss.size} and {dof.size} points, expected {n}")
    if not (np.all(np.isfinite(ss)) and np.all(ss >= 0.0) and np.all(dof >= 0)):
        raise ValueError("pure error sums must be finite and >= 0, their degrees of freedom >= 0")
    dof = dof.astype(int)
    if variances is None:
        return ss, dof
    var = np.asarray(variances, dtype=float).reshape(-1)
    if not np.all(np.isfinite(var)) or np.any(var <= 0.0):
        return np.zeros(n), np.zeros(n, dtype=int)
    return ss / float(np.mean(1.0 / var)), dof


def _on_bound(params: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Parameters within round-off of a bound."""
    scale = np.maximum(1.0, np.abs(params))
    return np.asarray((params - lo <= 1e-9 * scale) | (hi - params <= 1e-9 * scale))


def _hand_exclusions(exclude: Sequence[int], n: int, p: int) -> tuple[np.ndarray, list[Exclusion]]:
    """Mask of the points left after the exclusions by hand, and those exclusions."""
    included = np.ones(n, dtype=bool)
    exclusions: list[Exclusion] = []
    for k in sorted(set(int(i) for i in exclude)):
        if not 0 <= k < n:
            raise ValueError(f"excluded index {k} is outside 0..{n - 1}")
        included[k] = False
        exclusions.append(Exclusion(index=k, reason="by hand"))
    if included.sum() < p + 1:
        raise ValueError(f"{int(included.sum())} points left for {p} parameters: need at least {p + 1}")
    return included, exclusions


def _outlier(
    r: np.ndarray, leverage: np.ndarray, pe: tuple[float, int], dof_free: int, alpha: float
) -> tuple[int, str] | None:
    """One pass of the outlier rule (module docstring): the point to exclude and why, or None."""
    t = studentized_residuals(r, leverage, (float(r @ r) + pe[0]) / dof_free, dof_free)
    worst = int(np.argmax(np.abs(t)))
    ref_dof = min(dof_free - 1, pe[1]) if pe[1] > 0 else dof_free - 1
    p_value = 2.0 * float(stats.t.sf(abs(t[worst]), ref_dof))
    if p_value * r.size >= alpha:
        return None
    return worst, (
        f"outlier rule: externally studentised residual {t[worst]:.3g} "
        f"(Bonferroni p = {min(1.0, p_value * r.size):.2g} < {alpha:g})"
    )


def fit_least_squares(
    model: ModelFn,
    jac: JacobianFn,
    x: np.ndarray,
    y: np.ndarray,
    *,
    names: Sequence[str],
    x0: np.ndarray,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    variances: np.ndarray | None = None,
    exclude: Sequence[int] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    solver: SolverOptions | None = None,
    pure_error: tuple[np.ndarray, np.ndarray] | None = None,
) -> LsqFit:
    """Bounded weighted least squares with intervals and the outlier rule (module docstring).

    Parameters
    ----------
    model, jac : callables
        ``model(params, x) -> (n,)`` and its Jacobian ``(n, p)``.
    x : (n,) or (n, k) array
        Abscissae.
    y : (n,) array
        Ordinates.
    names : sequence of str
        Parameter names (p).
    x0 : (p,) array
        Starting point (clipped into the bounds).
    lower, upper : (p,) arrays, optional
        Bounds (default unbounded).
    variances : (n,) array, optional
        Variance of each point; weights are their normalised inverses.
    exclude : sequence of int
        Indices excluded by hand (reported as ``"by hand"``).
    outlier_alpha : float or None
        Family-wise level of the outlier rule; ``None`` disables it.
    confidence : float
        Confidence level of the intervals.
    solver : SolverOptions, optional
        Solver settings (default: converge fully, :data:`SOLVER_TOLERANCE`).
    pure_error : ((n,) array, (n,) int array), optional
        Per point, the scatter of the replicates it is the mean of, ``sum_i (y_ji - y_j)^2 / var_ji`` in the
        units of ``y^2 / variances`` (the unnormalised weights), and its degrees of freedom ``n_j - 1``; the
        included points' sums are pooled into ``s^2`` (module docstring). Default none.

    Returns
    -------
    LsqFit

    Raises
    ------
    ValueError
        If fewer than ``p + 1`` points are left (no residual degree of freedom for an interval).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float).reshape(-1)
    n = y.size
    p = len(names)
    x0 = np.asarray(x0, dtype=float).reshape(p)
    lo = np.full(p, -np.inf) if lower is None else np.asarray(lower, dtype=float).reshape(p)
    hi = np.full(p, np.inf) if upper is None else np.asarray(upper, dtype=float).reshape(p)
    weights = normalised_weights(variances, n)
    sqrt_w_all = np.sqrt(weights)
    pe_ss, pe_dof = _normalised_pure_error(pure_error, variances, n)
    included, exclusions = _hand_exclusions(exclude, n, p)

    params = x0
    nfev = njev = 0
    while True:
        idx = np.flatnonzero(included)
        xs, ys, sw = x[idx], y[idx], sqrt_w_all[idx]
        pe = (float(pe_ss[idx].sum()), int(pe_dof[idx].sum()))
        params, n_f, n_j = _solve(model, jac, xs, ys, sw, params, lo, hi, solver or SolverOptions())
        nfev, njev = nfev + n_f, njev + n_j
        free = ~_on_bound(params, lo, hi)
        r, cov, s2, dof, leverage, dof_free = _statistics(model, jac, xs, ys, sw, params, free, pe)
        exact = s2 <= (EXACT_FIT_RTOL * float(np.max(np.abs(ys)))) ** 2
        if outlier_alpha is None or idx.size < p + 3 or exact:
            break
        found = _outlier(r, leverage, pe, dof_free, outlier_alpha)
        if found is None:
            break
        included[idx[found[0]]] = False
        exclusions.append(Exclusion(index=int(idx[found[0]]), reason=found[1]))

    t_crit = float(stats.t.ppf(0.5 + confidence / 2.0, dof))
    half = t_crit * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    at_bound = _on_bound(params, lo, hi)
    params = np.where(at_bound & (np.abs(params - lo) <= np.abs(params - hi)), lo, params)
    params = np.where(at_bound & (np.abs(params - hi) < np.abs(params - lo)), hi, params)
    ys_fit = y[included]
    resid = ys_fit - model(params, x[included])
    ss_tot = float(np.sum((ys_fit - ys_fit.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0.0 else float("nan")
    return LsqFit(
        names=tuple(names),
        params=params,
        cov=cov,
        ci_low=np.maximum(params - half, lo),
        ci_high=np.minimum(params + half, hi),
        at_bound=at_bound,
        confidence=confidence,
        dof=dof,
        s2=s2,
        t_crit=t_crit,
        x=x,
        y=y,
        weights=weights,
        included=included,
        exclusions=tuple(exclusions),
        r2=r2,
        cost=0.5 * float(r @ r),
        nfev=nfev,
        njev=njev,
        pure_error_dof=pe[1],
    )


def prediction_band(
    fit: LsqFit, jac: JacobianFn, model: ModelFn, x_new: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Fitted curve with its confidence band (delta method, module docstring).

    Parameters
    ----------
    fit : LsqFit
    jac, model : callables
        The model and Jacobian the fit used.
    x_new : (m,) or (m, k) array
        Where to evaluate.

    Returns
    -------
    y, lo, hi : (m,) arrays
        Curve and the ``fit.confidence`` band of the *mean* response (not a prediction interval for a new
        point).
    """
    x_new = np.asarray(x_new, dtype=float)
    y = model(fit.params, x_new)
    g = jac(fit.params, x_new)
    var = np.einsum("ij,jk,ik->i", g, fit.cov, g)
    half = fit.t_crit * np.sqrt(np.clip(var, 0.0, None))
    return y, y - half, y + half
