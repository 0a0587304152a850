"""Welded planar vehicles move as one rigid body (issue 18, "capture per pair → weld"; murkit.docking.weld).

The composite is checked against physics that does not go through its formulas: the steady speed of a
welded pair under equal thrust (force balance), the power balance of the members (input power minus
damping equals the rate of change of the members' kinetic energy), rigidity (the members keep their
relative pose), and the momentum kept at the weld (a perfectly inelastic capture).
"""

from __future__ import annotations

import numpy as np

from murkit.docking.plant import PlanarPlant
from murkit.docking.setup import VehicleSpec
from murkit.docking.weld import weld_group

M = np.array([10.0, 10.0, 1.0])
D = np.array([30.0, 30.0, 1.0])
RTOL = 1e-9
"""Relative tolerance of quantities the RK4 integration keeps exactly (rigid offsets, linear momentum sums)."""


def _vehicle(name: str, x0: list[float]) -> VehicleSpec:
    one = np.ones(3)
    return VehicleSpec(name=name, M_diag=M, D_diag=D, u_max=5 * one, x0=np.array(x0), P=one, W=one, R=one)


def test_welded_pair_under_equal_thrust_reaches_force_balance() -> None:
    """Two vehicles welded nose to tail, each pushing X = 2 N along its axis: the pair's damping is
    2 × 30 kg/s, so the steady speed is 4 N / 60 kg/s = 1/15 m/s, with no sway or yaw (symmetric thrust)."""
    plant = PlanarPlant((_vehicle("a", [0.46, 0, 0, 0, 0, 0]), _vehicle("b", [0, 0, 0, 0, 0, 0])))
    plant.weld("a", "b")
    u = {"a": np.array([2.0, 0, 0]), "b": np.array([2.0, 0, 0])}
    for _ in range(400):  # 20 s, time constant m/d = 1/3 s
        plant.apply(u, 0.05)
    x = plant.measure()
    for name in ("a", "b"):
        np.testing.assert_allclose(x[name][3:6], [1 / 15, 0, 0], atol=1e-9)
    assert abs(x["a"][0] - x["b"][0] - 0.46) < 1e-12


def test_welded_members_keep_their_pose_and_the_power_balance() -> None:
    """An off-axis weld at 90° turning under one member's side thrust: the members' relative pose stays
    fixed, and the kinetic energy of the members changes by the input power minus the damping power."""
    plant = PlanarPlant(
        (_vehicle("a", [0, 0, 0.3, 0, 0, 0]), _vehicle("b", [0.2, 0.4, 0.3 + np.pi / 2, 0, 0, 0]))
    )
    plant.weld("a", "b")
    u = {"a": np.array([1.0, 0.5, 0.1]), "b": np.array([0.0, 2.0, 0.0])}
    dt = 0.001

    def energy(x: dict[str, np.ndarray]) -> float:
        return sum(0.5 * float(np.sum(M * s[3:6] ** 2)) for s in x.values())

    def power(x: dict[str, np.ndarray]) -> float:
        return sum(float(u[n] @ s[3:6] - np.sum(D * s[3:6] ** 2)) for n, s in x.items())

    x0 = plant.measure()
    rel0 = np.hypot(*(x0["a"][0:2] - x0["b"][0:2])), x0["b"][2] - x0["a"][2]
    work, E0 = 0.0, energy(x0)
    x = x0
    for _ in range(2000):
        p0 = power(x)
        plant.apply(u, dt)
        x = plant.measure()
        work += 0.5 * dt * (p0 + power(x))  # trapezoidal rule, error O(dt²)
    rel = np.hypot(*(x["a"][0:2] - x["b"][0:2])), x["b"][2] - x["a"][2]
    np.testing.assert_allclose(rel, rel0, rtol=RTOL)
    assert abs(x["a"][5]) > 0.05  # it did turn
    assert abs(energy(x) - E0 - work) < 1e-6 * max(1.0, abs(work))


def test_weld_keeps_the_momentum_of_the_members() -> None:
    """Two vehicles meeting head-on at ±0.1 m/s along one line: the welded pair is at rest (the momentum
    Σ m v is zero), and equal masses meeting at 0.1 and 0 m/s go on at 0.05 m/s."""
    models = {"a": (M, D), "b": (M, D)}
    states = {"a": np.array([0.46, 0, 0, -0.1, 0, 0]), "b": np.array([0, 0, 0, 0.1, 0, 0])}
    _, xg = weld_group(("a", "b"), states, models)
    np.testing.assert_allclose(xg[3:6], 0.0, atol=1e-15)
    states["a"][3] = 0.0
    _, xg = weld_group(("a", "b"), states, models)
    np.testing.assert_allclose(xg[3:6], [0.05, 0, 0], atol=1e-15)


def test_a_closing_latch_mates_the_ports_and_moves_the_smaller_part() -> None:
    """Ports 3 cm and 2° from mated when the latch closes: after the weld the two ports coincide and face
    opposite (to rounding), the part of two vehicles has not moved, the single vehicle has moved onto it."""
    from murkit.docking.setup import DmpcSettings, DockingScenario, PortPair, PortSpec
    from murkit.docking.target import mated_poses

    one = np.ones(3)
    front = PortSpec(name="front", position=np.array([0.23, 0.0]), facing=0.0)
    back = PortSpec(name="back", position=np.array([-0.23, 0.0]), facing=np.pi)

    def veh(name: str, x0: list[float]) -> VehicleSpec:
        return VehicleSpec(
            name=name, M_diag=M, D_diag=D, u_max=5 * one, x0=np.array(x0), P=one, W=one, R=one,
            ports=(front, back),
        )  # fmt: skip

    vs = (
        veh("a", [0.46, 0, 0, 0, 0, 0]),
        veh("b", [0, 0, 0, 0, 0, 0]),
        veh("c", [-0.49, 0.01, 0.035, 0, 0, 0]),
    )
    pairs = (
        PortPair(a="a", a_port="back", b="b", b_port="front"),
        PortPair(a="b", a_port="back", b="c", b_port="front"),
    )
    sc = DockingScenario(
        name="latch",
        vehicles=vs,
        objects={},
        links=(("a", "b"), ("b", "c")),
        controller=DmpcSettings(),
        target=pairs,
    )
    plant = PlanarPlant(vs)
    plant.weld("a", "b", snap=mated_poses(sc, pairs[0], plant.measure()))  # already mated: nothing moves
    before = plant.measure()
    plant.weld("b", "c", snap=mated_poses(sc, pairs[1], before))
    after = plant.measure()
    for n in ("a", "b"):
        np.testing.assert_array_equal(after[n][0:3], before[n][0:3])
    c, s = np.cos(after["c"][2]), np.sin(after["c"][2])
    port_c = after["c"][0:2] + np.array([c * 0.23, s * 0.23])
    port_b = after["b"][0:2] + np.array([-0.23, 0.0])
    np.testing.assert_allclose(port_c, port_b, atol=1e-15)
    assert abs(after["c"][2] - after["b"][2]) < 1e-15  # back (π) against front (0): same heading
    assert plant.group_of("c") == ("a", "b", "c")
