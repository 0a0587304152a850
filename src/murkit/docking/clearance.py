"""Hull clearance between docking vehicles, decomposed like the cones (issue 18, items 1 and 5).

Every vehicle with a ``hull_radius`` r has a circular hull about its origin. Two linked vehicles i, j that are
not a target pair must keep ``|p_j - p_i| ≥ r_i + r_j + c`` (``c`` the scenario's ``clearance``, m) at every
stage k = 1 … N. The distance is convex and the constraint its complement, so, as the cones fix the owner's
heading, the constraint is taken about the latest predicted positions: with ``n̄_k`` the unit vector from p̄_i
to p̄_j of the two latest plans,

``g_k = d_min - n̄_kᵀ (p_j,k - p_i,k) ≤ 0``,  ``d_min = r_i + r_j + c``

is linear in the positions and implies the true constraint (``n̄ᵀ e ≤ |e|``): a separating line between the
hulls. It enters the local problems through the multiplier terms ``c_p`` (``+λ n̄`` for i, ``-λ n̄`` for j)
and its multipliers take the projected sub-gradient step ``λ ← max(0, λ + κ g(p*))`` after every round, as the
coupled cones' do (spec 05). Both ends hold the same plans, so their copies of λ stay identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from murkit.docking.setup import DockingScenario


@dataclass(kw_only=True, slots=True)
class CoupledClearance:
    """The clearance of two linked vehicles: multipliers and the separating directions.

    Parameters
    ----------
    a, b : str
        The two vehicles (a the link's tail).
    d_min : float
        Least distance between their origins, ``r_a + r_b + clearance``, m.
    lam : (N,) multipliers at stages k = 1 … N (>= 0).
    normal : (N, 2) unit vectors from a to b of the latest plans (N, E).
    lam_hat : (N,), optional
        Solve point of the round (Nesterov's extrapolated point); None means ``lam``.
    """

    a: str
    b: str
    d_min: float
    lam: np.ndarray
    normal: np.ndarray
    lam_hat: np.ndarray | None = None
    since_restart: float = 0.0

    @property
    def key(self) -> str:
        """``a~b`` name."""
        return f"{self.a}~{self.b}"

    @property
    def lam_point(self) -> np.ndarray:
        """Multipliers the local problems use this round."""
        return self.lam if self.lam_hat is None else self.lam_hat

    def position_terms(self, vehicle: str) -> np.ndarray:
        """Linear terms ``c_p`` (N, 2) this clearance adds to ``vehicle``'s local problem (stages 1 … N)."""
        sign = 1.0 if vehicle == self.a else -1.0
        return np.asarray(sign * self.lam_point[:, None] * self.normal)

    def set_normal(self, X_a: np.ndarray, X_b: np.ndarray) -> None:
        """Take the separating directions from two plans (N+1, 6); keep the old one where they coincide."""
        e = X_b[1:, 0:2] - X_a[1:, 0:2]
        d = np.hypot(e[:, 0], e[:, 1])
        ok = d > 1e-9
        self.normal[ok] = e[ok] / d[ok, None]

    def residual(self, X_a: np.ndarray, X_b: np.ndarray) -> np.ndarray:
        """``g_k`` (N,) of two plans (N+1, 6), m: positive where the linearised clearance is violated."""
        return np.asarray(self.d_min - np.einsum("kj,kj->k", self.normal, X_b[1:, 0:2] - X_a[1:, 0:2]))


def clearance_couples(scenario: DockingScenario) -> list[tuple[str, str, float]]:
    """Linked vehicles with hulls that are not a target pair, with their least distance ``d_min`` (m)."""
    out = []
    for a, b in scenario.links:
        ra, rb = scenario.vehicle(a).hull_radius, scenario.vehicle(b).hull_radius
        if ra is None or rb is None or scenario.pair_of(a, b) is not None:
            continue
        out.append((a, b, ra + rb + scenario.clearance))
    return out


def make_clearances(scenario: DockingScenario, name: str) -> list[CoupledClearance]:
    """The clearances vehicle ``name`` takes part in, their directions from the initial positions."""
    N = scenario.controller.horizon
    out = []
    for a, b, d_min in clearance_couples(scenario):
        if name not in (a, b):
            continue
        e = scenario.vehicle(b).x0[0:2] - scenario.vehicle(a).x0[0:2]
        n = e / max(float(np.hypot(*e)), 1e-9)
        out.append(CoupledClearance(a=a, b=b, d_min=d_min, lam=np.zeros(N), normal=np.tile(n, (N, 1))))
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class ClearanceViolation:
    """Two vehicles whose hulls are closer than the clearance at the initial poses (issue 18, item 5).

    Parameters
    ----------
    a, b : str
    distance : float
        Distance between their origins, m.
    d_min : float
        Least allowed distance (both hull radii plus the clearance; radii only for a target pair), m.
    """

    a: str
    b: str
    distance: float
    d_min: float


def initial_clearance_violations(scenario: DockingScenario) -> list[ClearanceViolation]:
    """Vehicles with hulls closer than allowed at the initial poses, every two vehicles in file order.

    Two vehicles that are not a target pair need ``r_a + r_b + clearance``; a target pair, which docks hull to
    hull, needs its hulls not to overlap (``r_a + r_b``). The controller could not separate them in one sample.
    """
    out = []
    vs = [v for v in scenario.vehicles if v.hull_radius is not None]
    for i, va in enumerate(vs):
        for vb in vs[i + 1 :]:
            assert va.hull_radius is not None and vb.hull_radius is not None
            gap = 0.0 if scenario.pair_of(va.name, vb.name) is not None else scenario.clearance
            d_min = va.hull_radius + vb.hull_radius + gap
            d = float(np.hypot(*(va.x0[0:2] - vb.x0[0:2])))
            if d < d_min:
                out.append(ClearanceViolation(a=va.name, b=vb.name, distance=d, d_min=d_min))
    return out


def hull_gaps(scenario: DockingScenario, states: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Gap between the hulls of every two vehicles with hulls, m (negative: overlap), ``"a~b"`` keys.

    Parameters
    ----------
    states : dict vehicle -> (n, 6) planar states.
    """
    vs = [v for v in scenario.vehicles if v.hull_radius is not None]
    out = {}
    for i, va in enumerate(vs):
        for vb in vs[i + 1 :]:
            assert va.hull_radius is not None and vb.hull_radius is not None
            e = states[va.name][:, 0:2] - states[vb.name][:, 0:2]
            out[f"{va.name}~{vb.name}"] = np.hypot(e[:, 0], e[:, 1]) - va.hull_radius - vb.hull_radius
    return out
