"""Thrust allocation: desired body wrench -> thrusts -> PWMs, respecting saturation (spec 03, "Geometry").

The baseline of spec 03: the weighted pseudo-inverse of the 6 x n configuration matrix gives the thrusts, each
is clipped to its thruster's limits, and the inverse static thrust map (zero inflow) gives the PWMs. The
result reports what the PWMs actually produce (at zero inflow), so a saturated or unreachable wrench is never
hidden.

This is a numerical procedure (NumPy only), not a model: controllers call it, physics never does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.backend import NUMPY, Array
from murkit.errors import MurkitInputError, ParameterError
from murkit.propulsion.geometry import configuration_matrix
from murkit.propulsion.params import ThrusterParams, pwm_limits
from murkit.propulsion.thrust import ThrustModel, dead_zone_edge_thrust, pwm_from_thrust, thrust

#: Singular values below this fraction of the largest are treated as zero in the pseudo-inverse, so a
#: rank-deficient layout (standard BlueROV2: rank 5) gets the least-squares, minimum-weighted-norm solution.
PINV_RCOND = 1e-10


@dataclass(frozen=True, kw_only=True, slots=True)
class Allocation:
    """Result of :func:`allocate` (all arrays read-only, {b} frame, zero inflow).

    Attributes
    ----------
    pwm_us : (n,) array
        Commands, us, within each thruster's ``[pwm_min_us, pwm_max_us]``.
    thrust : (n,) array
        Thrusts these commands produce at zero inflow, N: the saturated thrusts, except that one inside the
        dead-zone gap becomes 0 or the edge thrust (whichever is nearer).
    wrench_achieved : (6,) array
        ``B @ thrust``, N and N m.
    wrench_error : (6,) array
        Desired minus achieved wrench, N and N m (nonzero when saturated or outside the range of B).
    saturated : (n,) bool array
        Whether the unconstrained thrust of the thruster was outside its limits and was clipped.
    """

    pwm_us: np.ndarray
    thrust: np.ndarray
    wrench_achieved: np.ndarray
    wrench_error: np.ndarray
    saturated: np.ndarray

    def __post_init__(self) -> None:
        for key in ("pwm_us", "thrust", "wrench_achieved", "wrench_error", "saturated"):
            arr = np.array(getattr(self, key))
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)


def thrust_limits(
    thruster: ThrusterParams, rho: float, voltage_V: float | None = None
) -> tuple[float, float]:
    """Thrust range of a thruster: static thrust at ``pwm_min_us`` and ``pwm_max_us``, zero inflow (spec 03).

    Parameters
    ----------
    thruster : ThrusterParams
        Model and command limits.
    rho : float
        Water density, kg/m^3.
    voltage_V : float, optional
        Supply voltage, V (voltage-dependent maps only; default their nominal voltage).

    Returns
    -------
    lo, hi : float
        Lowest and highest thrust, N (``lo < 0 < hi`` when the limits straddle the dead zone).
    """
    a = float(thrust(NUMPY, thruster.pwm_min_us, 0.0, thruster.model, rho, voltage_V))
    b = float(thrust(NUMPY, thruster.pwm_max_us, 0.0, thruster.model, rho, voltage_V))
    return min(a, b), max(a, b)


def allocation_matrix(B: Array, weights: Array | None = None) -> np.ndarray:
    """Weighted pseudo-inverse ``B_W^+ = W^{-1/2} (B W^{-1/2})^+`` of a configuration matrix (spec 03).

    ``tau = B_W^+ wrench`` minimises ``sum_j w_j tau_j^2`` among the thrusts whose wrench ``B tau`` is the
    least-squares fit of ``wrench`` (exact when ``wrench`` is in the range of B; for a full-row-rank B this is
    ``W^-1 B^T (B W^-1 B^T)^-1``).

    Parameters
    ----------
    B : (6, n) array
        Configuration matrix.
    weights : (n,) array, optional
        Positive effort weights ``w_j`` (default ones): a larger weight spares that thruster.

    Returns
    -------
    (n, 6) array
        Allocation matrix.
    """
    mat = np.asarray(B, dtype=float)
    n = mat.shape[1]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ParameterError(f"'weights' must be {n} positive finite numbers", key="weights")
    scale = 1.0 / np.sqrt(w)
    pinv: np.ndarray = scale[:, None] * np.linalg.pinv(mat * scale[None, :], rcond=PINV_RCOND)
    return pinv


def _round_dead_zone_gap(tau: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Round thrusts inside the gap ``(edge_reverse, edge_forward)`` to the nearer of 0 and the edge, N."""
    lo, hi = edges[:, 0], edges[:, 1]
    up = np.where(tau >= 0.5 * hi, hi, 0.0)
    down = np.where(tau <= 0.5 * lo, lo, 0.0)
    rounded: np.ndarray = np.where(
        (tau > 0.0) & (tau < hi), up, np.where((tau < 0.0) & (tau > lo), down, tau)
    )
    return rounded


