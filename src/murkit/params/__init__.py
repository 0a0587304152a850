"""Frozen, validated parameter dataclasses and the shipped presets (spec 06, 07)."""

from murkit.params.vehicle import Environment, ModuleParams

__all__ = ["Environment", "ModuleParams"]
