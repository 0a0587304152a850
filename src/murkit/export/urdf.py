"""URDF of a morphology: one link per module, fixed joints at the welds, thruster frames.

Each module ``m`` is the link ``m/base_link`` (the name murkit's ROS 2 MCAP gives its FLU body frame, so a
URDF display follows a replayed run's TF): inertial at the link origin (the module's CoM) with murkit's mass
and inertia, and the hull box as visual and collision geometry. Each thruster ``k`` (1-based, as
``pwm<k>`` in trajectory.csv) is a massless link ``m/thruster<k>`` on a fixed joint, its x axis along the
positive thrust direction. Frames are REP 103 FLU (:mod:`murkit.export.model`). Hydrodynamic coefficients have
no URDF element; the SDF export carries them.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from murkit.export.model import (
    FRD_TO_FLU,
    ModelTree,
    axis_rotation,
    check_output,
    load_tree,
    rotation_rpy,
)
from murkit.multibody.morphology import Module
from murkit.results import atomic_write_bytes

T = FRD_TO_FLU


def fmt(x: float) -> str:
    """A number as the files write it: the shortest text that reads back exactly (no ``-0``)."""
    return repr(float(x) + 0.0)


def vec_text(v: np.ndarray | tuple[float, ...]) -> str:
    """Space-separated numbers."""
    return " ".join(fmt(x) for x in v)


def pose_flu(p_frd: np.ndarray, R_frd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pose given in FRD frames as the same pose between the FLU frames."""
    return T @ p_frd, T @ R_frd @ T


def link_name(module: str) -> str:
    """URDF/SDF link of a module's body."""
    return f"{module}/base_link"


def thruster_name(module: str, k: int) -> str:
    """URDF link (SDF propeller link) of a module's thruster ``k`` (1-based)."""
    return f"{module}/thruster{k}"


def _origin(parent: ET.Element, p: np.ndarray, R: np.ndarray) -> None:
    ET.SubElement(parent, "origin", xyz=vec_text(p), rpy=vec_text(rotation_rpy(R)))


def _box(parent: ET.Element, tag: str, size: np.ndarray) -> None:
    el = ET.SubElement(parent, tag)
    ET.SubElement(ET.SubElement(el, "geometry"), "box", size=vec_text(size))


def _module_link(robot: ET.Element, m: Module) -> None:
    link = ET.SubElement(robot, "link", name=link_name(m.name))
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, np.zeros(3), np.eye(3))
    ET.SubElement(inertial, "mass", value=fmt(m.params.mass))
    I = T @ m.params.inertia @ T
    ET.SubElement(
        inertial,
        "inertia",
        ixx=fmt(I[0, 0]),
        ixy=fmt(I[0, 1]),
        ixz=fmt(I[0, 2]),
        iyy=fmt(I[1, 1]),
        iyz=fmt(I[1, 2]),
        izz=fmt(I[2, 2]),
    )
    _box(link, "visual", m.size)
    _box(link, "collision", m.size)
    for k, thr in enumerate(m.thrusters, start=1):
        ET.SubElement(robot, "link", name=thruster_name(m.name, k))
        joint = ET.SubElement(robot, "joint", name=f"{m.name}/thruster{k}_joint", type="fixed")
        ET.SubElement(joint, "parent", link=link_name(m.name))
        ET.SubElement(joint, "child", link=thruster_name(m.name, k))
        _origin(joint, *pose_flu(thr.position, axis_rotation(thr.direction)))


def urdf_element(tree: ModelTree) -> ET.Element:
    """The ``<robot>`` element of a model tree (see the module docstring)."""
    robot = ET.Element("robot", name=tree.name)
    robot.append(ET.Comment(" written by murkit: REP 103 frames (FLU), SI units; one link per module "))
    for m in tree.modules:
        _module_link(robot, m)
    for j in tree.joints:
        joint = ET.SubElement(robot, "joint", name=f"{j.parent}__{j.child}_weld", type="fixed")
        ET.SubElement(joint, "parent", link=link_name(j.parent))
        ET.SubElement(joint, "child", link=link_name(j.child))
        _origin(joint, *pose_flu(j.p_pc, j.R_pc))
    return robot


def xml_bytes(root: ET.Element) -> bytes:
    """Indented XML with a declaration."""
    ET.indent(root)
    body: bytes = ET.tostring(root, encoding="utf-8", xml_declaration=False)
    return b'<?xml version="1.0"?>\n' + body + b"\n"


def write_urdf(
    source: str | os.PathLike[str], path: str | os.PathLike[str], *, overwrite: bool = False
) -> Path:
    """Write the URDF of a morphology scenario or a preset.

    Parameters
    ----------
    source : str or path-like
        A morphology scenario file, a preset file or a shipped preset's name.
    path : str or path-like
        The ``.urdf`` file to write.
    overwrite : bool
        Replace an existing file (default: refuse).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    MurkitInputError
        Unreadable or invalid source, modules not all welded, or an existing file without ``overwrite``.
    """
    out = check_output(path, overwrite)
    atomic_write_bytes(out, xml_bytes(urdf_element(load_tree(source))))
    return out
