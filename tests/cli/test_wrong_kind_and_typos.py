"""A file given to the wrong command names the right one; a typo of a key gets "did you mean" (issue 19, item 6).

Before: a docking scenario given to ``murkit simulate`` said only "key 'modules': required key is missing (9
more problem(s))", and ``duration`` misspelt said "key 'simulation.duration': required key is missing".
"""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import EXAMPLES, murkit, short_case_a

from murkit.errors import ScenarioError
from murkit.formats.schema_errors import did_you_mean, known_keys
from murkit.scenario.morphology import load_scenario
from murkit.scenario.morphology_schema import ScenarioSpec


def refused(proc, *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in proc.stderr, proc.stderr


def test_docking_scenario_given_to_simulate(tmp_path: Path) -> None:
    proc = murkit("simulate", str(EXAMPLES / "docking-p7.yaml"), "--out", str(tmp_path / "out"))
    refused(proc, "docking-p7.yaml", "this is a docking scenario", "murkit dock")
    assert "required key is missing" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_morphology_scenario_given_to_dock(tmp_path: Path) -> None:
    proc = murkit("dock", str(EXAMPLES / "case-a.yaml"), "--out", str(tmp_path / "out"))
    refused(proc, "case-a.yaml", "this is a morphology scenario", "murkit simulate")
    assert not (tmp_path / "out").exists()


def test_docking_scenario_given_to_export(tmp_path: Path) -> None:
    proc = murkit("export", "urdf", str(EXAMPLES / "docking-p7.yaml"), "-o", str(tmp_path / "m.urdf"))
    refused(proc, "this is a docking scenario", "murkit dock")
    assert not (tmp_path / "m.urdf").exists()


def test_docking_scenario_given_to_sweep(tmp_path: Path) -> None:
    proc = murkit(
        "sweep", str(EXAMPLES / "docking-p7.yaml"), "--samples", "2", "--out", str(tmp_path / "out")
    )
    refused(proc, "docking-p7.yaml", "this is a docking scenario", "murkit dock")
    assert "required key is missing" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_a_broken_file_of_the_right_kind_keeps_its_own_message(tmp_path: Path) -> None:
    """A morphology scenario with a wrong value is not called another kind: the schema's message stays."""
    path = short_case_a(tmp_path)
    path.write_text(path.read_text().replace("integrator: rk4", "integrator: rk5"))
    proc = murkit("simulate", str(path), "--out", str(tmp_path / "out"))
    refused(proc, "simulation.integrator")
    assert "this is a" not in proc.stderr


@pytest.mark.parametrize(
    ("old", "new", "key", "suggestion"),
    [
        ("duration:", "durration:", "simulation.durration", "duration"),
        ("preset: test-module, position: [0, 0, 0]", "presett: test-module, position: [0, 0, 0]",
         "modules.A.presett", "preset"),
        ("simulation:", "simulaton:", "simulaton", "simulation"),
    ],
)  # fmt: skip
def test_typo_of_a_key_gets_did_you_mean(
    tmp_path: Path, old: str, new: str, key: str, suggestion: str
) -> None:
    """The unknown key is reported (not the key it makes look missing), with the known key it is close to."""
    path = short_case_a(tmp_path)
    path.write_text(path.read_text().replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key
    assert f"did you mean '{suggestion}'?" in info.value.message


def test_typo_through_the_command_line(tmp_path: Path) -> None:
    path = short_case_a(tmp_path)
    path.write_text(path.read_text().replace("duration:", "durration:"))
    refused(murkit("simulate", str(path)), "simulation.durration", "did you mean 'duration'?")


def test_a_key_far_from_every_known_one_gets_no_guess(tmp_path: Path) -> None:
    path = short_case_a(tmp_path, extra="zebra: 1\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == "zebra" and "did you mean" not in info.value.message


def test_known_keys_follow_the_location() -> None:
    """The keys offered are those of the mapping the unknown key sits in."""
    assert "duration" in known_keys(ScenarioSpec, ("simulation", "durration"))
    assert "preset" in known_keys(ScenarioSpec, ("modules", "A", "presett"))
    assert "duration" not in known_keys(ScenarioSpec, ("modules", "A", "presett"))
    assert did_you_mean("durration", ["duration", "dt"]) == "duration"
    assert did_you_mean("zebra", ["duration", "dt"]) is None
