"""``environment: {surface_z, floor_z}`` in a scenario file (issue 18, item 4).

References: the file's keys become ``Environment`` exactly (left out: no surface, no floor, today's model);
bad values are refused naming the key.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import load_scenario

RISING = """murkit: 1
name: rising
environment: {{{env}}}
modules:
  rov: {{preset: bluerov-tank, position: [0.0, 0.0, {z0}]}}
simulation: {{duration: {duration}, dt: 0.01}}
"""
"""One BlueROV (about 1 N buoyant, bluerov-tank) starting at depth z0, nothing driving it."""


def _file(tmp_path: Path, env: str, z0: float = 0.3, duration: float = 8.0) -> Path:
    path = tmp_path / "rising.yaml"
    path.write_text(RISING.format(env=env, z0=z0, duration=duration), encoding="utf-8")
    return path


def test_surface_and_floor_keys_become_the_environment(tmp_path: Path) -> None:
    """``surface_z`` / ``floor_z`` land in Environment; left out they are None (no surface, no floor)."""
    env = load_scenario(_file(tmp_path, "surface_z: 0.5, floor_z: 40")).env
    assert (env.surface_z, env.floor_z) == (0.5, 40.0)
    env = load_scenario(_file(tmp_path, "rho: 1025.0")).env
    assert (env.surface_z, env.floor_z) == (None, None)


@pytest.mark.parametrize(
    ("env", "match"),
    [
        ("surface_z: 2.0, floor_z: 1.0", "floor_z"),
        ("surface_z: yes", "surface_z"),
        ("sea_floor: 3.0", "sea_floor"),
    ],
)
def test_bad_water_keys_are_refused_naming_the_key(tmp_path: Path, env: str, match: str) -> None:
    """A floor above the surface, a non-number and an unknown key: ScenarioError naming the key."""
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_file(tmp_path, env))
