"""The breach latch of :class:`murkit.sim.water.WaterWatch`, evaluated per chunk, against the step-by-step rule.

Reference: the rule of issue 18 item 4 written out one step at a time (the loop the watch ran before issue 17
vectorised it): a module's breaching flag is ``b_j = (b_{j-1} | above_j) & ~rearmed_j``, and a breach event
starts at step j where ``above_j & ~b_{j-1}``. Random depth sequences of three hulls crossing the surface and
the re-arm depth, cut into chunks at random places, must give the same events (times, modules, depths) and
flags.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from murkit.multibody import Module, Morphology
from murkit.params.preset import load_preset
from murkit.params.vehicle import Environment
from murkit.sim.water import REARM_DEPTH_M, WaterWatch


def step_by_step(
    watch: WaterWatch, top: np.ndarray, probe: np.ndarray, s0: int, dt: float, flags: np.ndarray
) -> tuple[list[tuple[float, str, float]], np.ndarray]:
    """The reference rule, one step at a time."""
    events = []
    s = watch.surface_z
    for j in range(top.shape[0]):
        above = probe[j] < s
        for i in np.flatnonzero(above & ~flags):
            events.append(((s0 + j + 1) * dt, watch.names[i], float(probe[j, i])))
        flags = (flags | above) & ~(top[j] > s + REARM_DEPTH_M)
    return events, flags


def _watch(modelled: bool) -> WaterWatch:
    preset = load_preset("test-module")
    mods = tuple(Module.from_preset(preset, f"m{i}") for i in range(3))
    return WaterWatch(Morphology(modules=mods), Environment(surface_z=0.0) if modelled else Environment())


@pytest.mark.parametrize("modelled", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_chunked_latch_equals_the_step_by_step_rule(modelled: bool, seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = 400
    # tops wandering across the surface and the re-arm depth (cm per step), bottoms of flat hulls 5 cm deeper
    top = np.cumsum(rng.normal(scale=0.02, size=(k, 3)), axis=0) + rng.uniform(-0.1, 0.1, size=3)
    probe = top if modelled else top + 0.05
    watch = _watch(modelled)
    ref_flags = np.zeros(3, dtype=bool)
    got: list[dict[str, Any]] = []
    ref: list[tuple[float, str, float]] = []
    cuts = np.sort(rng.choice(np.arange(1, k), size=7, replace=False))
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, k], strict=True):
        got += watch._breaches(top[a:b], probe[a:b], int(a), 0.005)
        events, ref_flags = step_by_step(watch, top[a:b], probe[a:b], int(a), 0.005, ref_flags)
        ref += events
        assert np.array_equal(watch.breaching, ref_flags)
    assert [(e["t"], e["module"], e["z"]) for e in got] == ref
    assert len(ref) >= 1  # the hulls did cross: the comparison is not between two empty lists
