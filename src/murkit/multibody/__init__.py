"""Morphologies of rigidly connected modules and their constrained dynamics (spec 02)."""

from murkit.multibody.morphology import Connection, Module, Morphology, connection_from_poses

__all__ = ["Connection", "Module", "Morphology", "connection_from_poses"]
