"""URDF and SDF of morphologies checked against an independent composite rigid body.

The reference is computed here from the scenario's initial poses in NED (not from the welds the exporter walks)
with the parallel-axis theorem and SciPy's rotations, then put into the root module's FLU frame. The URDF is
read by yourdfpy (its own XML parser and forward kinematics); the SDF by ElementTree, with its ``relative_to``
poses composed here. Morphologies: a ring (a loop of welds), a chain through a passive bracket, and two
modules welded at a tilted attitude.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from scipy.spatial.transform import Rotation

from murkit.errors import MurkitInputError
from murkit.export import write_sdf, write_urdf
from murkit.params.preset import load_preset
from murkit.scenario.morphology import load_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
T = np.diag([1.0, -1.0, -1.0])  # FRD <-> FLU
MASS_TOL = 1e-12  # kg: sums of a few preset masses
INERTIA_TOL = 1e-9  # kg m^2: initial poses agree with the welds to 1e-6 m (loader tolerance) times ~10 kg m
POSE_TOL = 2e-6  # m, rad: the scenario loader accepts poses within 1e-6 of the welds
SIZE_TOL = 1e-12


def _tilted_scenario(folder: Path) -> Path:
    """test-module A at the origin; bluerov-tank B welded to it at roll 30, pitch 20, yaw 10 degrees."""
    R_b = Rotation.from_euler("ZYX", [10, 20, 30], degrees=True).as_matrix()
    r_a, r_b = np.array([0.3, 0.1, -0.05]), np.array([-0.2, 0.05, 0.1])
    p_b = r_a - R_b @ r_b
    text = f"""murkit: 1
name: tilted
modules:
  A: {{preset: test-module, position: [0, 0, 0]}}
  B: {{preset: bluerov-tank, position: [{", ".join(repr(float(v)) for v in p_b)}], euler_deg: [30, 20, 10]}}
connections:
  - {{between: [A, B], point_A: [0.3, 0.1, -0.05], point_B: [-0.2, 0.05, 0.1]}}
simulation: {{duration: 1.0}}
"""
    path = folder / "tilted.yaml"
    path.write_text(text)
    return path


SCENARIOS = ["bluerov-ring.yaml", "bluerov-pair-straight.yaml", "tilted"]


@pytest.fixture(params=SCENARIOS)
def scenario(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    if request.param == "tilted":
        return _tilted_scenario(tmp_path)
    return EXAMPLES / request.param


def _reference(path: Path) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM and inertia about it in the first module's FLU frame, from the initial NED poses."""
    sc = load_scenario(path)
    mods = sc.morphology.modules
    poses = [(x[0:3], Rotation.from_quat(x[[4, 5, 6, 3]]).as_matrix()) for x in sc.X0]
    mass = sum(m.params.mass for m in mods)
    com_n = sum(m.params.mass * p for m, (p, _) in zip(mods, poses, strict=True)) / mass
    inertia_n = np.zeros((3, 3))
    for m, (p, R) in zip(mods, poses, strict=True):
        d = p - com_n
        inertia_n += R @ m.params.inertia @ R.T + m.params.mass * (np.eye(3) * (d @ d) - np.outer(d, d))
    p0, R0 = poses[0]
    return mass, T @ R0.T @ (com_n - p0), T @ R0.T @ inertia_n @ R0 @ T


