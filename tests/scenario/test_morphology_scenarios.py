"""Morphology scenario files (spec 00): the shipped examples load and run; every refusal names file and key."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import load_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MORPHOLOGY_EXAMPLES = sorted(p for p in EXAMPLES.glob("*.yaml") if not p.name.startswith("docking"))

BASE = """murkit: 1
name: t
modules:
  A: {preset: test-module, position: [0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], euler_deg: [90, 0, 0]}
simulation: {duration: 0.1, dt: 0.01}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]}
"""


def write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("path", MORPHOLOGY_EXAMPLES, ids=lambda p: p.stem)
def test_shipped_examples_load(path):
    """Every shipped morphology example passes validation (its poses agree with its connections)."""
    sc = load_scenario(path)
    assert sc.X0.shape == (len(sc.morphology.modules), 13)


def test_scientific_notation_is_a_number(tmp_path):
    """YAML 1.2: `1e-2` is a float (PyYAML's YAML 1.1 would read it as a string)."""
    sc = load_scenario(write(tmp_path, BASE.replace("dt: 0.01", "dt: 1e-2")))
    assert sc.options.dt == 0.01


REFUSALS = [
    ("unknown top-level key", BASE + "colour: red\n", "colour"),
    ("missing version", BASE.replace("murkit: 1\n", ""), "murkit"),
    ("wrong version", BASE.replace("murkit: 1", "murkit: 2"), "murkit"),
    (
        "unknown module key",
        BASE.replace("position: [0, 0, 0]}", "position: [0, 0, 0], mass: 3}"),
        "modules.A.mass",
    ),
    ("string number", BASE.replace("dt: 0.01", "dt: '0.01'"), "simulation.dt"),
    ("negative dt", BASE.replace("dt: 0.01", "dt: -0.01"), "simulation.dt"),
    ("nan duration", BASE.replace("duration: 0.1", "duration: .nan"), "simulation.duration"),
    (
        "unknown preset",
        BASE.replace("preset: test-module, position: [0, 0, 0]", "preset: nope, position: [0, 0, 0]"),
        "modules.A",
    ),
    (
        "non-positive mass",
        BASE.replace(
            "{preset: test-module, position: [0, 0, 0]}",
            "{preset: test-module, overrides: {mass: -1}, position: [0, 0, 0]}",
        ),
        "modules.A",
    ),
    ("inconsistent poses", BASE.replace("point_B: [0, 0, 0.5]", "point_B: [0, 0, 0.4]"), "connections[0]"),
    (
        "unknown module in connection",
        BASE.replace("between: [A, B]", "between: [A, C]"),
        "connections[0].between",
    ),
    (
        "self connection",
        BASE.replace(
            "between: [A, B], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]",
            "between: [A, A], point_A: [0, 0.5, 0]",
        ),
        "connections[0].between",
    ),
    (
        "duplicate connection",
        BASE + "  - {between: [B, A], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]}\n",
        "connections[1]",
    ),
    (
        "unknown connection key",
        BASE.replace("point_B: [0, 0, 0.5]}", "point_B: [0, 0, 0.5], stiffness: 3}"),
        "connections[0].stiffness",
    ),
    (
        "both quaternion and euler",
        BASE.replace("euler_deg: [90, 0, 0]", "euler_deg: [90, 0, 0], quaternion: [1, 0, 0, 0]"),
        "modules.B",
    ),
    (
        "non-unit quaternion",
        BASE.replace("euler_deg: [90, 0, 0]", "quaternion: [2, 0, 0, 0]"),
        "modules.B.quaternion",
    ),
    ("event after the end", BASE + "events:\n  - {at: 5.0, disconnect: [A, B]}\n", "events[0].at"),
    (
        "disconnect a free pair",
        BASE + "events:\n  - {at: 0.05, disconnect: [A, B]}\n  - {at: 0.06, disconnect: [A, B]}\n",
        "events[1]",
    ),
    ("pwm on a passive module", BASE + "inputs:\n  A: {pwm: [1500]}\n", "inputs.A.pwm"),
    ("inputs for unknown module", BASE + "inputs:\n  Z: {wrench: [0, 0, 0, 0, 0, 0]}\n", "inputs.Z"),
    ("short wrench", BASE + "inputs:\n  A: {wrench: [0, 0, 0]}\n", "inputs.A.wrench"),
]


@pytest.mark.parametrize("label,text,key", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_name_file_and_key(tmp_path, label, text, key):
    """Each malformed scenario is refused with a ScenarioError naming the file and the offending key."""
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.file == str(path)
    assert info.value.key is not None and info.value.key.startswith(key), (info.value.key, str(info.value))


@pytest.mark.parametrize(
    "text,needle",
    [
        ("", "empty"),
        ("a: [1, 2\n", "invalid YAML"),
        ("- 1\n- 2\n", "mapping"),
        ("a: &x [1]\nb: *x\n", "aliases"),
    ],
)
def test_unparseable_files(tmp_path, text, needle):
    """Empty files, syntax errors, non-mapping documents and YAML aliases (billion laughs) are refused."""
    with pytest.raises(ScenarioError, match=needle):
        load_scenario(write(tmp_path, text))


def test_binary_garbage(tmp_path):
    """Binary garbage is refused as not being text."""
    p = tmp_path / "g.yaml"
    p.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ScenarioError):
        load_scenario(p)


def murkit(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_cli_simulate_writes_the_result_folder(tmp_path):
    """`murkit simulate` writes trajectory.csv with the spec-00 columns, summary.json with the residuals, and
    refuses to overwrite the folder without --force."""
    scen = write(tmp_path, BASE.replace("duration: 0.1", "duration: 0.5"))
    out = tmp_path / "out"
    r = murkit("simulate", str(scen), "--out", str(out), "--no-figures")
    assert r.returncode == 0, r.stderr
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    fields = "x y z qw qx qy qz roll pitch yaw u v w p q r".split()
    assert header == ["t"] + [f"{m}.{f}" for m in ("A", "B") for f in fields]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["name"] == "t" and summary["integrator"] == "rk4" and summary["steps"] == 50
    assert summary["max_constraint_residuals"]["position_m"] < 1e-9
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (51, 1 + 32)
    again = murkit("simulate", str(scen), "--out", str(out), "--no-figures")
    assert again.returncode == 2 and "already exists" in again.stderr
    assert murkit("simulate", str(scen), "--out", str(out), "--no-figures", "--force").returncode == 0


@pytest.mark.parametrize("label,text,key", REFUSALS[:6], ids=[r[0] for r in REFUSALS[:6]])
def test_cli_refusals_exit_2_without_traceback(tmp_path, label, text, key):
    """Through the CLI a bad scenario exits with status 2, names file and key, prints no traceback, and
    writes nothing."""
    path = write(tmp_path, text)
    out = tmp_path / "out"
    r = murkit("simulate", str(path), "--out", str(out))
    assert r.returncode == 2
    assert str(path) in r.stderr and key in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()
