"""File-format defaults equal the defaults of the dataclasses the sections become (issue 14).

Reference: the dataclasses are the one definition of each default (``SimOptions``, ``ConstraintOptions``,
``Environment``, ...); a key left out of a file must give exactly the object built with no arguments. Each
test loads a file that leaves every optional key of one section out and compares the result field by field
with the dataclass's own default.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from murkit.assembly.controller import ControllerConfig
from murkit.assembly.lqr import Gains
from murkit.docking.setup import BlueRovPlantOptions, DmpcSettings, DockingScenario, VehicleSpec
from murkit.formats.schema import dataclass_defaults
from murkit.params.vehicle import Environment
from murkit.scenario.control_sections import YAW_RATE_DEG, control_from_scenario
from murkit.scenario.docking import docking_scenario_from_dict
from murkit.scenario.morphology import load_scenario
from murkit.scenario.morphology_schema import SimulationSpec
from murkit.sim.simulation import SimOptions
from murkit.sim.system import ConstraintOptions

MINIMAL = """murkit: 1
name: t
modules:
  A: {preset: test-module}
simulation: {duration: 1.0}
"""
"""A scenario with only the required keys: every ``simulation:`` and ``environment:`` option at its default."""
EPS = float(np.finfo(float).eps)


@pytest.fixture
def minimal(tmp_path: Path) -> Path:
    path = tmp_path / "minimal.yaml"
    path.write_text(MINIMAL, encoding="utf-8")
    return path


def test_simulation_defaults_are_the_sim_options(minimal: Path) -> None:
    """Every option of ``simulation:`` left out gives SimOptions() exactly (all 15 fields, constraints too)."""
    assert load_scenario(minimal).options == SimOptions()


@pytest.mark.parametrize(
    ("key", "cls", "field"),
    [
        ("dt", SimOptions, "dt"),
        ("integrator", SimOptions, "integrator"),
        ("rtol", SimOptions, "rtol"),
        ("atol", SimOptions, "atol"),
        ("drift", SimOptions, "drift"),
        ("baumgarte", SimOptions, "baumgarte"),
        ("output_every", SimOptions, "output_every"),
        ("project_every", SimOptions, "project_every"),
        ("backend", SimOptions, "backend"),
        ("codegen", SimOptions, "codegen"),
        ("output_format", SimOptions, "output_format"),
        ("residual_bound", SimOptions, "residual_bound"),
        ("constraint_form", ConstraintOptions, "form"),
        ("orientation", ConstraintOptions, "orientation"),
        ("uk_method", ConstraintOptions, "method"),
    ],
)
def test_each_simulation_key_default(key: str, cls: type, field: str) -> None:
    """Each default of the ``simulation:`` schema equals the dataclass field it fills (lists as tuples)."""
    default = SimulationSpec(duration=1.0).model_dump()[key]
    expected = dataclass_defaults(cls)[field]
    assert (tuple(default) if isinstance(default, list) else default) == expected


def test_every_optional_simulation_key_is_covered() -> None:
    """The keys above are all the optional keys of ``simulation:`` (a new key must get its default checked)."""
    optional = {name for name, f in SimulationSpec.model_fields.items() if not f.is_required()}
    assert optional == {
        "dt", "integrator", "rtol", "atol", "drift", "baumgarte", "output_every", "project_every", "backend",
        "codegen", "residual_bound", "constraint_form", "orientation", "uk_method", "output_format",
    }  # fmt: skip


def test_environment_defaults_are_the_environment(minimal: Path) -> None:
    """``environment:`` left out gives Environment(): g, rho and a zero current."""
    env, default = load_scenario(minimal).env, Environment()
    assert (env.g, env.rho) == (default.g, default.rho)
    np.testing.assert_array_equal(env.current_n, default.current_n)


def test_dataclass_defaults_calls_factories_and_skips_required() -> None:
    """A default_factory is called (a fresh value); a field without a default is not listed."""

    @dataclasses.dataclass
    class Example:
        required: int
        plain: float = 2.0
        made: list[int] = dataclasses.field(default_factory=lambda: [1, 2])

    assert dataclass_defaults(Example) == {"plain": 2.0, "made": [1, 2]}
    assert dataclass_defaults(Example)["made"] is not dataclass_defaults(Example)["made"]
    with pytest.raises(TypeError):
        dataclass_defaults(int)


# --- controller: and faults: (murkit.scenario.control_sections) ----------------------------------------------

CONTROLLED = """murkit: 1
name: t
modules:
  V: {preset: bluerov-tank}
