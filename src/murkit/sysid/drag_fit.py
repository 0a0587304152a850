"""Drag-law fit ``f_D(u) = c1 |u| u + c2 u`` with ``c1, c2 >= 0`` (spec 03, identification step 4).

Bounded weighted least squares on the fused points (:mod:`murkit.sysid.lsq`): 95 % Student-t intervals on
``c1`` and ``c2``, a delta-method band on the curve, points excluded by hand (by index) or by the outlier rule
(Bonferroni test on externally studentised residuals), each exclusion reported. The law is linear in the
parameters, so for Gaussian point errors with the variances' ratios right the intervals are exact (when no
bound is active); a parameter at its bound (``c2 = 0`` for a purely quadratic axis) gets an interval clipped
at the bound.

For a rotational axis the same law reads ``K(q) = c1 |q| q + c2 q`` (torque N m, rate rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.sysid.defaults import DEFAULT_CONFIDENCE, DEFAULT_OUTLIER_ALPHA
from murkit.sysid.lsq import LsqFit, fit_least_squares, prediction_band

DRAG_PARAM_NAMES: tuple[str, str] = ("quadratic", "linear")
"""Names of ``c1`` (kg/m or kg m^2) and ``c2`` (kg/s or kg m^2/s)."""


def drag_model(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Drag law ``f_D(u) = c1 |u| u + c2 u`` (spec 03 step 4): (2,) ``c``, (n,) speeds -> (n,) forces."""
    u = np.asarray(u, dtype=float)
    return np.asarray(c[0] * np.abs(u) * u + c[1] * u)


def drag_jacobian(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``d f_D / d c = [|u| u, u]``, shape (n, 2)."""
    u = np.asarray(u, dtype=float)
    return np.column_stack([np.abs(u) * u, u])


@dataclass(frozen=True, kw_only=True, slots=True)
class DragFit:
    """A fitted drag law.

    Attributes
    ----------
    fit : LsqFit
        The least-squares result (``names = ("quadratic", "linear")``; data: speeds and forces).
    """

    fit: LsqFit

    @property
    def quadratic(self) -> float:
        """``c1``."""
        return float(self.fit.params[0])

    @property
    def linear(self) -> float:
        """``c2``."""
        return float(self.fit.params[1])

    def force(self, speed: np.ndarray | float) -> np.ndarray:
        """Fitted drag at the given speed(s)."""
        return drag_model(self.fit.params, np.atleast_1d(np.asarray(speed, dtype=float)))

    def band(self, speed: np.ndarray) -> tuple[np.ndarray, ...]:
        """Curve and its confidence band at (m,) speeds: ``(f, lo, hi)``."""
        return prediction_band(self.fit, drag_jacobian, drag_model, np.asarray(speed, dtype=float))

    def force_variance(self, speed: np.ndarray | float) -> np.ndarray:
        """Variance of the fitted mean drag at the given speed(s) (delta method): ``g^T Cov g``."""
        g = drag_jacobian(self.fit.params, np.atleast_1d(np.asarray(speed, dtype=float)))
        return np.asarray(np.einsum("ij,jk,ik->i", g, self.fit.cov, g))


def fit_drag(
    speed: np.ndarray,
    force: np.ndarray,
    *,
    variances: np.ndarray | None = None,
    exclude: Sequence[int] = (),
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    confidence: float = DEFAULT_CONFIDENCE,
    pure_error: tuple[np.ndarray, np.ndarray] | None = None,
) -> DragFit:
    """Fit ``f_D(u) = c1 |u| u + c2 u`` with ``c >= 0`` (module docstring).

    Parameters
    ----------
    speed : (n,) array
        Speeds (m/s, or rad/s for a rotational axis).
    force : (n,) array
        Hull drag (N, or N m), bracket already subtracted.
    variances : (n,) array, optional
        Variance of each point (from fusion); only their ratios matter.
    exclude : sequence of int
        Indices excluded by hand.
    outlier_alpha : float or None
        Level of the outlier rule (``None``: off).
    confidence : float
        Interval level (0.95).
    pure_error : ((n,) array, (n,) int array), optional
        Per point, the scatter of the runs fused into it and its degrees of freedom
        (:func:`murkit.sysid.lsq.fit_least_squares`).

    Returns
    -------
    DragFit
    """
    u = np.asarray(speed, dtype=float)
    f = np.asarray(force, dtype=float)
    # Unconstrained linear solution as the start (exact answer when no bound is active).
    A = drag_jacobian(np.zeros(2), u)
    c0 = np.linalg.lstsq(A, f, rcond=None)[0]
    fit = fit_least_squares(
        drag_model,
        drag_jacobian,
        u,
        f,
        names=DRAG_PARAM_NAMES,
        x0=np.maximum(c0, 0.0),
        lower=np.zeros(2),
        upper=np.full(2, np.inf),
        variances=variances,
        exclude=exclude,
        outlier_alpha=outlier_alpha,
        confidence=confidence,
        pure_error=pure_error,
    )
    return DragFit(fit=fit)
