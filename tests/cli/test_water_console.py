"""What ``murkit simulate`` says about water with a surface and a floor (issue 18, item 4).

References: the issue's buoyant BlueROV (bluerov-tank, about 1 N buoyant) rising to the surface must be
reported in summary.json and on the console; without a surface it rises above z = 0 as before and a warning
says so; grounding is reported there and on the console, and the run ends failed with a ``grounded`` fault
(murkit models no floor contact).
"""

from __future__ import annotations

import json
from pathlib import Path

from cli_helpers import murkit

RISING = """murkit: 1
name: rising
environment: {{{env}}}
modules:
  rov: {{preset: bluerov-tank, position: [0.0, 0.0, {z0}]}}
simulation: {{duration: {duration}, dt: 0.01}}
"""
"""One BlueROV starting at depth z0, nothing driving it."""


def _file(tmp_path: Path, env: str, z0: float = 0.3, duration: float = 8.0) -> Path:
    path = tmp_path / "rising.yaml"
    path.write_text(RISING.format(env=env, z0=z0, duration=duration), encoding="utf-8")
    return path


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


def test_simulate_reports_a_breach_in_the_summary_and_on_the_console(tmp_path: Path) -> None:
    """The buoyant BlueROV rises 0.3 m to the surface: a breach event, printed."""
    out = tmp_path / "out"
    run = murkit("simulate", str(_file(tmp_path, "surface_z: 0.0")), "--out", str(out), "--no-figures")
    assert run.returncode == 0, run.stderr
    assert "'rov' breached the surface" in run.stdout
    events = [e for e in _summary(out)["events"] if e["type"] == "breach"]
    assert events and events[0]["module"] == "rov" and events[0]["surface_z"] == 0.0


def test_simulate_without_a_surface_warns_when_a_module_rises_above_z0(tmp_path: Path) -> None:
    """No surface set: today's buoyancy, and a warning that the module is above z = 0."""
    out = tmp_path / "out"
    run = murkit("simulate", str(_file(tmp_path, "rho: 1000.0")), "--out", str(out), "--no-figures")
    assert run.returncode == 0, run.stderr
    assert "warning: 'rov' rose wholly above z = 0 m" in run.stdout
    summary = _summary(out)
    assert summary["water_warnings"][0]["module"] == "rov" and "note" in summary["water_warnings"][0]
    assert not any(e["type"] == "breach" for e in summary["events"])


def test_simulate_reports_grounding_and_stops(tmp_path: Path) -> None:
    """A BlueROV made 3.6 kg heavy sinks onto a floor 0.17 m below its hull: the run fails with a grounded
    fault, printed and in the summary, with one ground event."""
    text = RISING.format(env="surface_z: 0.0, floor_z: 1.2", z0=1.0, duration=8.0).replace(
        "preset: bluerov-tank,", "preset: bluerov-tank, overrides: {mass: 15.0},"
    )
    path = tmp_path / "heavy.yaml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    run = murkit("simulate", str(path), "--out", str(out), "--no-figures")
    assert run.returncode == 1
    assert "reached the sea floor" in run.stdout and "sea floor" in run.stderr
    summary = _summary(out)
    assert summary["fault"]["kind"] == "grounded" and summary["fault"]["module"] == "rov"
    assert [e["type"] for e in summary["events"]].count("ground") == 1
