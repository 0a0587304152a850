"""SDF (1.9) of a morphology for Gazebo (gz-sim): links, fixed welds, propellers, Hydrodynamics and Thruster.

Links and frames as in the URDF (:mod:`murkit.export.urdf`), each pose ``relative_to`` its parent link. Each
thruster ``k`` is a propeller link ``m/thruster<k>`` of mass :data:`PROPELLER_MASS` on a revolute joint
``m/thruster<k>_joint`` whose axis is the positive thrust direction, driven by gz-sim's Thruster system
(``gz::sim::systems::Thruster``: ``joint_name``, ``namespace``, ``fluid_density``, ``propeller_diameter``,
``thrust_coefficient``, ``max_thrust_cmd``, ``min_thrust_cmd``). Gazebo needs mass on a moving link, so the
propellers' mass and inertia are taken out of their module's hull link (which then has its CoM a little off
the link origin): every module's total mass, CoM and inertia stay murkit's exactly.

Each module link has a Hydrodynamics system (``gz::sim::systems::Hydrodynamics``) with ``link_name``,
``water_density``, ``default_current`` (ENU, m/s) and the diagonal coefficients ``xDotU yDotV zDotW kDotP mDotQ
nDotR`` (added mass), ``xU ... nR`` (linear damping) and ``xUabsU ... nRabsR`` (quadratic damping). murkit
stores positive magnitudes; gz-sim takes Fossen's signed derivatives, so each is written negated. Diagonal
coefficients are the same in FRD and FLU. Buoyancy in gz-sim comes from the world's Buoyancy system and the
collision volume; murkit's displaced volume and centre of buoyancy are written as a comment.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from murkit.errors import MurkitInputError
from murkit.export.model import ModelTree, axis_rotation, check_output, load_tree, rotation_rpy
from murkit.export.urdf import fmt, link_name, pose_flu, thruster_name, vec_text, xml_bytes
from murkit.multibody.morphology import Module
from murkit.propulsion.allocation import thrust_limits
from murkit.propulsion.params import PropellerMap, ThrusterParams
from murkit.results import atomic_write_bytes

T = np.diag([1.0, -1.0, -1.0])

PROPELLER_MASS: float = 0.01
"""Mass of a drawn propeller link, kg (taken out of its module's hull link)."""

DEFAULT_PROPELLER_DIAMETER: float = 0.076
"""Propeller diameter for a thruster whose model gives none (a static PWM map), m (T200)."""

HYDRO_NAMES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("added_mass", ("xDotU", "yDotV", "zDotW", "kDotP", "mDotQ", "nDotR")),
    ("linear_damping", ("xU", "yV", "zW", "kP", "mQ", "nR")),
    ("quadratic_damping", ("xUabsU", "yVabsV", "zWabsW", "kPabsP", "mQabsQ", "nRabsR")),
)
"""murkit's coefficient vectors and gz-sim Hydrodynamics' element names, in murkit's axis order."""

INERTIA_ENTRIES: tuple[tuple[str, tuple[int, int]], ...] = (
    ("ixx", (0, 0)),
    ("ixy", (0, 1)),
    ("ixz", (0, 2)),
    ("iyy", (1, 1)),
    ("iyz", (1, 2)),
    ("izz", (2, 2)),
)

HYDRODYNAMICS_PLUGIN: tuple[str, str] = ("gz-sim-hydrodynamics-system", "gz::sim::systems::Hydrodynamics")
THRUSTER_PLUGIN: tuple[str, str] = ("gz-sim-thruster-system", "gz::sim::systems::Thruster")


def _text(parent: ET.Element, tag: str, value: str, **attrs: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib=dict(attrs))
    el.text = value
    return el


def _pose(parent: ET.Element, p: np.ndarray, R: np.ndarray, relative_to: str | None = None) -> None:
    attrs = {"relative_to": relative_to} if relative_to else {}
    _text(parent, "pose", vec_text((*p, *rotation_rpy(R))), **attrs)


