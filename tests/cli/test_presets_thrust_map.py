"""``murkit presets NAME --thrust-map [--voltage V] [--plot FILE]`` (wired to ``thrust_map_table``).

The CSV on stdout is the API's table (1100..1900 us in 4 us steps) for each thrust model of the preset; a
voltage outside a power-law map's fitted range, or given to a model without voltage dependence, is said on
stderr; ``--plot`` writes a figure and refuses to overwrite a file.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import murkit

from murkit.params.preset import load_preset, template_path
from murkit.propulsion import thrust_map_table

ROUND_TRIP = 1e-5
"""Relative: the CSV prints six significant digits."""


def table(text: str) -> tuple[np.ndarray, np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["pwm_us", "thrust_N"]
    data = np.array(rows[1:], dtype=float)
    return data[:, 0], data[:, 1]


def power_law_preset(folder: Path) -> Path:
    """sphere-thruster with a power-law map fitted on 12..20 V (nominal 16 V)."""
    text = load_preset("sphere-thruster").source_file
    assert text is not None
    src = Path(text).read_text(encoding="utf-8")
    start = src.index("    type: pwm-static")
    end = src.index("    status: measured", start)
    model = (
        "    type: power-law\n    nominal_voltage_V: 16.0\n    voltage_min_V: 12.0\n    voltage_max_V: 20.0\n"
        "    forward_gain_per_V: 0.2\n"
    )
    path = folder / "power-law-thruster.yaml"
    path.write_text(src[:start] + model + src[end:], encoding="utf-8")
    return path


def test_csv_is_the_api_table() -> None:
    proc = murkit("presets", "sphere-thruster", "--thrust-map")
    assert proc.returncode == 0, proc.stderr
    pwm, thrust = table(proc.stdout)
    ref_pwm, ref_thrust, _ = thrust_map_table(load_preset("sphere-thruster").thrusters[0].model)
    np.testing.assert_array_equal(pwm, ref_pwm)
    assert pwm[0] == 1100.0 and pwm[-1] == 1900.0 and np.all(np.diff(pwm) == 4.0)
    np.testing.assert_allclose(thrust, ref_thrust, rtol=ROUND_TRIP, atol=1e-9)
    assert proc.stderr == ""


def test_voltage_outside_the_fitted_range_is_noted(tmp_path: Path) -> None:
    preset = power_law_preset(tmp_path)
    inside = murkit("presets", str(preset), "--thrust-map", "--voltage", "14")
    outside = murkit("presets", str(preset), "--thrust-map", "--voltage", "25")
    assert inside.returncode == 0 and outside.returncode == 0, outside.stderr
    assert inside.stderr == ""
    assert "12..20 V" in outside.stderr and "20 V" in outside.stderr
    model = load_preset(preset).thrusters[0].model
    _, ref, _ = thrust_map_table(model, voltage_V=20.0)  # clamped to the fitted range
    np.testing.assert_allclose(table(outside.stdout)[1], ref, rtol=ROUND_TRIP, atol=1e-9)
    assert not np.allclose(table(inside.stdout)[1], ref)


def test_voltage_given_to_a_model_without_voltage_dependence() -> None:
    proc = murkit("presets", "bluerov-tank", "--thrust-map", "--voltage", "16")
    assert proc.returncode == 0, proc.stderr
    assert "no voltage dependence" in proc.stderr
    table(proc.stdout)  # one model for the six thrusters: one plain table


def test_plot_written_and_never_overwritten(tmp_path: Path) -> None:
    figure = tmp_path / "map.png"
    proc = murkit("presets", "sphere-thruster", "--thrust-map", "--plot", str(figure))
    assert proc.returncode == 0, proc.stderr
    assert figure.read_bytes().startswith(b"\x89PNG")
    figure.write_bytes(b"mine")
    again = murkit("presets", "sphere-thruster", "--thrust-map", "--plot", str(figure))
    assert again.returncode == 2 and "map.png" in again.stderr and "Traceback" not in again.stderr
    assert again.stdout == ""  # refused before the table is printed
    assert figure.read_bytes() == b"mine"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["sphere-thruster", "--voltage", "16"], "--thrust-map"),
        (["sphere-thruster", "--plot", "x.png"], "--thrust-map"),
        (["--thrust-map"], "NAME"),
        (["sphere-hull", "--thrust-map"], "no thrusters"),
        (["sphere-thruster", "--thrust-map", "--voltage", "-3"], "--voltage"),
        (["sphere-thruster", "--thrust-map", "--plot", "x.txt"], "--plot"),
    ],
)
def test_refusals_exit_2(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = murkit("presets", *args, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle in proc.stderr, proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_template_is_still_shown_in_full() -> None:
    """Without --thrust-map the command is unchanged."""
    proc = murkit("presets", str(template_path()))
    assert proc.returncode == 0 and "thrusters" in proc.stdout, proc.stderr
