"""Plants a docking run drives: the planar model by default, any other model through :class:`Plant`.

A plant holds the true state of every vehicle, reports the planar states the controllers measure and
integrates the applied inputs over one sample. The 6-DOF plant (BlueROVs with thruster allocation and their
own depth/attitude hold, issue 5 item 8) is :class:`murkit.docking.plant_bluerov.BlueRovPlant`;
:func:`make_plant` builds the one a scenario's ``simulation.plant`` names.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from murkit.backend import NUMPY
from murkit.control.discretisation import RK4, ButcherTableau, discrete_step
from murkit.docking.setup import DockingScenario, VehicleSpec
from murkit.docking.weld import WeldedGroup, weld_group
from murkit.dynamics.planar import planar_rhs
from murkit.kinematics.rotations import quat_from_euler
from murkit.results import MODULE_FIELDS


class Plant(Protocol):
    """The simulated vehicles a docking run drives."""

    def measure(self) -> dict[str, np.ndarray]:
        """Planar state ``[N, E, ψ, u, v, r]`` (6,) of every vehicle (m, rad, m/s, rad/s; NED, body)."""
        ...

    def apply(self, u: Mapping[str, np.ndarray], dt: float) -> None:
        """Hold the inputs ``u`` (3,) per vehicle (N, N, N m, body frame) for ``dt`` seconds and advance."""
        ...

    def module_states(self) -> dict[str, np.ndarray]:
        """Full state of every vehicle as the 16 trajectory fields of ``murkit.results.MODULE_FIELDS``."""
        ...


@runtime_checkable
class WeldingPlant(Protocol):
    """A plant that can weld two vehicles when their target pair is captured (issue 18)."""

    def weld(self, a: str, b: str, snap: Mapping[str, np.ndarray] | None = None) -> None:
        """Join the parts of vehicles ``a`` and ``b`` rigidly (``snap``: their mated poses, the latch closing)."""
        ...


def planar_module_fields(x: np.ndarray) -> np.ndarray:
    """Trajectory fields (16,) of a planar state ``x`` (6,): z, roll, pitch, w, p, q zero; q from ψ."""
    q = quat_from_euler(0.0, 0.0, float(x[2]))
    values = {
        "x": x[0], "y": x[1], "z": 0.0, "qw": q[0], "qx": q[1], "qy": q[2], "qz": q[3],
        "roll": 0.0, "pitch": 0.0, "yaw": x[2], "u": x[3], "v": x[4], "w": 0.0, "p": 0.0, "q": 0.0, "r": x[5],
    }  # fmt: skip
    return np.array([values[f] for f in MODULE_FIELDS], dtype=float)


class PlanarPlant:
    """Planar 3-DOF vehicles of :func:`murkit.dynamics.planar.planar_rhs`, integrated with RK4 sub-steps.

    Parameters
    ----------
    vehicles : sequence of VehicleSpec
        Models and initial states.
    substeps : int
        Runge–Kutta steps per applied sample (>= 1).
    tableau : ButcherTableau
        Integration method (RK4 by default).
    """

    def __init__(
        self, vehicles: tuple[VehicleSpec, ...], *, substeps: int = 1, tableau: ButcherTableau = RK4
    ) -> None:
        self._specs = {v.name: v for v in vehicles}
        self._x = {v.name: np.array(v.x0, dtype=float) for v in vehicles}
        self.substeps = substeps
        self.tableau = tableau
        self._groups: list[tuple[WeldedGroup, np.ndarray]] = []

    def measure(self) -> dict[str, np.ndarray]:
        """Planar states (copies)."""
        return {n: x.copy() for n, x in self._x.items()}

    def group_of(self, name: str) -> tuple[str, ...]:
        """The vehicles welded to ``name`` (itself included), reference first; ``(name,)`` when free."""
        for group, _ in self._groups:
            if name in group.names:
                return group.names
        return (name,)

    def weld(self, a: str, b: str, snap: Mapping[str, np.ndarray] | None = None) -> None:
        """Weld the parts of ``a`` and ``b`` rigidly (:mod:`murkit.docking.weld`).

        Parameters
        ----------
        a, b : str
        snap : mapping vehicle -> (3,), optional
            The latch closing: the mated pose ``[N, E, ψ]`` of ``a`` and of ``b`` (the other held; from
            :func:`murkit.docking.target.mated_poses`). The smaller part (b's on a tie) is moved rigidly onto
            it, its body velocities kept, before the weld. None: welded at the present relative pose.
        """
        ga, gb = self.group_of(a), self.group_of(b)
        if ga == gb:
            return
        if snap is not None:
            moving, part = (a, ga) if len(ga) < len(gb) else (b, gb)
            self._move_part(moving, part, np.asarray(snap[moving], dtype=float))
        self._groups = [(g, x) for g, x in self._groups if a not in g.names and b not in g.names]
        models = {n: (s.M_diag, s.D_diag) for n, s in self._specs.items()}
        group, xg = weld_group(ga + gb, self._x, models)
        self._groups.append((group, xg))
        self._x.update(group.member_states(xg))

    def _move_part(self, name: str, part: tuple[str, ...], pose: np.ndarray) -> None:
        """Move the vehicles of ``part`` rigidly so that ``name`` is at ``pose`` ``[N, E, ψ]``."""
        x0 = self._x[name]
        dpsi = float(pose[2] - x0[2])
        c, s = np.cos(dpsi), np.sin(dpsi)
        R = np.array([[c, -s], [s, c]])
        for m in part:
            x = self._x[m].copy()
            x[0:2] = pose[0:2] + R @ (x[0:2] - x0[0:2])
            x[2] += dpsi
            self._x[m] = x

    def apply(self, u: Mapping[str, np.ndarray], dt: float) -> None:
        """Integrate every vehicle (free ones alone, welded ones as their group) over ``dt``, inputs held."""
        welded = {n for g, _ in self._groups for n in g.names}
        for i, (group, xg) in enumerate(self._groups):
            xg = group.step(xg, u, dt, self.substeps, self.tableau)
            self._groups[i] = (group, xg)
            self._x.update(group.member_states(xg))
        for name, spec in self._specs.items():
            if name in welded:
                continue

            def rhs(x: np.ndarray, uu: np.ndarray, s: VehicleSpec = spec) -> np.ndarray:
                return np.asarray(planar_rhs(NUMPY, x, uu, s.M_diag, s.D_diag))

            F = discrete_step(rhs, dt, self.tableau, self.substeps)
            self._x[name] = np.asarray(F(self._x[name], np.asarray(u[name], dtype=float)))

    def module_states(self) -> dict[str, np.ndarray]:
        """Return the 16 trajectory fields per vehicle."""
        return {n: planar_module_fields(x) for n, x in self._x.items()}


def make_plant(scenario: DockingScenario) -> Plant:
    """The plant a scenario names: ``"planar"`` (default) or ``"bluerov-6dof"``."""
    if scenario.plant == "bluerov-6dof":
        from murkit.docking.plant_bluerov import BlueRovPlant

        return BlueRovPlant(scenario.vehicles, scenario.bluerov)
    return PlanarPlant(scenario.vehicles, substeps=scenario.plant_substeps)
