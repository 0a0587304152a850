"""Run-to-run scatter pooled across points: the fusion of repeated runs of the drag and thruster fits (issue 16).

Each run ``i`` at speed ``j`` gives a steady mean ``mu_ji`` with the variance of that mean ``v_ji`` (from the
run's own noise, :mod:`murkit.sysid.steady`). Repeated runs scatter more than that (carriage speed, water,
mounting), by an amount that grows with the drag. The model is a random run effect proportional to the drag
(a constant coefficient of variation ``kappa``, the same at every speed):

    ``mu_ji = F_j + b_ji + e_ji``,  ``b_ji ~ N(0, kappa^2 F_j^2)``,  ``e_ji ~ N(0, v_ji)``,

so ``Var mu_ji = v_ji + kappa^2 F_j^2``. One ``kappa`` is estimated from the scatter of every speed together
(a method-of-moments estimate, as DerSimonian & Laird's for a meta-analysis, *Controlled Clinical Trials* 7,
1986, with the between-run variance scaled by ``F_j^2``): per speed, the unweighted scatter
``S_j = sum_i (mu_ji - mean_j)^2`` has expectation ``(n_j - 1) (vbar_j + kappa^2 F_j^2)`` (``vbar_j`` the mean
of the ``v_ji``, ``F_j`` taken as ``|mean_j|``), so each speed estimates
``k_j = (S_j / (n_j - 1) - vbar_j) / F_j^2``; they are combined with weights
``(n_j - 1) F_j^4 / (vbar_j + kappa^2 F_j^2)^2`` (inverse variances under the model, iterated from
``kappa = 0``) and the result clipped at 0.

Then each speed is fused by :func:`murkit.sysid.fusion.wls_fuse` with the variances ``v_ji + kappa^2 F_j^2``,
and its runs' scatter about the fused value, ``sum_i (mu_ji - x_j)^2 / (v_ji + kappa^2 F_j^2)`` with
``n_j - 1`` degrees of freedom, is kept as the fit's *pure error* (:mod:`murkit.sysid.lsq`). The per-speed
scale factor of :func:`murkit.sysid.fusion.fuse_runs` is not used here: from two runs it has one degree of
freedom and scatters the point weights by orders of magnitude (issue 16: 82 % coverage of nominal 95 %
intervals); one ``kappa`` from all speeds and a scale from all runs do not.

The same model serves the thruster map (:mod:`murkit.sysid.power_law_fit`): a "speed" is then a PWM at a
supply voltage, the drag its thrust (or current), and repeated rows of a steady-point table are its runs
(:func:`pool_groups`, with the points grouped by the caller).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.sysid.fusion import FusedPoint, RunPoint, group_by_speed, wls_fuse

KAPPA_ITERATIONS = 5
"""Re-weighting passes of the ``kappa`` estimate (it settles in two or three)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class PooledFusion:
    """Runs fused per speed with the run-to-run scatter pooled across speeds (module docstring).

    Attributes
    ----------
    points : tuple of FusedPoint
        One per speed, in increasing speed; ``variance`` includes the run-to-run scatter.
    relative_scatter : float
        ``kappa``, the run-to-run standard deviation as a fraction of the drag (0 without repeated runs).
    pure_error_ss : (m,) array
        Per point, ``sum_i (mu_ji - x_j)^2 / (v_ji + kappa^2 F_j^2)`` (0 for a single run).
    pure_error_dof : (m,) int array
        Per point, ``n_j - 1``.
    """

    points: tuple[FusedPoint, ...]
    relative_scatter: float
    pure_error_ss: np.ndarray
    pure_error_dof: np.ndarray


def relative_scatter(groups: Sequence[Sequence[RunPoint]]) -> float:
    """``kappa`` from the runs of every speed together (module docstring).

    Parameters
    ----------
    groups : sequence of sequences of RunPoint
        Runs grouped by speed (:func:`murkit.sysid.fusion.group_by_speed`).

    Returns
    -------
    float
        ``kappa >= 0`` (0 when no speed has two runs or the runs scatter no more than their own noise says).
    """
    rows = []
    for g in groups:
        if len(g) < 2:
            continue
        mu = np.array([p.mean for p in g])
        scatter = float(np.sum((mu - mu.mean()) ** 2))
        rows.append((len(g) - 1, scatter, float(np.mean([p.variance for p in g])), float(mu.mean()) ** 2))
    if not rows:
        return 0.0
    dof, S, vbar, F2 = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    excess = S / dof - vbar  # estimates kappa^2 F^2 per speed
    kappa2 = 0.0
    for _ in range(KAPPA_ITERATIONS):
        var = vbar + kappa2 * F2
        if not np.all(var > 0.0):  # noise-free runs: weigh every speed alike
            var = np.ones_like(var)
        a = dof * F2 / var**2  # weight of excess_j / F2_j, times F2_j (no division by a vanishing drag)
        if not np.sum(a * F2) > 0.0:
            return 0.0
        kappa2 = max(0.0, float(np.sum(a * excess) / np.sum(a * F2)))
    return float(np.sqrt(kappa2))


def pool_runs(points: Sequence[RunPoint], *, rel_tol: float = 0.03, abs_tol: float = 0.01) -> PooledFusion:
    """Group runs by speed, estimate ``kappa`` and fuse each speed (module docstring).

    Parameters
    ----------
    points : sequence of RunPoint
        Every usable run (speed in m/s or rad/s, mean and variance of the mean in N or N m and their squares).
    rel_tol, abs_tol : float
        Speed tolerances of the grouping (:func:`murkit.sysid.fusion.group_by_speed`).

    Returns
    -------
    PooledFusion
    """
    return pool_groups(group_by_speed(points, rel_tol=rel_tol, abs_tol=abs_tol))


def pool_groups(groups: Sequence[Sequence[RunPoint]], *, floor: float = 0.0) -> PooledFusion:
    """Estimate ``kappa`` from runs already grouped into points and fuse each point (module docstring).

    Parameters
    ----------
    groups : sequence of sequences of RunPoint
        The runs of each point (a speed, or a PWM at a voltage: :func:`murkit.sysid.power_law_fit.fit_direction`).
    floor : float
        Smallest value of ``|F_j|`` in the run-to-run variance ``kappa^2 F_j^2`` (units of the means): a point
        whose mean is (near) zero, e.g. inside a thruster's dead band, would otherwise get an infinite weight;
        such points (``|F_j| < floor``) are also left out of the estimate of ``kappa``.

    Returns
    -------
    PooledFusion
    """
    kappa = relative_scatter([g for g in groups if abs(float(np.mean([p.mean for p in g]))) >= floor])
    fused, ss, dof = [], [], []
    for g in groups:
        mu = np.array([p.mean for p in g])
        speed = np.array([p.speed for p in g])
        var = np.array([p.variance for p in g]) + kappa**2 * max(abs(float(mu.mean())), floor) ** 2
        x, P = wls_fuse(mu, var)
        if np.all(var > 0.0):
            w = 1.0 / var
            ss.append(float(np.sum((mu - float(x)) ** 2 * w)))
            dof.append(len(g) - 1)
        else:  # exact runs: their plain mean, no scatter to pool
            w = (var <= 0.0).astype(float)
            ss.append(0.0)
            dof.append(0)
        fused.append(
            FusedPoint(
                speed=float(np.sum(w * speed) / np.sum(w)),
                mean=float(x),
                variance=float(P),
                labels=tuple(p.label for p in g),
            )
        )
    return PooledFusion(
        points=tuple(fused),
        relative_scatter=kappa,
        pure_error_ss=np.array(ss),
        pure_error_dof=np.array(dof, dtype=int),
    )