def _model_groups(thrusters: Sequence[ThrusterParams]) -> list[tuple[ThrustModel, np.ndarray]]:
    """Thrusters grouped by equal thrust model, as (model, indices), so each group is mapped in one call."""
    groups: list[tuple[ThrustModel, list[int]]] = []
    for j, th in enumerate(thrusters):
        for model, members in groups:
            if th.model == model:
                members.append(j)
                break
        else:
            groups.append((th.model, [j]))
    return [(model, np.array(members)) for model, members in groups]


def allocate(
    wrench_b: Array,
    thrusters: Sequence[ThrusterParams],
    *,
    rho: float = 1000.0,
    weights: Array | None = None,
    voltage_V: float | None = None,
) -> Allocation:
    """Allocate a desired body wrench to the thrusters' PWMs (spec 03, allocation baseline).

    1. ``tau* = B_W^+ wrench`` (:func:`allocation_matrix`);
    2. ``tau_sat = clip(tau*, lo_j, hi_j)`` with :func:`thrust_limits` (plain clipping, no redistribution);
    3. a thrust inside the dead-zone gap (nonzero but smaller than the edge thrust of
       :func:`~murkit.propulsion.thrust.dead_zone_edge_thrust`) is rounded to the nearer of 0 and the edge
       thrust, the smaller error for that thruster (this also keeps round-off-level thrusts at exactly the
       neutral PWM);
    4. ``PWM = pwm_from_thrust(tau)`` (exact inverse of the static map: 0 N -> neutral PWM, the edge thrust ->
       just outside the dead zone), clipped to the command limits against round-off;
    5. the reported thrust is the static thrust of those PWMs and the achieved wrench is ``B @ thrust``.

    Parameters
    ----------
    wrench_b : (6,) array
        Desired force (N) and moment about the CoM (N m) in {b}.
    thrusters : sequence of ThrusterParams
        Layout, thrust models and command limits.
    rho : float
        Water density, kg/m^3.
    weights : (n,) array, optional
        Effort weights (default ones).
    voltage_V : float, optional
        Supply voltage of the module, V: a voltage-dependent map (:class:`PowerLawMap`) is inverted there, so
        a sagging battery needs more PWM for the same thrust (default the map's nominal voltage; the source's
        laws ignore it).

    Returns
    -------
    Allocation
        Commands, thrusts, achieved wrench, error and saturation flags.
    """
    wrench = np.asarray(wrench_b, dtype=float).reshape(-1)
    if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
        raise MurkitInputError("the desired wrench must be 6 finite numbers", key="wrench")
    B = configuration_matrix(thrusters)
    tau_star = allocation_matrix(B, weights) @ wrench
    n = len(thrusters)
    pwm_lo, pwm_hi = pwm_limits(thrusters)
    lo, hi, edge_lo, edge_hi = (np.zeros(n) for _ in range(4))
    for model, idx in _model_groups(thrusters):
        a = thrust(NUMPY, pwm_lo[idx], np.zeros(idx.size), model, rho, voltage_V)
        b = thrust(NUMPY, pwm_hi[idx], np.zeros(idx.size), model, rho, voltage_V)
        lo[idx], hi[idx] = np.minimum(a, b), np.maximum(a, b)
        edge_lo[idx], edge_hi[idx] = dead_zone_edge_thrust(model, rho, voltage_V)
    tau_sat = np.clip(tau_star, lo, hi)
    saturated = (tau_star < lo) | (tau_star > hi)
    tau_cmd = _round_dead_zone_gap(tau_sat, np.column_stack([edge_lo, edge_hi]))
    pwm = np.zeros(n)
    produced = np.zeros(n)
    for model, idx in _model_groups(thrusters):
        pwm[idx] = np.clip(pwm_from_thrust(tau_cmd[idx], model, rho, voltage_V), pwm_lo[idx], pwm_hi[idx])
        produced[idx] = thrust(NUMPY, pwm[idx], np.zeros(idx.size), model, rho, voltage_V)
    achieved = B @ produced
    return Allocation(
        pwm_us=pwm,
        thrust=produced,
        wrench_achieved=achieved,
        wrench_error=wrench - achieved,
        saturated=saturated,
    )
