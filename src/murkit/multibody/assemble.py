"""Building a morphology in code: modules from presets, welds at named ports, a consistent initial state.

These are the three steps a scenario file does for you (``modules:``, ``connections: [{between, ports}]``, the
initial poses); written here so that a morphology can be built in a few lines of Python
(``docs/api-quickstart.md``). The preset reader is imported only when a preset is read, so the core stays free
of the file-format machinery.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_mult
from murkit.multibody.morphology import (
    POSE_TOLERANCE_M,
    POSE_TOLERANCE_RAD,
    Connection,
    Module,
    Morphology,
    pose_mismatch,
)

if TYPE_CHECKING:
    from murkit.params.preset import Preset

#: Hull box used when a preset gives no ``size`` (the scenario loader's default too), m.
DEFAULT_SIZE = (0.4, 0.3, 0.25)
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def module_from_preset(
    preset: str | Path | Preset, name: str, *, overrides: Mapping[str, Any] | None = None
) -> Module:
    """A module from a shipped preset's name, a preset file, or a loaded :class:`~murkit.params.preset.Preset`.

    Parameters
    ----------
    preset : str, Path or Preset
        ``"bluerov-tank"`` (see ``murkit presets``), a path to a preset ``.yaml`` file, or a loaded preset.
    name : str
        The module's name in the morphology (state rows, result columns).
    overrides : mapping, optional
        Values replacing the preset's, as in a scenario's ``overrides:`` (only with a name or path).

    Returns
    -------
    Module
        Parameters, thrusters, ports and hull box of the preset (body origin at the CoM).

    Raises
    ------
    ParameterError
        For an unknown preset or a file that does not validate (the message names the file and key).
    """
    from murkit.params.preset import Preset, load_preset

    if isinstance(preset, Preset):
        if overrides:
            raise ScenarioError("overrides apply to a preset name or file, not to a loaded Preset")
        loaded = preset
    else:
        loaded = load_preset(preset, overrides=overrides)
    size = np.asarray(loaded.size if loaded.size is not None else DEFAULT_SIZE, dtype=float)
    return Module(
        name=name, params=loaded.params, thrusters=loaded.thrusters, ports=dict(loaded.ports), size=size
    )


def weld_at_ports(
    a: Module, port_a: str, b: Module, port_b: str, *, q_rel: np.ndarray | None = None
) -> Connection:
    """A weld joining port ``port_a`` of ``a`` to port ``port_b`` of ``b`` (the two port points coincide).

    Parameters
    ----------
    a, b : Module
        The two modules.
    port_a, port_b : str
        Port names of ``a`` and ``b`` (their presets' ``ports:``).
    q_rel : (4,) array, optional
        Relative attitude ``q_a* (x) q_b`` of ``b`` in ``a``, scalar first; default identity (same heading).

    Returns
    -------
    Connection

    Raises
    ------
    ScenarioError
        For a port the module does not have (the message lists its ports).
    """
    points = []
    for module, port in ((a, port_a), (b, port_b)):
        if port not in module.ports:
            known = ", ".join(module.ports) or "none"
            raise ScenarioError(f"module '{module.name}' has no port '{port}' (its ports: {known})")
        points.append(np.asarray(module.ports[port].position, dtype=float))
    q = _IDENTITY if q_rel is None else np.asarray(q_rel, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or not np.isclose(np.linalg.norm(q), 1.0):
        raise ScenarioError("'q_rel' must be a unit quaternion [w, x, y, z]")
    return Connection(a=a.name, b=b.name, r_a=points[0], r_b=points[1], q_rel=q)


def initial_state(
    morphology: Morphology,
    position_n: np.ndarray | None = None,
    quaternion: np.ndarray | None = None,
) -> np.ndarray:
    """The (n, 13) state of a morphology at rest, each component posed by its welds from its first module.

    The first module of every connected component is put at ``position_n`` with attitude ``quaternion``; every
    module welded to a posed one follows from the weld (``q_b = q_a (x) q_rel``,
    ``p_b = p_a + R_a r_a - R_b r_b``). Free modules (no weld) all start at ``position_n``: give them poses of
    your own afterwards.

    Parameters
    ----------
    morphology : Morphology
    position_n : (3,) array, optional
        Position of each component's first module in {n} (NED), m; default the origin.
    quaternion : (4,) array, optional
        Its attitude, scalar first; default level and heading north.

    Returns
    -------
    (n, 13) array
        Rows ``[p_n (3), q (4), nu (6)]`` in state order, velocities zero.

    Raises
    ------
    ScenarioError
        When the welds of a loop disagree (the poses cannot satisfy all of them).
    """
    p0 = np.zeros(3) if position_n is None else np.asarray(position_n, dtype=float)
    q0 = _IDENTITY if quaternion is None else np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    X = np.zeros((len(morphology.modules), 13))
    posed: set[str] = set()
    for component in morphology.components():
        first = morphology.index(component[0])
        X[first, 0:3], X[first, 3:7] = p0, q0
        posed.add(component[0])
        _pose_component(morphology, X, posed)
    for i, c in enumerate(morphology.connections):
        a, b = X[morphology.index(c.a)], X[morphology.index(c.b)]
        dist, angle = pose_mismatch(c, a[0:3], a[3:7], b[0:3], b[3:7])
        if dist > POSE_TOLERANCE_M or angle > POSE_TOLERANCE_RAD:
            raise ScenarioError(
                f"the welds of a loop disagree: connection {i} ({c.a}-{c.b}) is off by {dist:.3g} m, "
                f"{angle:.3g} rad once the others are made",
                key=f"connections[{i}]",
            )
    return X


def _pose_component(morphology: Morphology, X: np.ndarray, posed: set[str]) -> None:
    """Pose every module reachable through welds from the posed ones (breadth first)."""
    grew = True
    while grew:
        grew = False
        for c in morphology.connections:
            if (c.a in posed) == (c.b in posed):
                continue
            grew = True
            ia, ib = morphology.index(c.a), morphology.index(c.b)
            # pose the free end from the posed one: q_b = q_a (x) q_rel, p_a + R_a r_a = p_b + R_b r_b
            if c.a in posed:
                src, dst, r_src, r_dst, q_rel, name = ia, ib, c.r_a, c.r_b, c.q_rel, c.b
            else:
                src, dst, r_src, r_dst, q_rel, name = ib, ia, c.r_b, c.r_a, quat_conj(NUMPY, c.q_rel), c.a
            q_dst = np.asarray(quat_mult(NUMPY, X[src, 3:7], q_rel))
            R_src, R_dst = np.asarray(R_from_quat(NUMPY, X[src, 3:7])), np.asarray(R_from_quat(NUMPY, q_dst))
            X[dst, 0:3] = X[src, 0:3] + R_src @ r_src - R_dst @ r_dst
            X[dst, 3:7] = q_dst
            posed.add(name)