simulation: {duration: 1.0, dt: 0.01}
controller: {type: lqr}
"""
"""A controlled BlueROV with only the required controller key: every other controller setting at its default."""


def test_controller_defaults_are_the_controller_config(tmp_path: Path) -> None:
    """``controller: {type: lqr}`` gives ControllerConfig() exactly, but for the heading rate: the file format
    documents 10 deg/s (docs/scenario-reference.md), the API's default is 0.2 rad/s."""
    path = tmp_path / "controlled.yaml"
    path.write_text(CONTROLLED, encoding="utf-8")
    config, faults = control_from_scenario(load_scenario(path))
    assert faults == ()
    expected = dataclasses.replace(ControllerConfig(), yaw_rate=float(np.radians(YAW_RATE_DEG)))
    assert config == expected
    assert YAW_RATE_DEG == 10.0


def test_gains_keys_default_to_the_gains(tmp_path: Path) -> None:
    """A ``gains:`` mapping with one key keeps the other Bryson scales at Gains()' defaults (via degrees)."""
    path = tmp_path / "gains.yaml"
    path.write_text(
        CONTROLLED.replace("{type: lqr}", "{type: lqr, gains: {position: 0.2}}"), encoding="utf-8"
    )
    config, _ = control_from_scenario(load_scenario(path))
    assert config is not None
    default = Gains()
    assert config.gains.position == 0.2
    for name in ("velocity", "integral_time", "effort"):
        assert getattr(config.gains, name) == getattr(default, name), name
    for name in ("attitude", "rate"):  # written in degrees, so one rounding each way (a few ulp)
        assert getattr(config.gains, name) == pytest.approx(getattr(default, name), rel=4 * EPS), name


# --- docking scenario files (murkit.scenario.docking) --------------------------------------------------------

DOCKING = {
    "murkit": 1,
    "name": "d",
    "vehicles": {
        "v1": {"model": {"M_diag": [10, 10, 1], "D_diag": [30, 30, 1], "u_max": [5, 5, 1.5]},
               "initial": {"position": [0.0, 0.0], "yaw": 0.0}},
    },
    "controller": {"dt": 0.05, "horizon": 30, "rounds": 15, "kappa": 30.0, "gamma": 2.0,
                   "weights": {"P": [15, 15, 15], "W": [10, 10, 10], "R": [10, 10, 10]}},
    "simulation": {"samples": 10},
}  # fmt: skip
"""A docking scenario with only the required keys (the Table P7 tuning has no file default)."""

REQUIRED_TUNING = ("dt", "horizon", "rounds", "kappa", "gamma")


def test_docking_controller_defaults_are_the_dmpc_settings() -> None:
    """The optional ``controller:`` keys left out give DmpcSettings' defaults (solver, tableau, margins, ...)."""
    settings = docking_scenario_from_dict(copy.deepcopy(DOCKING)).controller
    default = DmpcSettings()
    for f in dataclasses.fields(DmpcSettings):
        if f.name not in REQUIRED_TUNING:
            assert getattr(settings, f.name) == getattr(default, f.name), f.name


def test_docking_run_and_vehicle_defaults() -> None:
    """Run keys, the vehicle's dock point and size, and the BlueROV plant take their dataclasses' defaults."""
    doc = copy.deepcopy(DOCKING)
    doc["simulation"].update(plant="bluerov-6dof", bluerov={"gains": {}})
    scenario = docking_scenario_from_dict(doc)
    default = dataclass_defaults(DockingScenario)
    for name in ("plant_substeps", "stop_at_capture"):
        assert getattr(scenario, name) == default[name], name
    assert scenario.bluerov == BlueRovPlantOptions()
    vehicle, defaults = scenario.vehicles[0], dataclass_defaults(VehicleSpec)
    np.testing.assert_array_equal(vehicle.dock_point, defaults["dock_point"])
    np.testing.assert_array_equal(vehicle.size, defaults["size"])
    assert docking_scenario_from_dict(copy.deepcopy(DOCKING)).plant == default["plant"]
