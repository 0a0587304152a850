"""Models out: URDF and SDF (Gazebo) of a morphology scenario or a preset.

Entry points: :func:`write_urdf` and :func:`write_sdf` (imported on first use), :func:`load_tree` (the
morphology as a tree of links) and :func:`composite_inertia` (mass, CoM and inertia of the welded assembly).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from murkit.export.model import ModelTree, composite_inertia, load_tree
    from murkit.export.sdf import write_sdf
    from murkit.export.urdf import write_urdf

_EXPORTS: dict[str, str] = {
    "ModelTree": "murkit.export.model",
    "composite_inertia": "murkit.export.model",
    "load_tree": "murkit.export.model",
    "write_sdf": "murkit.export.sdf",
    "write_urdf": "murkit.export.urdf",
}

__all__ = ["ModelTree", "composite_inertia", "load_tree", "write_sdf", "write_urdf"]


def __getattr__(name: str) -> Any:
    """Import the public names lazily (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'murkit.export' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
