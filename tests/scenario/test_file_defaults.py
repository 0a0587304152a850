"""File-format defaults equal the defaults of the dataclasses the sections become (issue 14).

Reference: the dataclasses are the one definition of each default (``SimOptions``, ``ConstraintOptions``,
``Environment``, ...); a key left out of a file must give exactly the object built with no arguments. Each
test loads a file that leaves every optional key of one section out and compares the result field by field
with the dataclass's own default.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from murkit.formats.schema import dataclass_defaults
from murkit.params.vehicle import Environment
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
        "codegen", "residual_bound", "constraint_form", "orientation", "uk_method",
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
