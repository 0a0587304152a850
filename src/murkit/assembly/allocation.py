"""Thrust allocation across a welded assembly (spec 03, "Geometry", applied to the morphology of spec 02).

Every thruster j of module i is seen from the assembly frame {a} (:mod:`murkit.assembly.frame`): it sits at
``r_i + C_i p_j`` and pushes along ``C_i t_j``, so the assembly's configuration matrix about the combined CoM is
``B_a = [C_i t_j ; (r_i + C_i p_j) x C_i t_j]`` column by column, the same as ``G^T blockdiag(B_i)``.

Two allocators map a desired assembly wrench (force N, moment N m about the combined CoM, in {a}) to thrusts:

* **baseline** (:func:`allocate_pinv`): weighted pseudo-inverse; if a thrust falls outside its limits the whole
  thrust vector is scaled down until it fits, so the achieved wrench keeps the desired direction;
* **constrained QP** (:class:`QpAllocator`, OSQP through qpsolvers): minimum weighted effort with the exact
  wrench as an equality when that is feasible within the thrust bounds and rate limits, otherwise the
  least-squares wrench error under the bounds (then least effort).

Both then turn thrusts into PWMs with the inverse static map (zero inflow) and report the wrench those PWMs
produce. :func:`actuation_report` states per degree of freedom what the layout can and cannot actuate.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.assembly.frame import AssemblyFrame
from murkit.backend import NUMPY
from murkit.errors import ParameterError
from murkit.multibody.morphology import Morphology
from murkit.propulsion.geometry import configuration_matrix
from murkit.propulsion.params import ThrusterParams, pwm_limits
from murkit.propulsion.thrust import dead_zone_edge_thrust, pwm_from_thrust, thrust

DOF_NAMES = ("X", "Y", "Z", "K", "M", "N")
"""Wrench components in {a}: forces (N) along x, y, z, moments (N m) about x, y, z (roll, pitch, yaw)."""

#: Relative singular-value threshold of the rank decision (exact geometry gives zeros at round-off level).
RANK_RTOL = 1e-9
#: A unit wrench direction counts as inside / outside the actuated subspace below this distance (round-off).
SUBSPACE_TOL = 1e-7
#: OSQP tolerances: tight enough that an exact (feasible) wrench is reproduced to ~1e-6 N after polishing.
QP_EPS = 1e-9


@dataclass(frozen=True, kw_only=True, slots=True)
class AssemblyThruster:
    """One thruster seen from the assembly frame.

    Attributes
    ----------
    module : str
        Module it belongs to.
    index : int
        0-based position in that module's thruster list (column ``<module>.pwm<index+1>``).
    params : ThrusterParams
        Its parameters with position and axis expressed in {a} about the combined CoM.
    lo, hi : float
        Thrust range at zero inflow, N.
    voltage_V : float or None
        Supply voltage of its module, V (None: its map's nominal voltage; the source's laws ignore it).
    """

    module: str
    index: int
    params: ThrusterParams
    lo: float
    hi: float
    voltage_V: float | None = None


@dataclass(frozen=True, kw_only=True)
class AssemblyLayout:
    """The active thrusters of an assembly and its configuration matrix about the combined CoM.

    Attributes
    ----------
    frame : AssemblyFrame
    thrusters : tuple of AssemblyThruster
        Active thrusters (excluded ones are left out).
    excluded : frozenset of (module, index)
        Thrusters left out (failed), commanded neutral.
    B : (6, m) array
        Configuration matrix ``[t ; p x t]`` in {a}, N per N and N m per N.
    lo, hi : (m,) arrays
        Thrust bounds, N.
    rho : float
        Water density the limits were computed for, kg/m^3.
    neutral_pwm : mapping of module name to (n_i,) array
        Neutral PWM of every thruster of each module with thrusters (active or not), us.
    edge_lo, edge_hi : (m,) arrays
        Smallest nonzero reverse / forward thrusts (dead-zone edges), N.
    """

    frame: AssemblyFrame
    thrusters: tuple[AssemblyThruster, ...]
    excluded: frozenset[tuple[str, int]]
    B: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rho: float
    neutral_pwm: Mapping[str, np.ndarray]
    edge_lo: np.ndarray
    edge_hi: np.ndarray

    def groups(self) -> list[tuple[Any, np.ndarray, float | None]]:
        """Active thrusters grouped by equal thrust model and supply voltage: (model, indices, voltage)."""
        out: list[tuple[Any, float | None, list[int]]] = []
        for j, th in enumerate(self.thrusters):
            for model, volt, members in out:
                if th.params.model == model and th.voltage_V == volt:
                    members.append(j)
                    break
            else:
                out.append((th.params.model, th.voltage_V, [j]))
        return [(model, np.array(members), volt) for model, volt, members in out]

    @property
    def size(self) -> int:
        """Number of active thrusters."""
        return len(self.thrusters)


def thrust_range(th: ThrusterParams, rho: float, voltage_V: float | None = None) -> tuple[float, float]:
    """Lowest and highest static thrust of a thruster (its PWM limits, zero inflow, supply voltage V), N."""
    a = float(thrust(NUMPY, th.pwm_min_us, 0.0, th.model, rho, voltage_V))
    b = float(thrust(NUMPY, th.pwm_max_us, 0.0, th.model, rho, voltage_V))
    return min(a, b), max(a, b)


def assembly_layout(
    frame: AssemblyFrame,
    morphology: Morphology,
    *,
    rho: float = 1000.0,
    excluded: Collection[tuple[str, int]] = (),
    voltages: Mapping[str, float] | None = None,
) -> AssemblyLayout:
    """Thrusters of an assembly expressed about its combined CoM in {a} (module docstring).

    Parameters
    ----------
    frame : AssemblyFrame
        The component's frame (offsets ``r_i``, rotations ``C_i``).
    morphology : Morphology
        Source of the modules' thruster layouts.
    rho : float
        Water density, kg/m^3 (thrust limits).
    excluded : collection of (module, 0-based index)
        Thrusters to leave out (failed).
    voltages : mapping of module name to float, optional
        Supply voltage of each module, V: the thrust limits, dead-zone edges and the PWM of a wanted thrust
        of voltage-dependent maps are taken there (absent: their nominal voltage).
    """
    out = []
    neutral: dict[str, np.ndarray] = {}
    skip = frozenset(excluded)
    for i, name in enumerate(frame.names):
        mod = morphology.module(name)
        if mod.thrusters:
            neutral[name] = np.array([th.model.neutral_us for th in mod.thrusters])
        for j, th in enumerate(mod.thrusters):
            if (name, j) in skip:
                continue
            moved = dataclasses.replace(
                th, position=frame.r[i] + frame.C[i] @ th.position, direction=frame.C[i] @ th.direction
            )
            volt = (voltages or {}).get(name)
            lo, hi = thrust_range(th, rho, volt)
            out.append(AssemblyThruster(module=name, index=j, params=moved, lo=lo, hi=hi, voltage_V=volt))
    B = configuration_matrix([t.params for t in out]) if out else np.zeros((6, 0))
    edges = _edges(out, rho)
    return AssemblyLayout(
        frame=frame,
        thrusters=tuple(out),
        excluded=skip,
        B=B,
        lo=np.array([t.lo for t in out]),
        hi=np.array([t.hi for t in out]),
        rho=rho,
        neutral_pwm=neutral,
        edge_lo=edges[:, 0],
        edge_hi=edges[:, 1],
    )


def _edges(thrusters: Sequence[AssemblyThruster], rho: float) -> np.ndarray:
    """Dead-zone edge thrusts (m, 2) ``[reverse, forward]`` of thrusters at their voltages, N."""
    edges = [dead_zone_edge_thrust(t.params.model, rho, t.voltage_V) for t in thrusters]
    return np.array(edges).reshape(-1, 2)


def layout_at_voltages(layout: AssemblyLayout, voltages: Mapping[str, float]) -> AssemblyLayout:
    """The same thrusters at other supply voltages: thrust limits, dead-zone edges and PWM inversion there.

    The cheap path of a battery sag: ``B`` and the frame are kept, two limits and two edges per thruster redone.

    Parameters
    ----------
    layout : AssemblyLayout
    voltages : mapping of module name to float
        Supply voltage of each module, V; a module absent keeps the voltage its thrusters had (None: their
        maps' nominal voltage). The source's laws ignore voltage.

    Returns
    -------
    AssemblyLayout
        ``layout`` itself when no thruster's voltage changes.
    """
    volts = [voltages.get(t.module, t.voltage_V) for t in layout.thrusters]
    if all(v == t.voltage_V for v, t in zip(volts, layout.thrusters, strict=True)):
        return layout
    out = []
    for th, volt in zip(layout.thrusters, volts, strict=True):
        a, b = thrust_range(th.params, layout.rho, volt)
        out.append(dataclasses.replace(th, lo=a, hi=b, voltage_V=volt))
    edges = _edges(out, layout.rho)
    lo, hi = np.array([t.lo for t in out]), np.array([t.hi for t in out])
    return dataclasses.replace(
        layout, thrusters=tuple(out), lo=lo, hi=hi, edge_lo=edges[:, 0], edge_hi=edges[:, 1]
    )


# --- what the layout can actuate -------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class ActuationReport:
    """What an assembly can and cannot actuate (rank and singular directions of its configuration matrix).

    The analysis scales the moment rows by ``1 / length`` (``length``: the largest thruster distance from the
    combined CoM) so forces and moments compare in newtons.

    Attributes
    ----------
    rank : int
        Rank of B (6 = fully actuated).
    singular_values : (6,) array
        Singular values of the scaled B, N per N, largest first (zeros padded).
    length : float
        Moment scale, m.
    actuated : (6, rank) array
        Orthonormal basis of the attainable wrench directions, in **unscaled** wrench units (columns normalised
        so that ``B B^+`` projects onto their span).
    unactuated : (6, 6 - rank) array
        Unit left null vectors n of B: every attainable wrench w satisfies ``n^T w = 0`` (e.g. a standard
        BlueROV2: ``M - 0.085 X = 0``, pitch moment only with surge force).
    dof : mapping of DOF name to ``"independent"`` / ``"coupled"`` / ``"none"``
        Whether a pure wrench along that DOF is attainable alone, only together with others, or not at all.
    coupled_with : mapping of DOF name to tuple of DOF names
        For a coupled DOF, the DOFs it is tied to through the unactuated directions.
    capacity : mapping of DOF name to (negative, positive) float
        Largest pure wrench along that DOF within the thrust bounds (N or N m; 0 for a DOF that is not
        independent).
    """

    rank: int
    singular_values: np.ndarray
    length: float
    actuated: np.ndarray
    unactuated: np.ndarray
    dof: Mapping[str, str]
    coupled_with: Mapping[str, tuple[str, ...]]
    capacity: Mapping[str, tuple[float, float]]

    def describe(self) -> list[str]:
        """Human-readable lines: one per DOF, then the unactuated directions."""
        lines = [f"rank {self.rank} of 6"]
        for d in DOF_NAMES:
            kind = self.dof[d]
            if kind == "independent":
                lo, hi = self.capacity[d]
                lines.append(f"{d}: independent ({lo:.1f} .. {hi:.1f})")
            elif kind == "coupled":
                lines.append(f"{d}: only together with {', '.join(self.coupled_with[d])}")
            else:
                lines.append(f"{d}: not actuated")
        for col in self.unactuated.T:
            terms = [f"{v:+.3f} {d}" for v, d in zip(col, DOF_NAMES, strict=True) if abs(v) > 1e-6]
            lines.append("attainable wrenches satisfy " + " ".join(terms) + " = 0")
        return lines


def _scale(length: float) -> np.ndarray:
    return np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])


def max_along(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, direction: np.ndarray) -> float:
    """Largest ``s >= 0`` with ``B t = s d`` for some ``lo <= t <= hi`` (linear programme), in units of ``d``."""
    m = B.shape[1]
    if m == 0:
        return 0.0
    c = np.r_[np.zeros(m), -1.0]
    A_eq = np.hstack([B, -direction.reshape(6, 1)])
    bounds = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)] + [(0.0, None)]
    import scipy.optimize  # here: 0.4 s to import, paid only by a run that allocates thrust

    res = scipy.optimize.linprog(c, A_eq=A_eq, b_eq=np.zeros(6), bounds=bounds, method="highs")
    return float(res.x[-1]) if res.status == 0 else 0.0


def actuation_report(layout: AssemblyLayout) -> ActuationReport:
    """Rank, singular directions and per-DOF actuation of an assembly layout (see :class:`ActuationReport`)."""
    B = layout.B
    if B.shape[1] == 0:
        z = np.zeros(6)
        return ActuationReport(
            rank=0,
            singular_values=z,
            length=1.0,
            actuated=np.zeros((6, 0)),
            unactuated=np.eye(6),
            dof=dict.fromkeys(DOF_NAMES, "none"),
            coupled_with={d: () for d in DOF_NAMES},
            capacity={d: (0.0, 0.0) for d in DOF_NAMES},
        )
    positions = np.array([t.params.position for t in layout.thrusters])
    length = max(float(np.max(np.linalg.norm(positions, axis=1))), 1e-3)
    S = _scale(length)
    Bs = S[:, None] * B
    U, sv, _ = np.linalg.svd(Bs, full_matrices=True)
    sv_full = np.zeros(6)
    sv_full[: sv.size] = sv
    rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size else 0
    Ur, Un = U[:, :rank], U[:, rank:]
    dof: dict[str, str] = {}
    coupled: dict[str, tuple[str, ...]] = {}
    capacity: dict[str, tuple[float, float]] = {}
    for k, d in enumerate(DOF_NAMES):
        e = np.zeros(6)
        e[k] = 1.0
        inside = np.linalg.norm(Ur.T @ e)
        outside = np.linalg.norm(Un.T @ e)
        if outside < SUBSPACE_TOL:
            dof[d] = "independent"
            capacity[d] = (-max_along(B, layout.lo, layout.hi, -e), max_along(B, layout.lo, layout.hi, e))
        elif inside < SUBSPACE_TOL:
            dof[d] = "none"
            capacity[d] = (0.0, 0.0)
        else:
            dof[d] = "coupled"
            capacity[d] = (0.0, 0.0)
        partners = set()
        for col in Un.T:
            if abs(col[k]) > SUBSPACE_TOL:
                partners |= {DOF_NAMES[j] for j in range(6) if j != k and abs(col[j]) > SUBSPACE_TOL}
        coupled[d] = tuple(sorted(partners, key=DOF_NAMES.index)) if dof[d] == "coupled" else ()
    un = Un * S[:, None]  # left null vectors of B: attainable wrenches w satisfy un^T w = 0
    un = un / np.linalg.norm(un, axis=0, keepdims=True) if un.size else un
    act = Ur / S[:, None]
    act = act / np.linalg.norm(act, axis=0, keepdims=True) if act.size else act
    return ActuationReport(
        rank=rank,
        singular_values=sv_full,
        length=length,
        actuated=act,
        unactuated=un,
        dof=dof,
        coupled_with=coupled,
        capacity=capacity,
    )


# --- allocation --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class AssemblyAllocation:
    """Result of an assembly allocation (zero inflow, {a} frame).

    Attributes
    ----------
    thrust : (m,) array
        Thrusts the PWMs produce at zero inflow, N (active thrusters, layout order).
    thrust_wanted : (m,) array
        The allocator's thrusts before the PWM map (dead-zone rounding), N.
    pwm_us : mapping of module name to (n_i,) array
        PWM per module, all its thrusters (excluded ones at their neutral PWM), us.
    wrench_desired, wrench_achieved, wrench_error : (6,) arrays
        Desired, produced (``B @ thrust``) and their difference, N and N m about the combined CoM.
    saturated : bool
        Whether the bounds (or rate limits) kept the allocator from the desired wrench.
    scale : float
        Baseline only: factor applied to the pseudo-inverse thrusts (1 when nothing saturates).
    method : str
        ``"pinv"`` or ``"qp"`` (``"qp-lsq"`` when the exact wrench was infeasible).
    """

    thrust: np.ndarray
    thrust_wanted: np.ndarray
    pwm_us: Mapping[str, np.ndarray]
    wrench_desired: np.ndarray
    wrench_achieved: np.ndarray
    wrench_error: np.ndarray
    saturated: bool
    scale: float
    method: str


def _weights(layout: AssemblyLayout, weights: np.ndarray | None) -> np.ndarray:
    w = np.ones(layout.size) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (layout.size,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ParameterError(f"'weights' must be {layout.size} positive finite numbers", key="weights")
    return w


def weighted_pinv(B: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``W^{-1/2} (B W^{-1/2})^+`` (m x 6): minimum ``sum w_j t_j^2`` thrusts of the least-squares wrench."""
    s = 1.0 / np.sqrt(w)
    out: np.ndarray = s[:, None] * np.linalg.pinv(B * s[None, :], rcond=RANK_RTOL)
    return out


def _round_dead_zone(tau: np.ndarray, layout: AssemblyLayout) -> np.ndarray:
    """Thrusts inside a dead-zone gap go to the nearer of 0 and the edge thrust (the smaller error), N."""
    lo, hi = layout.edge_lo, layout.edge_hi
    up = np.where(tau >= 0.5 * hi, hi, 0.0)
    down = np.where(tau <= 0.5 * lo, lo, 0.0)
    out: np.ndarray = np.where((tau > 0.0) & (tau < hi), up, np.where((tau < 0.0) & (tau > lo), down, tau))
    return out


def _finish(
    layout: AssemblyLayout, wanted: np.ndarray, wrench: np.ndarray, saturated: bool, scale: float, method: str
) -> AssemblyAllocation:
    tau = _round_dead_zone(np.clip(wanted, layout.lo, layout.hi), layout)
    pwm = {name: values.copy() for name, values in layout.neutral_pwm.items()}
    produced = np.zeros(layout.size)
    values = np.zeros(layout.size)
    p_lo, p_hi = pwm_limits([th.params for th in layout.thrusters])
    for model, idx, volt in layout.groups():
        values[idx] = np.clip(pwm_from_thrust(tau[idx], model, layout.rho, volt), p_lo[idx], p_hi[idx])
        produced[idx] = thrust(NUMPY, values[idx], np.zeros(idx.size), model, layout.rho, volt)
    for j, th in enumerate(layout.thrusters):
        pwm[th.module][th.index] = values[j]
    achieved = layout.B @ produced if layout.size else np.zeros(6)
    return AssemblyAllocation(
        thrust=produced,
        thrust_wanted=np.asarray(wanted, dtype=float),
        pwm_us=pwm,
        wrench_desired=wrench,
        wrench_achieved=achieved,
        wrench_error=wrench - achieved,
        saturated=saturated,
        scale=scale,
        method=method,
    )


def allocate_pinv(
    layout: AssemblyLayout, wrench: np.ndarray, *, weights: np.ndarray | None = None
) -> AssemblyAllocation:
    """Baseline allocation: weighted pseudo-inverse, direction-preserving saturation (spec 03 baseline).

    ``t* = B_W^+ wrench``; if some ``t*_j`` lies outside ``[lo_j, hi_j]`` the whole vector is scaled by the
    largest ``s in (0, 1]`` that brings every thrust inside, so the achieved wrench is ``s`` times the
    attainable part of the desired one (same direction). Unattainable components (outside the range of B)
    are the least-squares residual.

    Parameters
    ----------
    layout : AssemblyLayout
    wrench : (6,) array
        Desired wrench about the combined CoM in {a}, N and N m.
    weights : (m,) array, optional
        Effort weights (a larger weight spares that thruster).
    """
    wrench = np.asarray(wrench, dtype=float).reshape(6)
    if layout.size == 0:
        return _finish(layout, np.zeros(0), wrench, bool(np.any(wrench != 0.0)), 0.0, "pinv")
    t_star = weighted_pinv(layout.B, _weights(layout, weights)) @ wrench
    scale = 1.0
    for j, tj in enumerate(t_star):
        if tj > layout.hi[j]:
            scale = min(scale, layout.hi[j] / tj)
        elif tj < layout.lo[j]:
            scale = min(scale, layout.lo[j] / tj)
    return _finish(layout, scale * t_star, wrench, scale < 1.0, scale, "pinv")


class QpAllocator:
    """Constrained allocation by quadratic programming (OSQP through qpsolvers), with rate limits and memory.

    Each call solves, over the active thrusts ``t``,

    1. ``min 1/2 t^T W t + 1/2 w_r |t - t_prev|^2`` s.t. ``B t = wrench_attainable``, ``lo' <= t <= hi'``;
    2. if that is infeasible: ``min 1/2 (B t - wrench)^T Q (B t - wrench) + 1/2 eps t^T W t`` under the same
       bounds (the best attainable wrench, then least effort),

    where ``lo' = max(lo, t_prev - rate dt)``, ``hi' = min(hi, t_prev + rate dt)`` (rate limits, when given),
    ``wrench_attainable = B B^+ wrench`` (the part inside the range of B) and Q weights forces and moments
    (moments scaled by the layout's length, as in :func:`actuation_report`).

    Parameters
    ----------
    layout : AssemblyLayout
    weights : (m,) array, optional
        Preference weights ``W = diag(w)`` (a larger weight spares that thruster).
    rate_limit : float, optional
        Largest thrust change per second, N/s (None: no rate limit).
    period : float
        Time between calls, s (for the rate limit).
    rate_weight : float
        ``w_r``, penalty on thrust changes (1/N^2 relative to W); 0 by default.
    """

    def __init__(
        self,
        layout: AssemblyLayout,
        *,
        weights: np.ndarray | None = None,
        rate_limit: float | None = None,
        period: float = 0.05,
        rate_weight: float = 0.0,
    ) -> None:
        self.layout = layout
        self.w = _weights(layout, weights)
        self.rate_limit = rate_limit
        self.period = period
        self.rate_weight = rate_weight
        self.previous: np.ndarray | None = None
        report_len = 1.0
        if layout.size:
            report_len = max(
                float(np.max(np.linalg.norm([t.params.position for t in layout.thrusters], axis=1))), 1e-3
            )
        S = _scale(report_len)
        self.Q = np.diag(S**2)
        self._proj = layout.B @ np.linalg.pinv(layout.B, rcond=RANK_RTOL) if layout.size else np.zeros((6, 6))

    def use_layout(self, layout: AssemblyLayout) -> None:
        """Allocate on ``layout`` (the same thrusters and ``B`` at other voltages); remembered thrusts kept.

        Parameters
        ----------
        layout : AssemblyLayout
            E.g. :func:`layout_at_voltages` of the current one.

        Raises
        ------
        ValueError
            When ``layout`` has other thrusters or another configuration matrix.
        """
        same = [(t.module, t.index) for t in layout.thrusters] == [
            (t.module, t.index) for t in self.layout.thrusters
        ]
        if not same or not np.array_equal(layout.B, self.layout.B):
            raise ValueError("use_layout takes the same thrusters and configuration matrix")
        self.layout = layout

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Thrust bounds of the next call (limits intersected with the rate window), N."""
        lo, hi = self.layout.lo.copy(), self.layout.hi.copy()
        if self.rate_limit is not None and self.previous is not None:
            step = self.rate_limit * self.period
            lo = np.maximum(lo, self.previous - step)
            hi = np.minimum(hi, self.previous + step)
        return lo, hi

    def allocate(self, wrench: np.ndarray) -> AssemblyAllocation:
        """Allocate a desired wrench (6,) about the combined CoM in {a} (N, N m); remembers the thrusts."""
        from qpsolvers import solve_qp
        from scipy.sparse import csc_matrix

        wrench = np.asarray(wrench, dtype=float).reshape(6)
        L = self.layout
        if L.size == 0:
            return _finish(L, np.zeros(0), wrench, bool(np.any(wrench != 0.0)), 0.0, "qp")
        lo, hi = self.bounds()
        prev = self.previous if self.previous is not None else np.zeros(L.size)
        P = np.diag(self.w + self.rate_weight)
        q = -self.rate_weight * prev
        opts: dict[str, Any] = {
            "eps_abs": QP_EPS,
            "eps_rel": QP_EPS,
            "polishing": True,
            "max_iter": 20000,
            "verbose": False,
            "raise_error": False,
        }
        target = self._proj @ wrench
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="OSQP exited with status")  # infeasible: handled below
            t = solve_qp(csc_matrix(P), q, A=csc_matrix(L.B), b=target, lb=lo, ub=hi, solver="osqp", **opts)
        method = "qp"
        if (
            t is None
            or not np.all(np.isfinite(t))
            or np.max(np.abs(L.B @ t - target)) > 1e-5 * (1.0 + np.max(np.abs(target)))
        ):
            eps = 1e-6
            P2 = L.B.T @ self.Q @ L.B + eps * P
            q2 = -L.B.T @ self.Q @ wrench + eps * q
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="OSQP exited with status")
                t = solve_qp(csc_matrix(0.5 * (P2 + P2.T)), q2, lb=lo, ub=hi, solver="osqp", **opts)
            method = "qp-lsq"
            if t is None or not np.all(np.isfinite(t)):
                t = np.clip(weighted_pinv(L.B, self.w) @ wrench, lo, hi)
        t = np.clip(np.asarray(t, dtype=float), lo, hi)
        self.previous = t.copy()
        return _finish(L, t, wrench, method != "qp", 1.0, method)
