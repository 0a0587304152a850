"""Hulls that breach the water surface or reach the sea floor during a run (issue 18, item 4).

After every chunk of steps the hull boxes of all modules (:attr:`murkit.multibody.morphology.Module.size`,
centred at their centres of buoyancy as in :mod:`murkit.dynamics.immersion`) are checked at every step:

- **breach**: some part of a hull is above the surface (``z < surface_z``). With no surface set murkit counts
  every hull as immersed (today's model); a hull that has risen wholly above ``z = 0`` (its deepest point
  above it: out of any water whose surface is the NED origin) is then reported as a breach with a ``note``,
  and the console warns (modules placed at ``z = 0``, as most scenarios are, are not); these go to
  :attr:`murkit.sim.simulation.Simulation.water_warnings` and ``summary.json``'s ``water_warnings``, not to
  the run's events;
- **ground**: the deepest point of a hull reaches the floor (``z >= floor_z``). murkit models no floor contact,
  so the run stops there with a fault of kind ``"grounded"`` (the steps up to and including the first grounded
  one are kept) rather than let the hull pass through the floor.

Each is logged once per episode (when a hull starts to breach; again only after its top went
:data:`REARM_DEPTH_M` below the surface), as an event of ``summary.json``: ``{"t", "type": "breach" | "ground", "module", "z": depth of the hull's extreme
point, m, ...}``.

Most chunks change nothing: every hull is far from the floor and either wholly clear of the surface with no
episode open, or (a module floating out of unmodelled water) still breaching with no top deep enough to rearm.
:meth:`WaterWatch.scan` first tells these from the depths of the modules' CoMs alone (two reductions over
the chunk, bounds that hold for any attitude: :meth:`WaterWatch._quiet`), and measures the hull boxes only
where that cannot decide (decision 025).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.sim.numerical_faults import Fault

UNMODELLED_SURFACE_Z = 0.0
"""Depth (m) above which a hull counts as breaching when no surface is set (NED origin at the surface)."""

REARM_DEPTH_M = 0.05
"""A new breach episode of a hull starts only after its top went this far (m) below the surface: a module
floating with a small freeboard bobs its top through the water for minutes (the issue's 1 N buoyant BlueROV
floats 2 mm proud), which is one episode, not one event per bob."""


def hull_depth_range(X: np.ndarray, r_b: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shallowest and deepest depth of each hull box at many states.

    Parameters
    ----------
    X : (k, n, 13) array
        States ``[p_n, q, v_b, w_b]`` of n modules at k instants.
    r_b : (n, 3) array
        Centre of buoyancy (the box centre) of each module in {b}, m.
    half : (n, 3) array
        Half extents of each hull box along the body axes, m.

    Returns
    -------
    top, bottom : (k, n) arrays
        Smallest and largest z (NED, m) of the box corners.
    """
    w, x, y, z = X[..., 3], X[..., 4], X[..., 5], X[..., 6]
    # third row of R_nb (scalar-first unit quaternion): the down axis in {b}, one component at a time (no
    # einsum: a chunk is a few hundred states of a few modules, where NumPy's per-call cost dominates)
    n0 = 2.0 * (x * z - w * y)
    n1 = 2.0 * (y * z + w * x)
    n2 = 1.0 - 2.0 * (x * x + y * y)
    centre = X[..., 2] + n0 * r_b[:, 0] + n1 * r_b[:, 1] + n2 * r_b[:, 2]
    extent = np.abs(n0) * half[:, 0] + np.abs(n1) * half[:, 1] + np.abs(n2) * half[:, 2]
    return centre - extent, centre + extent


SCREEN_MARGIN_M = 1e-6
"""Clearance (m) the CoM-depth bounds of :meth:`WaterWatch._quiet` must leave before they decide: far above the
round-off of the hull box depths (~1e-15 m) and of unit quaternions' norms (the bounds take ``|R e| = 1``)."""