def _composite(
    parts: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, CoM, R, inertia about own CoM in own axes) parts -> total mass, CoM, inertia about it."""
    mass = sum(m for m, _, _, _ in parts)
    com = sum(m * c for m, c, _, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, R, I in parts:
        d = c - com
        inertia += R @ I @ R.T + m * (np.eye(3) * (d @ d) - np.outer(d, d))
    return mass, com, inertia


def test_urdf_mass_and_inertia_equal_the_composite_body(scenario: Path, tmp_path: Path) -> None:
    """yourdfpy's link transforms and inertials sum to the reference composite rigid body."""
    out = write_urdf(scenario, tmp_path / "m.urdf")
    urdf = yourdfpy.URDF.load(str(out))
    assert urdf.validate()
    first = load_scenario(scenario).morphology.modules[0].name
    assert urdf.base_link == f"{first}/base_link"
    parts = []
    for name, link in urdf.link_map.items():
        if link.inertial is None:
            continue
        X = urdf.get_transform(name, urdf.base_link) @ link.inertial.origin
        parts.append((link.inertial.mass, X[:3, 3], X[:3, :3], link.inertial.inertia))
    mass, com, inertia = _composite(parts)
    ref_mass, ref_com, ref_inertia = _reference(scenario)
    assert mass == pytest.approx(ref_mass, abs=MASS_TOL)
    np.testing.assert_allclose(com, ref_com, atol=POSE_TOL)
    np.testing.assert_allclose(inertia, ref_inertia, atol=INERTIA_TOL)


def test_urdf_thruster_frames_and_hulls(tmp_path: Path) -> None:
    """Each thruster k is a frame at the preset's position with x along its thrust axis (FLU); hulls are boxes."""
    path = EXAMPLES / "bluerov-pair-straight.yaml"
    urdf = yourdfpy.URDF.load(str(write_urdf(path, tmp_path / "m.urdf")))
    for m in load_scenario(path).morphology.modules:
        assert urdf.link_map[f"{m.name}/base_link"].visuals[0].geometry.box.size == pytest.approx(
            m.size, abs=SIZE_TOL
        )
        for k, thr in enumerate(m.thrusters, start=1):
            X = urdf.get_transform(f"{m.name}/thruster{k}", f"{m.name}/base_link")
            np.testing.assert_allclose(X[:3, 3], T @ thr.position, atol=SIZE_TOL)
            np.testing.assert_allclose(X[:3, 0], T @ thr.direction, atol=1e-12)
        assert f"{m.name}/thruster{len(m.thrusters) + 1}" not in urdf.link_map


def _sdf_pose(el: ET.Element) -> tuple[str, np.ndarray, np.ndarray]:
    pose = el.find("pose")
    assert pose is not None and pose.text
    v = [float(x) for x in pose.text.split()]
    return (
        pose.get("relative_to", "__model__"),
        np.array(v[:3]),
        Rotation.from_euler("xyz", v[3:]).as_matrix(),
    )


def _sdf_links(model: ET.Element) -> dict[str, tuple[np.ndarray, np.ndarray, ET.Element]]:
    """Every link's pose in the model frame, composing ``relative_to`` chains."""
    raw = {link.get("name"): (*_sdf_pose(link), link) for link in model.iter("link")}
    resolved: dict[str, tuple[np.ndarray, np.ndarray, ET.Element]] = {}

    def resolve(name: str) -> tuple[np.ndarray, np.ndarray]:
        if name == "__model__":
            return np.zeros(3), np.eye(3)
        if name not in resolved:
            parent, p, R, el = raw[name]
            pp, RR = resolve(parent)
            resolved[name] = (pp + RR @ p, RR @ R, el)
        return resolved[name][0], resolved[name][1]

    for name in raw:
        resolve(str(name))
    return resolved


