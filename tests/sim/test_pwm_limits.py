"""PWM commands and the thrusters' range ``[pwm_min_us, pwm_max_us]`` (the preset's; 1100..1900 us for the
BlueROV2 T200 presets, spec 07): the thrust maps are fitted only there, so a scenario file's values outside are
refused at their key, and commands a controller sets while the run goes are clamped as the ESC clamps them.

Reference: saturation is a clamp, so a command beyond the range must produce exactly the motion of the command
at the range's end."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.errors import ScenarioError
from murkit.multibody import Module, Morphology
from murkit.params.preset import load_preset
from murkit.scenario.morphology import scenario_from_dict
from murkit.sim import ModuleInput, SimOptions, Simulation


def _doc(pwm) -> dict:
    return {
        "murkit": 1,
        "name": "pwm",
        "modules": {"A": {"preset": "bluerov-tank", "position": [0, 0, 0]}},
        "inputs": {"A": {"pwm": pwm}},
        "simulation": {"duration": 1.0, "dt": 0.01},
    }


@pytest.mark.parametrize(
    ("pwm", "key"),
    [
        ([1500, 1500, 1950, 1500, 1500, 1500], "inputs.A.pwm[2]"),
        ([1500, 1500, 1500, 1500, 1500, 1099.5], "inputs.A.pwm[5]"),
        (
            {"table": [[0, *[1500] * 6], [0.5, 1500, 1050, 1500, 1500, 1500, 1500]]},
            "inputs.A.pwm.table[1][2]",
        ),
    ],
)
def test_file_values_outside_the_thruster_range_are_refused_at_their_key(pwm, key) -> None:
    """1950 and 1050 us (inside the old blanket [1000, 2000]) and 1099.5 us lie outside 1100..1900 us."""
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_doc(pwm), file="pwm.yaml")
    assert info.value.key == key and "1100..1900 us" in info.value.message


def test_the_range_ends_are_accepted() -> None:
    """1100 and 1900 us are inside (closed interval)."""
    sc = scenario_from_dict(_doc([1100, 1900, 1100, 1900, 1500, 1500]), file="pwm.yaml")
    assert "A" in sc.inputs


def _single() -> tuple[Morphology, np.ndarray]:
    p = load_preset("bluerov-tank")
    mor = Morphology(modules=(Module(name="A", params=p.params, thrusters=p.thrusters),))
    return mor, np.array([state_vector((0, 0, 0))])


def test_api_inputs_outside_the_range_are_refused() -> None:
    """A ModuleInput given to Simulation directly is checked like a file's."""
    mor, X = _single()
    with pytest.raises(ScenarioError, match=r"1100\.\.1900 us"):
        Simulation(
            mor, X, inputs={"A": ModuleInput(pwm_values=np.array([[1500, 1500, 1500, 1500, 2000, 1500]]))}
        )


def test_controller_commands_are_clamped_like_the_esc() -> None:
    """A 20 Hz controller commanding 2100 and 900 us moves the vehicle exactly as one commanding 1900 and
    1100 us (reference above), and every clamped command is counted."""

    def commanding(high: float, low: float):
        def controller(t, sim):
            sim.set_pwm("A", [high, high, low, low, high, 1500])

        return controller

    runs = {}
    for high, low in ((2100.0, 900.0), (1900.0, 1100.0)):
        mor, X = _single()
        sim = Simulation(mor, X, options=SimOptions(dt=0.01, codegen="never"))
        sim.set_controller(commanding(high, low), period=0.05)
        sim.run_until(1.0)
        runs[high] = sim
    np.testing.assert_array_equal(runs[2100.0].X, runs[1900.0].X)
    calls = 20  # t = 0, 0.05, ..., 0.95
    assert runs[2100.0].pwm_saturations == {"A": 5 * calls}
    assert runs[1900.0].pwm_saturations == {"A": 0}
