"""A morphology as a tree of rigid links: what the URDF and SDF writers share.

Source: a morphology scenario file (:func:`murkit.scenario.morphology.load_scenario`) or a single preset
(:func:`murkit.params.preset.load_preset`, by shipped name or path). URDF and SDF describe trees, so the
welds of the morphology are walked breadth-first from its first module; a weld that closes a loop (a ring)
adds no joint, since the fixed joints of the tree already hold every link where the loop would (the loop's
poses agree within the scenario loader's tolerance). Modules not welded to the first one cannot be part of one
model and are refused.

Frames: murkit's bodies are FRD with the origin at the CoM; the files use REP 103's FLU (ROS, Gazebo), so
every position ``p`` becomes ``T p`` and every rotation or inertia ``A`` becomes ``T A T`` with
``T = diag(1, -1, -1)`` (:data:`FRD_TO_FLU`).
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from murkit.errors import MurkitInputError
from murkit.multibody.morphology import Connection, Module, Morphology
from murkit.params.vehicle import Environment

FRD_TO_FLU: np.ndarray = np.diag([1.0, -1.0, -1.0])
"""``T``: FRD components to FLU components (its own inverse)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Joint:
    """A fixed joint of the tree: ``child``'s pose in ``parent``'s FRD body frame.

    Attributes
    ----------
    parent, child : str
        Module names.
    p_pc : (3,) array
        Child origin (its CoM) in the parent's body frame, m (FRD).
    R_pc : (3, 3) array
        Rotation child body -> parent body (FRD).
    """

    parent: str
    child: str
    p_pc: np.ndarray
    R_pc: np.ndarray


@dataclass(frozen=True, kw_only=True, slots=True)
class ModelTree:
    """The links and fixed joints of one exported model.

    Attributes
    ----------
    name : str
        Model name (the scenario's or the preset's).
    modules : tuple of Module
        In breadth-first order from the root (``modules[0]``).
    joints : tuple of Joint
        One per module but the root, parents before children.
    env : Environment
        Water density and gravity for the hydrodynamic and thruster plugins.
    """

    name: str
    modules: tuple[Module, ...]
    joints: tuple[Joint, ...]
    env: Environment

    @property
    def root(self) -> str:
        """Name of the root module."""
        return self.modules[0].name


def _edge(conn: Connection, parent: str) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the other module in ``parent``'s frame from the weld (common point, ``C_AB``)."""
    C = conn.C_ab
    if parent == conn.a:
        return conn.r_a - C @ conn.r_b, C
    return conn.r_b - C.T @ conn.r_a, C.T


def tree_of(name: str, morphology: Morphology, env: Environment) -> ModelTree:
    """Walk the welds breadth-first from the first module.

    Parameters
    ----------
    name : str
        Model name.
    morphology : Morphology
        Modules and welds.
    env : Environment
        Water and gravity.

    Returns
    -------
    ModelTree

    Raises
    ------
    MurkitInputError
        If a module is not welded (directly or through others) to the first module.
    """
    root = morphology.modules[0].name
    order, joints, seen = [root], [], {root}
    queue = deque([root])
    while queue:
        parent = queue.popleft()
        for conn in morphology.connections:
            if parent not in (conn.a, conn.b):
                continue
            child = conn.b if parent == conn.a else conn.a
            if child in seen:
                continue
            p_pc, R_pc = _edge(conn, parent)
            joints.append(Joint(parent=parent, child=child, p_pc=p_pc, R_pc=R_pc))
            seen.add(child)
            order.append(child)
            queue.append(child)
    loose = [m for m in morphology.names if m not in seen]
    if loose:
        raise MurkitInputError(
            f"module(s) {', '.join(loose)} are not welded to '{root}': a URDF or SDF model is one rigid "
            "assembly; export a morphology whose modules are all connected, or each preset on its own"
        )
    return ModelTree(
        name=name, modules=tuple(morphology.module(n) for n in order), joints=tuple(joints), env=env
    )