def test_sdf_mass_inertia_and_gazebo_systems(scenario: Path, tmp_path: Path) -> None:
    """ElementTree + composed poses: composite equals the reference; plugins carry the signed coefficients."""
    model = ET.parse(write_sdf(scenario, tmp_path / "m.sdf")).getroot().find("model")
    assert model is not None
    links = _sdf_links(model)
    parts = []
    for p, R, el in links.values():
        _, c, Rc = _sdf_pose(el.find("inertial"))  # type: ignore[arg-type]
        box = el.find("inertial/inertia")
        I = np.array(
            [[float(box.findtext(f"i{a}{b}" if a <= b else f"i{b}{a}")) for b in "xyz"] for a in "xyz"]
        )  # type: ignore[union-attr, arg-type]
        parts.append((float(el.findtext("inertial/mass")), p + R @ c, R @ Rc, I))  # type: ignore[arg-type]
    mass, com, inertia = _composite(parts)
    ref_mass, ref_com, ref_inertia = _reference(scenario)
    assert mass == pytest.approx(ref_mass, abs=MASS_TOL)
    np.testing.assert_allclose(com, ref_com, atol=POSE_TOL)
    np.testing.assert_allclose(inertia, ref_inertia, atol=INERTIA_TOL)
    sc = load_scenario(scenario)
    hydro = {
        p.findtext("link_name"): p
        for p in model.iter("plugin")
        if p.get("name") == "gz::sim::systems::Hydrodynamics"
    }
    thrusters = [p for p in model.iter("plugin") if p.get("name") == "gz::sim::systems::Thruster"]
    joints = {j.get("name"): j for j in model.iter("joint")}
    assert set(hydro) == {f"{m.name}/base_link" for m in sc.morphology.modules}
    for m in sc.morphology.modules:
        plugin = hydro[f"{m.name}/base_link"]
        got = [float(plugin.findtext(tag)) for tag in ("xDotU", "nDotR", "xU", "mQ", "xUabsU", "nRabsR")]  # type: ignore[arg-type]
        a, d, q = m.params.added_mass, m.params.linear_damping, m.params.quadratic_damping
        assert got == [-a[0], -a[5], -d[0], -d[4], -q[0], -q[5]]
        assert float(plugin.findtext("water_density")) == sc.env.rho  # type: ignore[arg-type]
    assert len(thrusters) == sum(len(m.thrusters) for m in sc.morphology.modules)
    for plugin in thrusters:
        joint = joints[plugin.findtext("joint_name")]
        assert joint.get("type") == "revolute" and joint.findtext("axis/xyz") == "1 0 0"
        assert float(plugin.findtext("min_thrust_cmd")) < 0.0 < float(plugin.findtext("max_thrust_cmd"))  # type: ignore[arg-type]
    kt = [float(p.findtext("thrust_coefficient")) for p in thrusters]  # type: ignore[arg-type]
    assert all(k == pytest.approx(0.289 / (4 * math.pi**2)) for k in kt)  # T200 K_T0 of the presets


def test_a_preset_exports_as_one_link(tmp_path: Path) -> None:
    """A shipped preset by name: one module link with the preset's mass and FLU inertia, six thruster frames."""
    preset = load_preset("bluerov2-heavy-wu2018")
    urdf = yourdfpy.URDF.load(str(write_urdf("bluerov2-heavy-wu2018", tmp_path / "p.urdf")))
    link = urdf.link_map[urdf.base_link]
    assert link.inertial.mass == preset.params.mass
    np.testing.assert_allclose(link.inertial.inertia, T @ preset.params.inertia @ T, atol=1e-15)
    assert sum(1 for n in urdf.link_map if "/thruster" in n) == len(preset.thrusters)


def test_bad_input_is_refused_clearly(tmp_path: Path) -> None:
    """Existing file without overwrite, modules not welded together, an unknown preset."""
    out = tmp_path / "m.urdf"
    out.write_text("mine")
    with pytest.raises(MurkitInputError, match="exists"):
        write_urdf(EXAMPLES / "bluerov-ring.yaml", out)
    assert out.read_text() == "mine"
    write_urdf(EXAMPLES / "bluerov-ring.yaml", out, overwrite=True)
    assert out.read_text().startswith("<?xml")
    loose = tmp_path / "loose.yaml"
    loose.write_text(
        "murkit: 1\nname: loose\nmodules:\n  A: {preset: test-module}\n"
        "  B: {preset: test-module, position: [2, 0, 0]}\nsimulation: {duration: 1.0}\n"
    )
    with pytest.raises(MurkitInputError, match="B are not welded to 'A'"):
        write_sdf(loose, tmp_path / "l.sdf")
    with pytest.raises(MurkitInputError):
        write_urdf("no-such-preset", tmp_path / "x.urdf")
