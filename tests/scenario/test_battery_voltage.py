"""``battery_voltage`` in scenario files (issue 16, item 3; murkit.scenario.battery).

A module's supply voltage is a constant (V) or a time table ``[[t_s, V], ...]``; left out it is the preset's
``nominal_voltage``. Only voltage-dependent maps (``type: power-law``) use it; the source's laws ignore it and
the loader says so once; a voltage outside a map's fitted range is clamped and said once. The run's summary
and console then name the electrical energy (the map here has a current law). Checks: the values reach the
module's input as written, bad tables are refused at their key, the notes name the cause, and the CLI's
``summary.json`` holds ``electrical_J`` equal to ``V I T`` by hand for the constant command.
"""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import resources

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import load_scenario

#: A power-law map with a current law: 7.2 N 100 us beyond the 16 us forward edge (17 us reverse) at the nominal
#: 16 V, the thrust gain growing 8 %/V (exp(0.08 dv)); current 1.0 A at 100 us from neutral (edge 0), growing
#: as the square of the PWM offset; fitted (by assumption) on 12..20 V.
POWER_LAW_MODEL = """  model:
    type: power-law
    nominal_voltage_V: 16.0
    voltage_min_V: 12.0
    voltage_max_V: 20.0
    forward_gain_per_V: 0.08
    reverse_gain_per_V: 0.08
    forward_current_gain: 1.0
    forward_current_exponent: 2.0
    reverse_current_gain: 0.8
    reverse_current_exponent: 2.0
    status: assumed
    source: "test map"
"""


def power_law_preset(folder, nominal: float | None = 14.8):  # type: ignore[no-untyped-def]
    """The sphere-thruster preset with its static map replaced by POWER_LAW_MODEL (and its nominal voltage)."""
    text = (resources.files("murkit.params") / "presets" / "sphere-thruster.yaml").read_text()
    head, rest = text.split("  model:\n", 1)
    tail = rest[rest.index("  pwm_min_us:") :]
    text = head + POWER_LAW_MODEL + tail
    lines = [ln for ln in text.splitlines() if not ln.startswith("nominal_voltage:")]
    if nominal is not None:
        lines.insert(
            lines.index("thrusters:"),
            f'nominal_voltage: {{value: {nominal}, status: assumed, source: "test"}}',
        )
    path = folder / "pl.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def scenario(
    folder, battery: str = "", preset: str | None = None, pwm: str = "[1700]", duration: float = 0.5
):  # type: ignore[no-untyped-def]
    preset = preset or str(power_law_preset(folder))
    line = f", battery_voltage: {battery}" if battery else ""
    text = (
        "murkit: 1\nname: v\nmodules:\n"
        f"  A: {{preset: {preset}{line}}}\n"
        f"inputs:\n  A: {{pwm: {pwm}}}\n"
        f"simulation: {{duration: {duration}, dt: 0.01}}\n"
    )
    path = folder / "s.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_constant_and_table_reach_the_module_input(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A constant is one voltage; a table its times and voltages as written (the sag of the issue)."""
    sc = load_scenario(scenario(tmp_path, "13.5"))
    assert sc.inputs["A"].voltage_values.tolist() == [13.5] and sc.inputs["A"].voltage_times is None
    assert sc.notes == ()
    sc = load_scenario(scenario(tmp_path, "[[0, 16.8], [60, 15.0], [120, 13.2]]"))
    assert sc.inputs["A"].voltage_times.tolist() == [0.0, 60.0, 120.0]
    assert sc.inputs["A"].voltage_values.tolist() == [16.8, 15.0, 13.2]
    assert sc.inputs["A"].voltage_rows(np.array([30.0, 200.0])).tolist() == pytest.approx([15.9, 13.2])


def test_default_is_the_presets_nominal_voltage(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Left out: the preset's nominal_voltage; a preset without one runs at the map's nominal (no input)."""
    sc = load_scenario(scenario(tmp_path))
    assert sc.inputs["A"].voltage_values.tolist() == [14.8]
    path = scenario(tmp_path, preset=str(power_law_preset(tmp_path, nominal=None)))
    assert load_scenario(path).inputs["A"].voltage_values is None


@pytest.mark.parametrize(
    ("battery", "needle"),
    [
        ("-12", "greater than 0"),
        ("2000", "less than or equal to 1000"),
        ("[[0, 16], [0, 15]]", "strictly increasing"),
        ("[[5, 16], [1, 15]]", "strictly increasing"),
        ("[[0, 16], [1, -3]]", "(0, 1000]"),
        ("[[0, 16, 3]]", "[t_s, V] (2 numbers)"),
        ("[[0, 16], [1, 15.0e3]]", "(0, 1000]"),
    ],
)
def test_bad_voltages_are_refused_at_their_key(tmp_path, battery, needle) -> None:  # type: ignore[no-untyped-def]
    """Negative, absurd (a unit mistake: mV) or unordered voltages are refused naming the key."""
    with pytest.raises(ScenarioError) as err:
        load_scenario(scenario(tmp_path, battery))
    assert "modules.A.battery_voltage" in str(err.value) and needle in str(err.value), str(err.value)


def test_notes_say_ignored_and_clamped_once(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The source's static map has no voltage dependence: a battery voltage is ignored, said once; a voltage
    beyond the map's fitted 12..20 V is clamped to 20 V, said once with both numbers."""
    sc = load_scenario(scenario(tmp_path, "14.0", preset="sphere-thruster"))
    assert len(sc.notes) == 1 and "no voltage dependence" in sc.notes[0] and "ignored" in sc.notes[0]
    sc = load_scenario(scenario(tmp_path, "[[0, 25.2], [10, 16.0]]"))
    assert len(sc.notes) == 1
    assert "25.2 V" in sc.notes[0] and "12..20 V" in sc.notes[0] and "evaluated at 20 V" in sc.notes[0]


def test_cli_summary_and_console_name_the_electrical_energy(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``murkit simulate``: summary.json's energy has electrical_J = V I T (hand integral for the constant
    1700 us at 15 V: I = 1.0 (200 / 100)^2 A, its gain independent of voltage), and the console's energy line names
    it; a voltage note goes to the console and the summary."""
    path = scenario(tmp_path, "15.0", duration=0.5)
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "murkit.cli", "simulate", str(path), "--out", str(out), "--no-figures"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    current = 1.0 * (200.0 / 100.0) ** 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["energy"]["electrical_J"] == pytest.approx(15.0 * current * 0.5, rel=1e-12)
    assert summary["energy"]["per_module"]["A"]["electrical_J"] == summary["energy"]["electrical_J"]
    assert "electrical (battery)" in r.stdout
