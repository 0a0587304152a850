"""Frozen, validated parameter dataclasses (spec 06, 07); the preset files are read by :mod:`.preset`.

The package itself holds the core's parameter types only (:class:`ModuleParams`, :class:`Environment`,
:class:`Port`), so importing it loads neither pydantic nor the YAML reader; the preset loader
(:func:`murkit.params.preset.load_preset`, ``Module.from_preset``) is imported where a file is read.
"""

from murkit.params.port import Port
from murkit.params.vehicle import Environment, ModuleParams

__all__ = ["Environment", "ModuleParams", "Port"]