def poses_in_root(tree: ModelTree) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each module's pose in the root's FRD frame: ``{name: (p, R)}`` (m; rotation body -> root)."""
    poses = {tree.root: (np.zeros(3), np.eye(3))}
    for j in tree.joints:
        p, R = poses[j.parent]
        poses[j.child] = (p + R @ j.p_pc, R @ j.R_pc)
    return poses


def composite_inertia(tree: ModelTree) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM and inertia about that CoM of the welded assembly, in the root's FRD frame.

    Parameters
    ----------
    tree : ModelTree

    Returns
    -------
    mass : float
        kg.
    com : (3,) array
        Combined centre of mass in the root frame, m.
    inertia : (3, 3) array
        About ``com``, root axes, kg m^2 (parallel-axis theorem, spec 02's merged rigid body).
    """
    poses = poses_in_root(tree)
    masses = {m.name: m.params.mass for m in tree.modules}
    total = float(sum(masses.values()))
    com = sum((masses[n] * p for n, (p, _) in poses.items()), np.zeros(3)) / total
    inertia = np.zeros((3, 3))
    for m in tree.modules:
        p, R = poses[m.name]
        d = p - com
        inertia += R @ m.params.inertia @ R.T + masses[m.name] * (d @ d * np.eye(3) - np.outer(d, d))
    return total, com, inertia


def _is_scenario(path: Path) -> bool:
    from murkit.formats.yaml_io import load_yaml

    data = load_yaml(path)
    return isinstance(data, dict) and "modules" in data


def load_tree(source: str | os.PathLike[str]) -> ModelTree:
    """Read a morphology scenario file or a preset (shipped name or file) as a model tree.

    Parameters
    ----------
    source : str or path-like
        A scenario file with ``modules:``, a preset file, or a shipped preset's name.

    Returns
    -------
    ModelTree

    Raises
    ------
    MurkitInputError
        If the source cannot be read, is not a morphology or preset, or its modules are not all welded.
    """
    from murkit.params.preset import load_preset

    path = Path(source)
    if path.suffix in (".yaml", ".yml") and path.is_file() and _is_scenario(path):
        from murkit.scenario.morphology import load_scenario

        scenario = load_scenario(path)
        return tree_of(scenario.name, scenario.morphology, scenario.env)
    preset = load_preset(str(source))
    module = Module.from_preset(preset, _safe(preset.name))
    return tree_of(preset.name, Morphology(modules=(module,)), Environment())


def _safe(name: str) -> str:
    """A preset name as a link-name prefix (letters, digits, ``_`` and ``-``)."""
    cleaned = "".join(c if c.isalnum() or c in "_-" else "_" for c in name)
    return cleaned or "module"


def rotation_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF/SDF ``rpy`` (fixed-axis x, y, z: ``R = Rz(y) Ry(p) Rx(r)``) of a rotation matrix, rad."""
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
        yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    else:  # gimbal lock: put the whole turn into yaw
        roll = 0.0
        yaw = math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return roll, pitch, yaw


def axis_rotation(direction: np.ndarray) -> np.ndarray:
    """A rotation whose x axis is ``direction`` (unit), the smallest turn from the body x axis."""
    x = np.asarray(direction, dtype=float) / float(np.linalg.norm(direction))
    e1 = np.array([1.0, 0.0, 0.0])
    c = float(x @ e1)
    if c < -1.0 + 1e-12:
        return np.diag([-1.0, -1.0, 1.0])
    v = np.cross(e1, x)
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.asarray(np.eye(3) + K + K @ K / (1.0 + c))


def check_output(path: str | os.PathLike[str], overwrite: bool) -> Path:
    """Refuse to replace an existing file unless asked to.

    Parameters
    ----------
    path : str or path-like
        Where the model goes.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    Path

    Raises
    ------
    MurkitInputError
        If the file exists and ``overwrite`` is false, or its folder does not exist.
    """
    out = Path(path)
    if out.exists() and not overwrite:
        raise MurkitInputError(f"'{out}' exists; pass overwrite=True (--force) to replace it")
    if not out.parent.is_dir():
        raise MurkitInputError(f"folder '{out.parent}' does not exist")
    return out
