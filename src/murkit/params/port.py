"""Docking ports of a module: named points with an outward normal in the body frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, slots=True)
class Port:
    """A named docking port of a module.

    Attributes
    ----------
    name : str
        Port name (used by scenario connections ``ports: [A's, B's]``).
    position : (3,) array
        Port point in {b} (origin at the CoM), m.
    normal : (3,) array
        Outward unit normal in {b}.
    """

    name: str
    position: np.ndarray
    normal: np.ndarray
