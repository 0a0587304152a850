"""Morphologies of rigidly connected modules and their constrained dynamics (spec 02)."""

from murkit.multibody.assemble import initial_state, module_from_preset, weld_at_ports
from murkit.multibody.morphology import Connection, Module, Morphology, connection_from_poses

__all__ = [
    "Connection",
    "Module",
    "Morphology",
    "connection_from_poses",
    "initial_state",
    "module_from_preset",
    "weld_at_ports",
]