class WaterWatch:
    """Watches a run's hulls against the surface and the floor (module docstring); lives with the run.

    Parameters
    ----------
    morphology : Morphology
        Modules (names, hull sizes, centres of buoyancy), in state order.
    env : Environment
        ``surface_z`` and ``floor_z`` (m, or None).
    unit_quaternions : bool
        Whether the run keeps its quaternions unit (``SimOptions.renormalise``): only then do the CoM-depth
        bounds of :meth:`_quiet` hold to round-off, and are used.
    """

    def __init__(self, morphology: Morphology, env: Environment, unit_quaternions: bool = True) -> None:
        self.names = morphology.names
        self.r_b = np.array([m.params.r_b for m in morphology.modules], dtype=float).reshape(-1, 3)
        self.half = 0.5 * np.array([m.size for m in morphology.modules], dtype=float).reshape(-1, 3)
        self.modelled = env.surface_z is not None
        self.surface_z = env.surface_z if env.surface_z is not None else UNMODELLED_SURFACE_Z
        self.floor_z = env.floor_z
        self.breaching = np.zeros(len(self.names), dtype=bool)
        # every hull point lies within |r_b| + |half| of its CoM; the deepest point of a box is at least its
        # smallest half extent below its centre, the shallowest at least that far above it
        r_b, half_norm = np.linalg.norm(self.r_b, axis=1), np.linalg.norm(self.half, axis=1)
        n = len(self.names)
        self._reach = float((r_b + half_norm).max()) if n else 0.0
        self._off = float((r_b - self.half.min(axis=1)).max()) if n else 0.0
        self._screened = unit_quaternions and n > 0

    def scan(
        self,
        out: np.ndarray,
        s0: int,
        dt: float,
        events: list[dict[str, Any]],
        warnings: list[dict[str, Any]],
    ) -> tuple[Fault | None, int]:
        """Check the states of a chunk, appending its breach and ground events; returns a grounding and the steps kept.

        Parameters
        ----------
        out : (k, 13 n) array
            The states after steps ``s0 + 1 ... s0 + k``.
        s0 : int
            Steps done before the chunk.
        dt : float
            Step, s.
        events : list of dict
            The run's events: breaches of the surface and groundings are appended, in time order.
        warnings : list of dict
            Hulls wholly above ``z = 0`` without a surface set are appended here (module docstring).

        Returns
        -------
        fault : Fault or None
            The first grounding, which ends the run.
        keep : int
            Steps of the chunk to keep (``k`` without a grounding).
        """
        k = out.shape[0]
        if k == 0:
            return None, 0
        if self._screened and self._quiet(out):
            return None, k
        top, bottom = hull_depth_range(out.reshape(k, len(self.names), 13), self.r_b, self.half)
        keep = k
        fault = None
        if self.floor_z is not None:
            hit = np.argwhere(bottom >= self.floor_z)
            if hit.size:
                j, i = (int(v) for v in hit[np.argmin(hit[:, 0])])
                keep = j + 1
                fault = self._ground_fault(i, s0 + j + 1, dt, float(bottom[j, i]))
        breaches = self._breaches(top[:keep], top[:keep] if self.modelled else bottom[:keep], s0, dt)
        (events if self.modelled else warnings).extend(breaches)
        if fault is not None:
            events.append(
                {
                    "t": fault.t,
                    "type": "ground",
                    "module": fault.module,
                    "z": fault.value,
                    "floor_z": self.floor_z,
                }
            )
        return fault, keep

    def _quiet(self, out: np.ndarray) -> bool:
        """True where the chunk's CoM depths show that :meth:`scan` finds nothing and changes no latch.

        With ``z`` the CoM depth of a module, ``d = |r_b| - min(half)`` and ``a = |r_b| + |half|`` (the most
        over the modules): ``z - a <= top <= z + d`` and ``z - d <= bottom <= z + a``. The chunk is quiet when
        no hull reaches the floor (``z + a < floor_z``) and either no episode is open and no probe (``top``
        with a surface, ``bottom`` without) can be above the surface, or every module's episode is open and no
        top can be :data:`REARM_DEPTH_M` below it. Each bound must clear by :data:`SCREEN_MARGIN_M`; a
        non-finite depth is never quiet.

        Parameters
        ----------
        out : (k, 13 n) array
            The chunk's states (:meth:`scan`).
        """
        z = out[:, 2::13]
        if self.floor_z is not None and not float(z.max()) + self._reach < self.floor_z - SCREEN_MARGIN_M:
            return False
        if not self.breaching.any():
            below = self._reach if self.modelled else self._off
            return float(z.min()) - below >= self.surface_z + SCREEN_MARGIN_M
        if self.breaching.all():
            return float(z.max()) + self._off <= self.surface_z + REARM_DEPTH_M - SCREEN_MARGIN_M
        return False

    def _breaches(self, top: np.ndarray, probe: np.ndarray, s0: int, dt: float) -> list[dict[str, Any]]:
        """Breach events of the chunk's steps (one per episode and module) when ``probe`` (k, n) is above.

        Each module's breaching flag is a latch, set by a step with ``probe`` above the surface and reset by
        one with its top :data:`REARM_DEPTH_M` below it (``b_j = (b_{j-1} | above_j) & ~rearmed_j``); it is
        evaluated for the whole chunk at once: after step j it holds the value of the last step at or before j
        that set or reset it (the flag before the chunk if none did). An episode starts where the flag was
        clear and the hull is above.
        """
        above = probe < self.surface_z
        if not (above.any() or self.breaching.any()):
            return []  # nothing above and nothing breaching: no episode starts and every flag stays clear
        rearmed = top > self.surface_z + REARM_DEPTH_M
        k, n = above.shape
        marked = above | rearmed
        last = np.maximum.accumulate(np.where(marked, np.arange(k)[:, None], -1), axis=0)
        value = (above & ~rearmed)[np.maximum(last, 0), np.arange(n)]
        flag = np.where(last >= 0, value, self.breaching[None, :])  # (k, n): the flag after each step
        before = np.vstack([self.breaching[None, :], flag[:-1]])
        self.breaching = flag[-1].copy()
        events: list[dict[str, Any]] = []
        for j, i in np.argwhere(above & ~before).tolist():  # in step order, then module order
            ev: dict[str, Any] = {
                "t": (s0 + j + 1) * dt,
                "type": "breach",
                "module": self.names[i],
                "z": float(probe[j, i]),
                "surface_z": self.surface_z,
            }
            if not self.modelled:
                ev["note"] = "no water surface set: the hull still counts as immersed (buoyancy unchanged)"
            events.append(ev)
        return events

    def _ground_fault(self, i: int, step: int, dt: float, z: float) -> Fault:
        name = self.names[i]
        t = step * dt
        message = (
            f"module '{name}' reached the sea floor at t = {t:.6g} s: the deepest point of its hull is at "
            f"z = {z:.4g} m, floor_z = {self.floor_z:g} m. murkit models no contact with the floor, so the run "
            "stops here (the rows up to this step are kept)"
        )
        return Fault(
            kind="grounded",
            t=t,
            step=step,
            t_good=t,
            module=name,
            terms=("z",),
            message=message,
            value=z,
            bound=self.floor_z,
        )
