"""Modules and rigid connections forming any graph (chains, trees, loops), with validation (spec 02).

A :class:`Connection` welds two modules at a common point ``s`` given in each body frame (``r_A``, ``r_B``) and
freezes their relative attitude ``q_rel = q_A* (x) q_B`` (so ``R(q_rel) = R_A^T R_B = C_AB``).

Note on the source's orientation constraint: with body-to-NED quaternions, ``q_A (x) q_B*`` represents
``R_A R_B^T``, which is *not* constant for two welded bodies that rotate together unless ``C_AB = I``; the
constant relative quaternion is ``q_A* (x) q_B``. murkit uses the latter (see docs/theory/multibody.md and the
test that differentiates both along a welded motion). Connections made while running take the current
relative pose (:func:`connection_from_poses`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_mult
from murkit.multibody.welds import pose_mismatch
from murkit.params.port import Port
from murkit.params.vehicle import ModuleParams
from murkit.propulsion.params import ThrusterParams

if TYPE_CHECKING:
    from murkit.params.preset import Preset

#: Largest pose mismatch accepted between initial poses and a connection (spec 00): metres and radians.
POSE_TOLERANCE_M = 1e-6
POSE_TOLERANCE_RAD = 1e-6

__all__ = [
    "POSE_TOLERANCE_M",
    "POSE_TOLERANCE_RAD",
    "Connection",
    "Module",
    "Morphology",
    "connection_from_poses",
    "pose_mismatch",
]


@dataclass(frozen=True, kw_only=True, slots=True)
class Module:
    """One body of a morphology: a vehicle (with thrusters) or a passive part (bracket, payload).

    Attributes
    ----------
    name : str
    params : ModuleParams
    thrusters : tuple of ThrusterParams
        Empty for passive bodies.
    ports : mapping of port name to :class:`Port`
    size : (3,) array
        Box length, width, height in m (for drawing only).
    """

    name: str
    params: ModuleParams
    thrusters: tuple[ThrusterParams, ...] = ()
    ports: Mapping[str, Port] = field(default_factory=dict)
    size: np.ndarray = field(default_factory=lambda: np.array([0.4, 0.3, 0.25]))

    @classmethod
    def from_preset(
        cls, preset: str | Path | Preset, name: str, *, overrides: Mapping[str, Any] | None = None
    ) -> Module:
        """A module from a shipped preset's name, a preset file, or a loaded preset.

        Parameters
        ----------
        preset : str, Path or Preset
            A shipped preset's name (``murkit presets``), a preset file, or a loaded preset.
        name : str
            The module's name in the morphology.
        overrides : mapping, optional
            Values replacing the preset's, as a scenario's ``overrides:`` (name or path only).

        Returns
        -------
        Module
            See :func:`murkit.multibody.assemble.module_from_preset` (errors).
        """
        from murkit.multibody.assemble import module_from_preset

        return module_from_preset(preset, name, overrides=overrides)


@dataclass(frozen=True, kw_only=True, slots=True)
class Connection:
    """Rigid weld between modules ``a`` and ``b``.

    Attributes
    ----------
    a, b : str
        Module names.
    r_a, r_b : (3,) arrays
        The common point in the body frames of a and b, m.
    q_rel : (4,) array
        Constant relative attitude ``q_a* (x) q_b`` of b with respect to a, scalar first: ``R(q_rel) = C_AB =
        R_A^T R_B`` maps vectors in b's body frame to a's body frame.
    """

    a: str
    b: str
    r_a: np.ndarray
    r_b: np.ndarray
    q_rel: np.ndarray

    @property
    def C_ab(self) -> np.ndarray:
        """Constant relative rotation ``C_AB = R_A^T R_B = R(q_rel)`` (3 x 3)."""
        return np.asarray(R_from_quat(NUMPY, self.q_rel))


def connection_from_poses(
    a: str, b: str, p_a: np.ndarray, q_a: np.ndarray, p_b: np.ndarray, q_b: np.ndarray, point_n: np.ndarray
) -> Connection:
    """A weld taking the current relative pose, with the common point ``point_n`` given in {n}.

    Parameters
    ----------
    a, b : module names
    p_a, q_a, p_b, q_b : positions in {n} (m) and attitude quaternions of the two modules
    point_n : (3,) the common point in {n}, m
    """
    R_a = np.asarray(R_from_quat(NUMPY, q_a))
    R_b = np.asarray(R_from_quat(NUMPY, q_b))
    return Connection(
        a=a,
        b=b,
        r_a=R_a.T @ (np.asarray(point_n) - p_a),
        r_b=R_b.T @ (np.asarray(point_n) - p_b),
        q_rel=np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, q_a), q_b)),
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class Morphology:
    """Modules and the rigid connections between them (any graph).

    Validation (raises :class:`ScenarioError`): no modules, duplicate module names, connections naming unknown
    modules, self-connections, duplicate connections between the same pair.

    Attributes
    ----------
    modules : tuple of Module
        The bodies, in state order (row i of the (n, 13) state is ``modules[i]``).
    connections : tuple of Connection
        The rigid welds between them (any graph: chains, trees, loops); empty for free bodies.
    """

    modules: tuple[Module, ...]
    connections: tuple[Connection, ...] = ()

    def __post_init__(self) -> None:
        names = [m.name for m in self.modules]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise ScenarioError(f"module name '{dup}' is used twice", key=f"modules.{dup}")
        if not names:
            raise ScenarioError("a morphology needs at least one module", key="modules")
        seen: set[frozenset[str]] = set()
        for i, c in enumerate(self.connections):
            for end in (c.a, c.b):
                if end not in names:
                    raise ScenarioError(
                        f"connection {i} names unknown module '{end}' (modules: {', '.join(names)})",
                        key=f"connections[{i}].between",
                    )
            if c.a == c.b:
                raise ScenarioError(
                    f"connection {i} connects module '{c.a}' to itself", key=f"connections[{i}]"
                )
            pair = frozenset((c.a, c.b))
            if pair in seen:
                raise ScenarioError(
                    f"connection {i} duplicates an earlier connection between '{c.a}' and '{c.b}'",
                    key=f"connections[{i}]",
                )
            seen.add(pair)

    @property
    def names(self) -> tuple[str, ...]:
        """Module names in state order."""
        return tuple(m.name for m in self.modules)

    def index(self, name: str) -> int:
        """State index of a module.

        Parameters
        ----------
        name : str
            Module name.

        Returns
        -------
        int
            Row of the module in the (n, 13) state.

        Raises
        ------
        ScenarioError
            For an unknown name (the message lists the modules).
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ScenarioError(f"unknown module '{name}' (modules: {', '.join(self.names)})") from None

    def module(self, name: str) -> Module:
        """The module called ``name``.

        Parameters
        ----------
        name : str
            Module name.

        Raises
        ------
        ScenarioError
            For an unknown name.
        """
        return self.modules[self.index(name)]

    def with_connections(self, connections: Sequence[Connection]) -> Morphology:
        """The same modules with another set of connections (validated).

        Parameters
        ----------
        connections : sequence of Connection
            The new connection set (replaces the current one).

        Raises
        ------
        ScenarioError
            As the constructor (unknown modules, self-connections, duplicate pairs).
        """
        return Morphology(modules=self.modules, connections=tuple(connections))

    def components(self) -> list[list[str]]:
        """Connected components of the connection graph (lists of module names)."""
        return connected_groups(self.names, [(c.a, c.b) for c in self.connections])


def connected_groups(names: Sequence[str], pairs: Iterable[tuple[str, str]]) -> list[list[str]]:
    """Connected components of the graph on ``names`` whose edges are ``pairs`` (union-find).

    Parameters
    ----------
    names : sequence of str
        The nodes; every name in ``pairs`` must be among them.
    pairs : iterable of (str, str)
        The edges.

    Returns
    -------
    list of list of str
        The groups in the order of their first member in ``names``, members in that order.
    """
    parent = {n: n for n in names}

    def find(n: str) -> str:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for a, b in pairs:
        parent[find(a)] = find(b)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(find(n), []).append(n)
    return list(groups.values())
