"""Fusion of repeated runs at one speed by weighted least squares (spec 03, identification step 2).

``P = (P_1^-1 + ... + P_n^-1)^-1``, ``x = P (P_1^-1 mu_1 + ... + P_n^-1 mu_n)``: the minimum-variance unbiased
combination of independent estimates ``mu_i`` with covariances ``P_i``.

Runs with zero variance (noise-free data) are exact: if any is present, the fused value is the plain mean of
the exact runs and ``P = 0``.

Repeated runs usually scatter more than their within-run noise says (carriage speed, water, mounting): when
fusing runs at one speed, :func:`fuse_runs` applies the Particle Data Group scale factor
``S = sqrt(chi^2 / (n - 1))``, ``chi^2 = sum (mu_i - x)^2 / P_i``, to the fused variance, ``P <- S^2 P``,
when ``S > 1`` (Review of Particle Physics, "Introduction: unconstrained averaging"). The fused value is the
WLS formula's; only its variance grows to match the observed scatter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def wls_fuse(means: np.ndarray, covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fuse ``n`` estimates of a ``d``-vector (module docstring).

    Parameters
    ----------
    means : (n,) or (n, d) array
        Estimates ``mu_i``.
    covariances : (n,) or (n, d, d) array
        Their variances (scalar case) or covariance matrices ``P_i`` (symmetric positive semi-definite).

    Returns
    -------
    x : (d,) array (``()`` shaped for scalar input)
        Fused estimate.
    P : (d, d) array (``()`` shaped for scalar input)
        Its covariance.
    """
    mu = np.asarray(means, dtype=float)
    cov = np.asarray(covariances, dtype=float)
    scalar = mu.ndim == 1
    if scalar:
        mu = mu[:, None]
        cov = cov.reshape(-1, 1, 1)
    n, d = mu.shape
    if n == 0:
        raise ValueError("nothing to fuse")
    if cov.shape != (n, d, d):
        raise ValueError(f"covariances have shape {cov.shape}, expected {(n, d, d)}")
    exact = np.array([np.allclose(c, 0.0, atol=0.0) for c in cov])
    if exact.any():
        x = mu[exact].mean(axis=0)
        P = np.zeros((d, d))
    else:
        info = np.linalg.inv(cov)
        P = np.linalg.inv(info.sum(axis=0))
        x = P @ np.einsum("nij,nj->i", info, mu)
    if scalar:
        return np.asarray(x[0]), np.asarray(P[0, 0])
    return x, P


@dataclass(frozen=True, kw_only=True, slots=True)
class RunPoint:
    """One run reduced to a point: its speed and the steady mean of the force (or torque) at that speed.

    Attributes
    ----------
    label : str
        Where it came from (``file#run``).
    speed : float
        Mean speed over the steady segment (m/s or rad/s).
    mean : float
        Steady mean (N or N m), after bookkeeping.
    variance : float
        Variance of that mean (``P_i``).
    """

    label: str
    speed: float
    mean: float
    variance: float


@dataclass(frozen=True, kw_only=True, slots=True)
class FusedPoint:
    """Runs at one speed fused by :func:`wls_fuse`.

    Attributes
    ----------
    speed : float
        Fused speed (same weights as the force).
    mean : float
        Fused force ``x``.
    variance : float
        Its variance ``P``.
    labels : tuple of str
        The runs fused.
    """

    speed: float
    mean: float
    variance: float
    labels: tuple[str, ...]


def group_by_speed(
    points: Sequence[RunPoint], *, rel_tol: float = 0.03, abs_tol: float = 0.01
) -> list[list[RunPoint]]:
    """Group runs whose speeds agree: sorted by speed, a run joins the group if within tolerance of its first.

    Parameters
    ----------
    points : sequence of RunPoint
    rel_tol, abs_tol : float
        Two speeds agree when they differ by at most ``max(rel_tol |speed|, abs_tol)``.

    Returns
    -------
    list of groups, in increasing speed
    """
    groups: list[list[RunPoint]] = []
    for p in sorted(points, key=lambda q: q.speed):
        if groups:
            ref = groups[-1][0].speed
            if abs(p.speed - ref) <= max(rel_tol * abs(ref), abs_tol):
                groups[-1].append(p)
                continue
        groups.append([p])
    return groups


def scale_factor(means: np.ndarray, variances: np.ndarray, fused: float) -> float:
    """PDG scale factor ``S = sqrt(chi^2 / (n - 1))`` of estimates around their fused value (1 if n < 2).

    Parameters
    ----------
    means, variances : (n,) arrays
        Estimates and their variances (> 0).
    fused : float
        The fused value.

    Returns
    -------
    float
    """
    mu = np.asarray(means, dtype=float)
    var = np.asarray(variances, dtype=float)
    if mu.size < 2 or np.any(var <= 0.0):
        return 1.0
    chi2 = float(np.sum((mu - fused) ** 2 / var))
    return float(np.sqrt(chi2 / (mu.size - 1)))


def fuse_runs(
    points: Sequence[RunPoint], *, rel_tol: float = 0.03, abs_tol: float = 0.01, inflate: bool = True
) -> list[FusedPoint]:
    """Group runs by speed (:func:`group_by_speed`) and fuse each group (:func:`wls_fuse`).

    Parameters
    ----------
    points : sequence of RunPoint
    rel_tol, abs_tol : float
        Speed tolerances of the grouping.
    inflate : bool
        Scale the fused variance by ``S^2`` when the runs scatter more than their variances say (``S > 1``,
        module docstring).

    Returns
    -------
    list of FusedPoint, in increasing speed
    """
    fused: list[FusedPoint] = []
    for group in group_by_speed(points, rel_tol=rel_tol, abs_tol=abs_tol):
        var = np.array([p.variance for p in group])
        stacked = np.array([[p.mean, p.speed] for p in group])
        if np.any(var <= 0.0):
            weights = (var <= 0.0).astype(float)
        else:
            weights = 1.0 / var
        x, P = wls_fuse(stacked[:, 0], var)
        if inflate:
            P = P * max(1.0, scale_factor(stacked[:, 0], var, float(x)) ** 2)
        speed = float(np.sum(weights * stacked[:, 1]) / np.sum(weights))
        fused.append(
            FusedPoint(speed=speed, mean=float(x), variance=float(P), labels=tuple(p.label for p in group))
        )
    return fused
