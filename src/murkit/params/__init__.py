"""Frozen, validated parameter dataclasses and the shipped presets (spec 06, 07)."""

from murkit.params.preset import (
    SHIPPED_PRESETS,
    Port,
    Preset,
    PresetSummary,
    Provenance,
    list_presets,
    load_preset,
    preset_from_dict,
    template_path,
)
from murkit.params.vehicle import Environment, ModuleParams

__all__ = [
    "SHIPPED_PRESETS",
    "Environment",
    "ModuleParams",
    "Port",
    "Preset",
    "PresetSummary",
    "Provenance",
    "list_presets",
    "load_preset",
    "preset_from_dict",
    "template_path",
]