def _inertial(link: ET.Element, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    el = ET.SubElement(link, "inertial")
    _pose(el, com, np.eye(3))
    _text(el, "mass", fmt(mass))
    box = ET.SubElement(el, "inertia")
    for tag, (i, j) in {
        "ixx": (0, 0),
        "ixy": (0, 1),
        "ixz": (0, 2),
        "iyy": (1, 1),
        "iyz": (1, 2),
        "izz": (2, 2),
    }.items():
        _text(box, tag, fmt(inertia[i, j]))


def _box(link: ET.Element, tag: str, size: np.ndarray) -> None:
    el = ET.SubElement(link, tag, name="hull")
    _text(ET.SubElement(ET.SubElement(el, "geometry"), "box"), "size", vec_text(size))


def _diameter(thr: ThrusterParams) -> float:
    return thr.model.diameter if isinstance(thr.model, PropellerMap) else DEFAULT_PROPELLER_DIAMETER


def propeller_inertia(thr: ThrusterParams) -> np.ndarray:
    """Inertia of a propeller link about its centre, its own axes (x along the thrust), kg m^2: a disc."""
    r = _diameter(thr) / 2.0
    return PROPELLER_MASS * r**2 * np.diag([0.5, 0.25, 0.25])


def hull_inertial(m: Module) -> tuple[float, np.ndarray, np.ndarray]:
    """The hull link's mass, CoM (FLU, m) and inertia about that CoM (FLU) once the propellers are taken out.

    Raises
    ------
    MurkitInputError
        If the propellers would weigh as much as the module.
    """
    n = len(m.thrusters)
    mass = m.params.mass - n * PROPELLER_MASS
    if mass <= 0.0:
        raise MurkitInputError(
            f"module '{m.name}' is too light for {n} propeller links of {PROPELLER_MASS} kg"
        )
    com = np.zeros(3)
    inertia = T @ m.params.inertia @ T
    for thr in m.thrusters:
        r = T @ thr.position
        R = T @ axis_rotation(thr.direction) @ T
        com -= PROPELLER_MASS * r / mass
        inertia = (
            inertia - R @ propeller_inertia(thr) @ R.T - PROPELLER_MASS * (r @ r * np.eye(3) - np.outer(r, r))
        )
    inertia = inertia - mass * (com @ com * np.eye(3) - np.outer(com, com))
    return mass, com, inertia


def _thruster(model: ET.Element, tree: ModelTree, m: Module, k: int, thr: ThrusterParams) -> None:
    name = thruster_name(m.name, k)
    link = ET.SubElement(model, "link", name=name)
    _pose(link, *pose_flu(thr.position, axis_rotation(thr.direction)), relative_to=link_name(m.name))
    _inertial(link, PROPELLER_MASS, np.zeros(3), propeller_inertia(thr))
    joint = ET.SubElement(model, "joint", name=f"{name}_joint", type="revolute")
    _text(joint, "parent", link_name(m.name))
    _text(joint, "child", name)
    axis = ET.SubElement(joint, "axis")
    _text(axis, "xyz", "1 0 0")
    limit = ET.SubElement(axis, "limit")
    _text(limit, "lower", "-1e16")
    _text(limit, "upper", "1e16")
    lo, hi = thrust_limits(thr, tree.env.rho)
    plugin = ET.SubElement(model, "plugin", filename=THRUSTER_PLUGIN[0], name=THRUSTER_PLUGIN[1])
    _text(plugin, "namespace", tree.name)
    _text(plugin, "joint_name", f"{name}_joint")
    _text(plugin, "fluid_density", fmt(tree.env.rho))
    _text(plugin, "propeller_diameter", fmt(_diameter(thr)))
    if isinstance(thr.model, PropellerMap):  # thrust = rho K_T n^2 D^4 = rho (K_T / 4 pi^2) omega^2 D^4
        _text(plugin, "thrust_coefficient", fmt(thr.model.kt_alpha0 / (4.0 * math.pi**2)))
    _text(plugin, "max_thrust_cmd", fmt(hi))
    _text(plugin, "min_thrust_cmd", fmt(lo))


def _hydrodynamics(model: ET.Element, tree: ModelTree, m: Module) -> None:
    plugin = ET.SubElement(model, "plugin", filename=HYDRODYNAMICS_PLUGIN[0], name=HYDRODYNAMICS_PLUGIN[1])
    _text(plugin, "link_name", link_name(m.name))
    _text(plugin, "water_density", fmt(tree.env.rho))
    c = tree.env.current_n
    _text(plugin, "default_current", vec_text((c[1], c[0], -c[2])))
    for field, names in HYDRO_NAMES:
        values = getattr(m.params, field)
        for tag, value in zip(names, values, strict=True):
            _text(plugin, tag, fmt(-float(value)))


def _module(model: ET.Element, tree: ModelTree, m: Module, pose: tuple[np.ndarray, np.ndarray, str]) -> None:
    link = ET.SubElement(model, "link", name=link_name(m.name))
    _pose(link, pose[0], pose[1], relative_to=pose[2])
    _inertial(link, *hull_inertial(m))
    _box(link, "visual", m.size)
    _box(link, "collision", m.size)
    volume = "neutral (B = W)" if m.params.volume is None else f"{fmt(m.params.volume)} m^3"
    link.append(ET.Comment(f" murkit: displaced volume {volume}, CoB (FLU) {vec_text(T @ m.params.r_b)} m "))
    for k, thr in enumerate(m.thrusters, start=1):
        _thruster(model, tree, m, k, thr)
    _hydrodynamics(model, tree, m)


def sdf_element(tree: ModelTree) -> ET.Element:
    """The ``<sdf>`` element of a model tree (see the module docstring)."""
    sdf = ET.Element("sdf", version="1.9")
    model = ET.SubElement(sdf, "model", name=tree.name)
    model.append(ET.Comment(" written by murkit: REP 103 frames (FLU), SI units; one link per module "))
    parents = {j.child: (*pose_flu(j.p_pc, j.R_pc), link_name(j.parent)) for j in tree.joints}
    for m in tree.modules:
        pose = parents.get(m.name, (np.zeros(3), np.eye(3), "__model__"))
        _module(model, tree, m, pose)
    for j in tree.joints:
        joint = ET.SubElement(model, "joint", name=f"{j.parent}__{j.child}_weld", type="fixed")
        _text(joint, "parent", link_name(j.parent))
        _text(joint, "child", link_name(j.child))
    return sdf


def write_sdf(
    source: str | os.PathLike[str], path: str | os.PathLike[str], *, overwrite: bool = False
) -> Path:
    """Write the SDF model of a morphology scenario or a preset for Gazebo.

    Parameters
    ----------
    source : str or path-like
        A morphology scenario file, a preset file or a shipped preset's name.
    path : str or path-like
        The ``.sdf`` file to write.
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
    atomic_write_bytes(out, xml_bytes(sdf_element(load_tree(source))))
    return out
