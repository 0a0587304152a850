"""Scenarios of the benchmarks (issue 7): one BlueROV, two BlueROVs joined by the bracket, chains, a ring.

All use the ``bluerov-tank`` preset (and ``bluerov-bracket``), RK4 at dt = 5 ms, thrusters on: a constant,
asymmetric PWM set, so every module surges, sways, heaves and yaws (3-D motion).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.scenario.morphology import load_scenario

DT = 0.005
#: PWM per thruster (t1..t6 of the preset): forward surge with a yawing and heaving bias, us.
PWM_ON = (1650.0, 1600.0, 1350.0, 1400.0, 1560.0, 1460.0)
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@dataclass(frozen=True)
class Case:
    """A benchmark scenario: morphology, initial state and the modules that get ``PWM_ON``."""

    name: str
    morphology: Morphology
    X0: np.ndarray
    driven: tuple[str, ...]


def single() -> Case:
    """One BlueROV."""
    p = load_preset("bluerov-tank")
    mod = Module(name="rov", params=p.params, thrusters=p.thrusters, ports=dict(p.ports))
    return Case("one BlueROV", Morphology(modules=(mod,)), state_vector()[None, :], ("rov",))


def pair_with_bracket() -> Case:
    """Two BlueROVs joined side by side by the bracket (3 modules, 2 connections), examples/bluerov-pair-straight."""
    sc = load_scenario(EXAMPLES / "bluerov-pair-straight.yaml")
    return Case("BlueROV pair + bracket", sc.morphology, sc.X0, ("port_rov", "starboard_rov"))


def ring() -> Case:
    """A ring of four BlueROVs (a loop, redundant constraints), examples/bluerov-ring."""
    sc = load_scenario(EXAMPLES / "bluerov-ring.yaml")
    return Case("ring of 4 BlueROVs", sc.morphology, sc.X0, ("r0", "r2"))


def chain(n: int) -> Case:
    """n BlueROVs side by side, each welded to the next at the midpoint of their CoMs (0.338 m apart)."""
    p = load_preset("bluerov-tank")
    mods = tuple(
        Module(name=f"rov{i}", params=p.params, thrusters=p.thrusters, ports=dict(p.ports)) for i in range(n)
    )
    X = np.array([state_vector((0.0, 0.338 * i, 0.0)) for i in range(n)])
    conns = tuple(
        connection_from_poses(f"rov{i}", f"rov{i + 1}", X[i, :3], X[i, 3:7], X[i + 1, :3], X[i + 1, 3:7],
                              (X[i, :3] + X[i + 1, :3]) / 2)
        for i in range(n - 1)
    )  # fmt: skip
    return Case(f"chain of {n}", Morphology(modules=mods, connections=conns), X, tuple(m.name for m in mods))
