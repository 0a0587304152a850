"""Welded planar vehicles: a formed part that moves as one rigid body (issue 18, "capture per pair → weld").

When a target pair is captured, the latch closes: the smaller of the two parts is moved rigidly onto the
mated pose (ports coincident, facings opposite; at most the capture tolerances away) and the two are welded,
so the formed part has the target's exact geometry and a cycle of pairs (a 2x2 block) can close. A welded *group* has a reference vehicle g; every
member i sits at ``a_i`` (m, g's body frame) with heading ``ψ_g + β_i``, so its body velocity is
``ν_i = T_i ν_g`` with the constant

``T_i = [[R(β_i)ᵀ, R(β_i)ᵀ [-a_y, a_x]ᵀ], [0, 0, 1]]``.

Each member obeys the planar model of spec 05, ``M_i ν̇_i + D_i ν_i = u_i + λ_i`` (λ_i the weld's forces
on it), and an ideal weld does no work, ``Σ T_iᵀ λ_i = 0``. Multiplying by ``T_iᵀ`` and summing:

``M_g ν̇_g + D_g ν_g = Σ T_iᵀ u_i``,  ``M_g = Σ T_iᵀ M_i T_i``,  ``D_g = Σ T_iᵀ D_i T_i``

— a rigid planar body with composite mass and inertia (the parallel-axis terms appear in ``M_g``), whose
input is every member's thrust. At the weld the group takes the twist that keeps the members' momentum
``Σ T_iᵀ M_i ν_i`` (a perfectly inelastic capture). The controllers keep running per vehicle: the pair's
consensus is met by the weld, and the rest keep docking to the formed part (decision recorded in
docs/decisions/015-target-morphology.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from murkit.control.discretisation import RK4, ButcherTableau, discrete_step


def _rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def twist_map(offset: np.ndarray, beta: float) -> np.ndarray:
    """``T_i`` (3, 3): a member's body velocity from the group's, for a member at ``offset`` (2,), m, ``β`` rad."""
    Rt = _rot(beta).T
    T = np.zeros((3, 3))
    T[0:2, 0:2] = Rt
    T[0:2, 2] = Rt @ np.array([-offset[1], offset[0]])
    T[2, 2] = 1.0
    return T


@dataclass(frozen=True, kw_only=True, slots=True)
class Member:
    """A vehicle of a welded group.

    Parameters
    ----------
    name : str
    offset : (2,) position in the reference vehicle's body frame, m.
    beta : float
        Heading relative to the reference vehicle, rad.
    M_diag, D_diag : (3,) the vehicle's planar mass and damping diagonals.
    """

    name: str
    offset: np.ndarray
    beta: float
    M_diag: np.ndarray
    D_diag: np.ndarray

    @property
    def T(self) -> np.ndarray:
        """The twist map ``T_i`` (3, 3)."""
        return twist_map(self.offset, self.beta)


class WeldedGroup:
    """Rigid group of planar vehicles: composite mass, damping and input map (module docstring).

    Parameters
    ----------
    members : sequence of Member
        The first one is the reference (offset 0, β = 0).
    """

    def __init__(self, members: tuple[Member, ...]) -> None:
        self.members = members
        self.names = tuple(m.name for m in members)
        Ts = [m.T for m in members]
        self.M = sum(T.T @ np.diag(m.M_diag) @ T for T, m in zip(Ts, members, strict=True))
        self.D = sum(T.T @ np.diag(m.D_diag) @ T for T, m in zip(Ts, members, strict=True))
        self.B = np.hstack([T.T for T in Ts])  # (3, 3n): Σ T_iᵀ u_i
        self._Minv = np.linalg.inv(self.M)
        self._momentum = np.hstack([T.T @ np.diag(m.M_diag) for T, m in zip(Ts, members, strict=True)])

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``ẋ_g`` (6,) of the reference state ``[N, E, ψ, u, v, r]`` under the members' inputs ``u`` (3n,)."""
        c, s = np.cos(x[2]), np.sin(x[2])
        nu = x[3:6]
        eta_dot = np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])
        return np.concatenate([eta_dot, self._Minv @ (self.B @ u - self.D @ nu)])

    def member_states(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Planar state (6,) of every member from the reference state ``x`` (6,)."""
        R = _rot(float(x[2]))
        return {
            m.name: np.concatenate([x[0:2] + R @ m.offset, [x[2] + m.beta], m.T @ x[3:6]])
            for m in self.members
        }

    def capture_twist(self, states: Mapping[str, np.ndarray]) -> np.ndarray:
        """Group twist (3,) keeping the members' momentum ``Σ T_iᵀ M_i ν_i`` at the weld."""
        nus = np.concatenate([np.asarray(states[n])[3:6] for n in self.names])
        return np.asarray(self._Minv @ (self._momentum @ nus))

    def step(
        self,
        x: np.ndarray,
        u: Mapping[str, np.ndarray],
        dt: float,
        substeps: int,
        tableau: ButcherTableau = RK4,
    ) -> np.ndarray:
        """Integrate the reference state over ``dt`` with every member's input (3,) held."""
        F = discrete_step(self.rhs, dt, tableau, substeps)
        return np.asarray(
            F(np.asarray(x, dtype=float), np.concatenate([np.asarray(u[n], dtype=float) for n in self.names]))
        )


def weld_group(
    names: tuple[str, ...],
    states: Mapping[str, np.ndarray],
    models: Mapping[str, tuple[np.ndarray, np.ndarray]],
) -> tuple[WeldedGroup, np.ndarray]:
    """Weld vehicles at their present poses; returns the group and its reference state (6,).

    Parameters
    ----------
    names : tuple of str
        The vehicles, the first the reference.
    states : mapping name -> (6,) planar state.
    models : mapping name -> (M_diag (3,), D_diag (3,)).
    """
    ref = np.asarray(states[names[0]], dtype=float)
    Rt = _rot(float(ref[2])).T
    members = tuple(
        Member(
            name=n,
            offset=Rt @ (np.asarray(states[n])[0:2] - ref[0:2]),
            beta=float(states[n][2] - ref[2]),
            M_diag=np.asarray(models[n][0], dtype=float),
            D_diag=np.asarray(models[n][1], dtype=float),
        )
        for n in names
    )
    group = WeldedGroup(members)
    return group, np.concatenate([ref[0:3], group.capture_twist(states)])
