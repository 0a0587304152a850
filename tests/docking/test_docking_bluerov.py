"""The 6-DOF BlueROV plant under the planar docking controller (issue 5 item 8).

References: the zyx Euler kinematics (planar state of a hand-built 6-DOF state), the static balance of
weight, buoyancy and the hold's feed-forward (hover), and a docking run with the planar model the preset
implies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from murkit.docking.plant_bluerov import BlueRovPlant, planar_model_of
from murkit.docking.run import run_docking
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import quat_from_euler
from murkit.params.preset import load_preset
from murkit.scenario.docking import CONFIGURATIONS, load_docking_scenario

P7 = "examples/docking-p7.yaml"

HOVER_DEPTH_TOL = 1e-3
"""m: with zero planar command the hold's feed-forward cancels the 1 N net buoyancy; what is left is the
PD loop's transient from rest plus the thrusters' dead-zone rounding (a few mN), far below 1 mm."""

HOVER_DRIFT_TOL = 1e-3
"""m: no horizontal force acts on a hovering vehicle (the vertical thrusters push along body z only)."""

D_MAX_TOL = 0.02
"""m: d_max is hard in the prediction, but the plant is not the prediction model (6-DOF, quadratic damping,
thruster dead zone), so the first predicted step is met only to the model mismatch over one sample."""


def test_measure_resolves_the_6dof_state_in_the_yaw_frame() -> None:
    """A hand-built state: roll 0.1, pitch -0.05, yaw 2.5 rad; body velocity [0.3, -0.2, 0.1] m/s, rates
    [0.02, -0.01, 0.3] rad/s. The planar state is the NED position, the yaw, the NED velocity rotated by -ψ
    and ψ̇ = (q sin φ + r cos φ)/cos θ (zyx Euler kinematics, spec 01), computed here independently."""
    sc = load_docking_scenario(P7, ["simulation.plant=bluerov-6dof"])
    plant = BlueRovPlant(sc.vehicles, sc.bluerov)
    phi, theta, psi = 0.1, -0.05, 2.5
    v_b, w_b = np.array([0.3, -0.2, 0.1]), np.array([0.02, -0.01, 0.3])
    X = plant.sim.X.copy()
    X[0] = state_vector([1.0, 2.0, 1.5], quat_from_euler(phi, theta, psi), np.concatenate([v_b, w_b]))
    plant.sim.X = X
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi),
                              math.sin(psi))  # fmt: skip
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    Rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    v_n = Rz @ Ry @ Rx @ v_b
    expected = [1.0, 2.0, psi, cp * v_n[0] + sp * v_n[1], -sp * v_n[0] + cp * v_n[1],
                (w_b[1] * sf + w_b[2] * cf) / ct]  # fmt: skip
    np.testing.assert_allclose(plant.measure()["v1"], expected, atol=1e-12)


def test_yaw_is_unwrapped_like_the_planar_model() -> None:
    """Yaw passing ±π in the simulator stays continuous in the measurement (the planar model's ψ is)."""
    sc = load_docking_scenario(P7, ["simulation.plant=bluerov-6dof"])
    plant = BlueRovPlant(sc.vehicles, sc.bluerov)
    for psi in (1.5, 3.0, 3.1, -3.1, -3.0):  # steps below π from the initial -0.2 rad
        X = plant.sim.X.copy()
        X[0, 3:7] = quat_from_euler(0.0, 0.0, psi)
        plant.sim.X = X
        got = plant.measure()["v1"][2]
    assert got == pytest.approx(-3.0 + 2.0 * math.pi, abs=1e-12)


def test_zero_command_hovers_at_the_hold_depth() -> None:
    """Zero planar command for 5 s: the depth hold's feed-forward B - W (+1 N for bluerov-tank in fresh water)
    and PD keep the vehicle at its 1 m hold depth, level, with no horizontal drift."""
    sc = load_docking_scenario(P7, ["simulation.plant=bluerov-6dof"])
    plant = BlueRovPlant(sc.vehicles, sc.bluerov)
    zero = {v: np.zeros(3) for v in ("v1", "v2")}
    for _ in range(100):
        plant.apply(zero, 0.05)
    for v in sc.vehicles:
        fields = plant.module_states()[v.name]
        x, y, z = fields[0:3]
        assert abs(z - 1.0) < HOVER_DEPTH_TOL
        assert np.hypot(x - v.x0[0], y - v.x0[1]) < HOVER_DRIFT_TOL
        assert max(abs(fields[7]), abs(fields[8])) < 1e-3  # roll, pitch (rad)


def test_planar_model_of_the_preset() -> None:
    """M = rigid-body mass + added mass (surge, sway) and I_z + N_ṙ; D = linear + quadratic damping x the
    reference speed, from the preset's own numbers (bluerov-tank: 11.4 kg, X_u̇ 2.6, Y_v̇ 18.5, I_z 0.245,
    N_ṙ 0.28; surge 0 + 34.96|u|, sway 0.26 + 103.25|v|, yaw 4.64 + 0.43|r|)."""
    M, D = planar_model_of(load_preset("bluerov-tank"), speed=(0.1, 0.1, 0.1))
    np.testing.assert_allclose(M, [14.0, 29.9, 0.525], atol=1e-12)
    np.testing.assert_allclose(D, [3.496, 10.585, 4.683], atol=1e-12)


def test_6dof_bluerovs_dock_under_the_planar_controller() -> None:
    """Shortened P7 on the 6-DOF plant: v2 starts 1.44 m from v1 (instead of 5.8 m), R = 0.01, 3 rounds, fast
    solver; the controller's planar model is the preset's (``planar_model_of`` at 0.15/0.1/0.1 m/s, rad/s),
    as the source's planar model stands for its vehicle. The pair docks (dock points within 5 cm, headings
    within 5°, relative speed below 5 cm/s), v1 stays within d_max of O_A (D_MAX_TOL), and both hold their
    depth and stay level (the inner loop works while the thrusters also push horizontally)."""
    M, D = planar_model_of(load_preset("bluerov-tank"), speed=(0.15, 0.1, 0.1))
    ov = [
        "vehicles.v2.initial.position=[3.2, 1.8]",
        "controller.weights.R=[0.01, 0.01, 0.01]",
        "controller.rounds=3",
        "controller.solver.name=sqp",
        "controller.solver.max_iter=1",
        "simulation.samples=160",
        "simulation.stop_at_capture=true",
        "simulation.plant=bluerov-6dof",
    ]
    for v in ("v1", "v2"):
        ov += [f"vehicles.{v}.model.M_diag={M.tolist()}", f"vehicles.{v}.model.D_diag={D.tolist()}"]
    sc = load_docking_scenario(P7, [*CONFIGURATIONS["ipopt"], *ov])  # the configuration it was written for
    result = run_docking(sc)
    assert result.docked, result.docked_at
    assert np.max(result.distances["v1.O_A"]) <= 3.0 + D_MAX_TOL
    for v in ("v1", "v2"):
        z, roll, pitch = (
            result.module_states[v][:, 2],
            result.module_states[v][:, 7],
            result.module_states[v][:, 8],
        )
        assert np.max(np.abs(z - 1.0)) < 0.02
        assert np.max(np.abs(roll)) < 0.02 and np.max(np.abs(pitch)) < 0.1
    assert sum(int(np.sum(result.failed_solves[v])) for v in ("v1", "v2")) == 0
