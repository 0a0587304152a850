"""A weld is made only between modules that touch (issue 15, item 6).

A ``connect`` event welds two modules at their relative pose of that moment. Measured on 499f2c6: a weld
between two BlueROVs 500 m apart was made without a word, and the pair then flew as one rigid body half a
kilometre long. A physical weld (a docking latch, a bracket) needs the two hulls in contact, so a connect is
refused when the gap between the modules' hulls, measured conservatively between their bounding spheres
(radius half the hull box's diagonal, so touching boxes always pass), exceeds :data:`WELD_REACH`; and when the
given weld point lies farther than that from either hull's bounding sphere.
"""

from __future__ import annotations

import numpy as np

from murkit.errors import ScenarioError

WELD_REACH = 0.10
"""Largest gap between two hulls' bounding spheres that a weld may bridge, m (a latch's capture range)."""


def check_weld_reach(
    a: str, b: str, p_a: np.ndarray, p_b: np.ndarray, size_a: np.ndarray, size_b: np.ndarray,
    point_n: np.ndarray, *, t: float,
) -> None:  # fmt: skip
    """Refuse a weld between modules that do not touch (module docstring).

    Parameters
    ----------
    a, b : module names
    p_a, p_b : (3,) positions of the two modules in {n}, m
    size_a, size_b : (3,) hull boxes (length, width, height), m
    point_n : (3,) the weld's common point in {n}, m
    t : time of the connect, s

    Raises
    ------
    ScenarioError
        Naming the two modules, the gap and the bound (key ``events``).
    """
    r_a = 0.5 * float(np.linalg.norm(size_a))
    r_b = 0.5 * float(np.linalg.norm(size_b))
    gap = float(np.linalg.norm(np.asarray(p_b) - np.asarray(p_a))) - r_a - r_b
    if gap > WELD_REACH:
        raise ScenarioError(
            f"connect {a} {b} at t = {t:.6g} s: the modules are {gap:.3g} m apart (gap between their hulls' "
            f"bounding spheres, radii {r_a:.3g} m and {r_b:.3g} m); a weld needs them in contact (gap at most "
            f"{WELD_REACH:g} m). Move the event to when they touch, or bring them together first",
            key="events",
        )
    for name, p, r in ((a, p_a, r_a), (b, p_b, r_b)):
        off = float(np.linalg.norm(np.asarray(point_n) - np.asarray(p))) - r
        if off > WELD_REACH:
            raise ScenarioError(
                f"connect {a} {b} at t = {t:.6g} s: the weld point {np.round(np.asarray(point_n), 6).tolist()} m "
                f"is {off:.3g} m outside module '{name}' (bounding sphere of radius {r:.3g} m); a weld point lies "
                f"on or within both hulls",
                key="events",
            )
