"""Helpers of the preset tests: a minimal valid preset file (imported by name: unique module, not conftest)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML

#: A small, valid preset in the file format of :mod:`murkit.params.preset` (numbers chosen by hand).
MINIMAL_PRESET_YAML = """\
murkit: 1
name: unit-test-vehicle
description: a hand-made preset for the loader tests
configuration: passive
water: fresh
sources: ["hand-made for the tests"]
mass: {value: 10.0, status: measured, source: "test"}
inertia: {value: [0.1, 0.2, 0.3], status: measured, source: "test"}
added_mass: {value: [1.0, 2.0, 3.0, 0.01, 0.02, 0.03], status: measured, source: "test"}
linear_damping: {value: [4.0, 5.0, 6.0, 0.04, 0.05, 0.06], status: measured, source: "test"}
quadratic_damping: {value: [7.0, 8.0, 9.0, 0.07, 0.08, 0.09], status: measured, source: "test"}
r_b: {value: [0.0, 0.0, -0.05], status: assumed, source: "test"}
buoyancy: {neutral: true, status: assumed, source: "test"}
"""


def minimal_preset() -> dict[str, Any]:
    """The minimal preset as a fresh dict (callers may mutate it)."""
    data: dict[str, Any] = YAML(typ="safe", pure=True).load(MINIMAL_PRESET_YAML)
    return copy.deepcopy(data)


PresetWriter = Callable[[dict[str, Any]], Path]
