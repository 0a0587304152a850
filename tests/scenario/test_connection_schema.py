"""The ``connections:`` schema of morphology scenario files: typed by the schema, refused at the very key.

Reference: spec 00 ("Scenario files"): a connection is ``between: [A, B]`` with either ``ports: [A's, B's]`` or
the common point in each body frame as ``point_A``/``point_B`` (3 numbers, m); any other key is unknown. Each case
below breaks one key of a valid two-module scenario, so the key the refusal must name is known in advance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import load_scenario

HEAD = """murkit: 1
name: t
modules:
  A: {preset: test-module, position: [0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], euler_deg: [90, 0, 0]}
  C: {preset: bluerov-tank, position: [5, 0, 0]}
  D: {preset: bluerov-tank, position: [5, 0.338, 0]}
simulation: {duration: 0.1, dt: 0.01}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]}
"""
"""Two pairs: A-B welded by points; C and D (BlueROVs with ports) left for the third entry of each case."""

VALID_PORTS = "  - {between: [C, D], ports: [starboard, port]}\n"


def _write(tmp_path: Path, third: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(HEAD + third)
    return path


def test_points_and_ports_load_as_connections(tmp_path: Path) -> None:
    """Reference: the BlueROV preset's starboard/port positions (0, +-0.169, 0) m; a weld by points keeps them."""
    sc = load_scenario(_write(tmp_path, VALID_PORTS))
    ab, cd = sc.morphology.connections
    np.testing.assert_array_equal(ab.r_a, [0.0, 0.5, 0.0])
    np.testing.assert_array_equal(ab.r_b, [0.0, 0.0, 0.5])
    np.testing.assert_allclose(cd.r_a[1], -cd.r_b[1])
    assert cd.r_a[1] > 0.0


CASES = [
    # (case id, third connection, expected key, words in the message)
    ("ports not a list", "  - {between: [C, D], ports: starboard}\n", "connections[1].ports", "valid list"),
    ("one port", "  - {between: [C, D], ports: [starboard]}\n", "connections[1].ports", "2 items"),
    ("port name a number", "  - {between: [C, D], ports: [starboard, 3]}\n", "connections[1].ports[1]", "string"),
    ("unknown port", "  - {between: [C, D], ports: [starboard, bow]}\n", "connections[1].ports", "no port 'bow'"),
    ("between of one", "  - {between: [C], ports: [starboard, port]}\n", "connections[1].between", "2 items"),
    ("between a string", "  - {between: C, ports: [starboard, port]}\n", "connections[1].between", "valid list"),
    ("between missing", "  - {ports: [starboard, port]}\n", "connections[1].between", "missing"),
    ("unknown key", "  - {between: [C, D], ports: [starboard, port], stiffness: 3}\n",
     "connections[1].stiffness", "unknown key"),
    ("point of a module not joined", "  - {between: [C, D], point_C: [0, 0, 0], point_A: [0, 0, 0]}\n",
     "connections[1].point_A", "unknown key 'point_A' (allowed: between, ports, point_C, point_D)"),
    ("point with 2 entries", "  - {between: [C, D], point_C: [0, 0.169], point_D: [0, -0.169, 0]}\n",
     "connections[1].point_C", "3 items"),
    ("point entry a string", "  - {between: [C, D], point_C: [0, x, 0], point_D: [0, -0.169, 0]}\n",
     "connections[1].point_C[1]", "valid number"),
    ("point beyond the bound", "  - {between: [C, D], point_C: [0, 1e7, 0], point_D: [0, -0.169, 0]}\n",
     "connections[1].point_C[1]", "less than or equal"),
    ("one point missing", "  - {between: [C, D], point_C: [0, 0.169, 0]}\n", "connections[1].point_D", "missing"),
    ("ports and points", "  - {between: [C, D], ports: [starboard, port], point_C: [0, 0.169, 0]}\n",
     "connections[1]", "not both"),
    ("not a mapping", "  - [C, D]\n", "connections[1]", "valid dictionary"),
]  # fmt: skip


@pytest.mark.parametrize(("third", "key", "words"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_connection_refusals_name_the_key(tmp_path: Path, third: str, key: str, words: str) -> None:
    """Each broken connection key is refused as a ScenarioError naming the file and exactly that key."""
    path = _write(tmp_path, third)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.file == str(path)
    assert info.value.key == key, str(info.value)
    assert words in info.value.message, str(info.value)
