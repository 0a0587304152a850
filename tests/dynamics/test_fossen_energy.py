"""Coriolis-centripetal matrix and kinetic energy (spec 01, kinetics): C(nu) does no work, damping only
dissipates, and the undamped, unforced module keeps its kinetic energy 1/2 nu^T M nu."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from murkit.backend import NUMPY
from murkit.dynamics.fossen import (
    HydroTerms,
    coriolis_matrix,
    damping_force,
    kinetic_energy,
    module_rhs,
    terms_from_params,
)
from murkit.kinematics.rotations import quat_from_euler
from murkit.params.vehicle import Environment

#: nu^T C nu sums products of size |M| |nu|^2 that cancel exactly in real arithmetic: relative rounding.
WORK_TOL = 1e-12
#: RK4, dt = 2.5e-3 s over 2.5 s with rates <= ~5 /s: relative energy error per step ~ (rate dt)^5 / 120;
#: observed <= 2e-12 over the run, so 1e-9 leaves a wide margin and still catches any O(dt) work by C.
ENERGY_TOL = 1e-9
#: Trapezoidal quadrature of the dissipated power, error ~ dt^2 T max|P''| / 12: observed <= 1.5e-6 E0.
POWER_BALANCE_TOL = 1e-5

finite = {"allow_nan": False, "allow_infinity": False}
nu_st = arrays(np.float64, 6, elements=st.floats(-3.0, 3.0, **finite))
factor_st = arrays(np.float64, (6, 6), elements=st.floats(-2.0, 2.0, **finite))


def _spd(A: np.ndarray, floor: float = 0.5) -> np.ndarray:
    """Symmetric positive-definite matrix A A^T + floor I (generally non-diagonal, coupled blocks)."""
    return A @ A.T + floor * np.eye(6)


@settings(max_examples=100, deadline=None)
@given(factor_st, nu_st)
def test_coriolis_does_no_work_for_any_spd_mass(A: np.ndarray, nu: np.ndarray) -> None:
    """nu^T C(nu) nu = 0 and C + C^T = 0 for random SPD M, non-diagonal with coupled M12 (spec 01)."""
    M = _spd(A)
    C = coriolis_matrix(NUMPY, M, nu)
    scale = np.abs(M).max() * max(1.0, float(nu @ nu))
    assert abs(nu @ C @ nu) <= WORK_TOL * scale
    np.testing.assert_allclose(C + C.T, 0.0, atol=WORK_TOL * scale)


def test_coriolis_hand_computed_rigid_body() -> None:
    """C(nu) nu = [m omega x v; omega x (I omega)] for a rigid body at its CoM (Fossen 2011, eq. 3.56)."""
    m, I = 3.0, np.array([[2.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 0.5]])
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[3:, 3:] = I
    v, w = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.2, -0.7])
    expected = np.concatenate([m * np.cross(w, v), np.cross(w, I @ w)])
    np.testing.assert_allclose(
        coriolis_matrix(NUMPY, M, np.concatenate([v, w])) @ np.concatenate([v, w]), expected
    )


def _no_restoring_terms(M: np.ndarray, D_L: np.ndarray, D_Q: np.ndarray) -> HydroTerms:
    """Neutral buoyancy with the CoB at the CoM (g = 0), no current."""
    return HydroTerms(
        M=M, M_inv=np.linalg.inv(M), D_L=D_L, D_Q=D_Q, r_b=np.zeros(3), W=100.0, B=100.0, v_c_n=np.zeros(3)
    )


def _random_case(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    M = _spd(rng.uniform(-1.0, 1.0, (6, 6)), floor=1.0)
    x0 = np.zeros(13)
    x0[3:7] = quat_from_euler(*rng.uniform(-1.0, 1.0, 3))
    x0[7:13] = rng.uniform(-1.0, 1.0, 6)
    return M, x0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kinetic_energy_only_falls_with_damping(seed: int, integrate: Any) -> None:
    """With damping, no thrust and no restoring, dE/dt = -nu^T D(nu) nu <= 0 (C does no work, spec 01).

    Checks along an RK4 trajectory that E = 1/2 nu^T M nu never increases, and that the energy lost equals the
    integrated dissipated power (power balance; trapezoidal quadrature of -nu^T D nu).
    """
    M, x0 = _random_case(seed)
    rng = np.random.default_rng(100 + seed)
    terms = _no_restoring_terms(M, rng.uniform(0.1, 1.0, 6), rng.uniform(0.1, 1.0, 6))
    dt, steps = 2.5e-3, 1000
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, dt, steps)
    E = np.array([kinetic_energy(M, x[7:13]) for x in traj])
    assert np.all(np.diff(E) <= ENERGY_TOL * E[0])
    assert E[-1] < 0.9 * E[0]
    power = np.array([x[7:13] @ damping_force(NUMPY, terms.D_L, terms.D_Q, x[7:13]) for x in traj])
    dissipated = dt * (power.sum() - 0.5 * (power[0] + power[-1]))
    assert abs((E[0] - E[-1]) - dissipated) <= POWER_BALANCE_TOL * E[0]


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_kinetic_energy_constant_without_damping(seed: int, integrate: Any) -> None:
    """With neither damping nor thrust nor restoring, E = 1/2 nu^T M nu is a constant of motion (spec 01)."""
    M, x0 = _random_case(seed)
    terms = _no_restoring_terms(M, np.zeros(6), np.zeros(6))
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, 2.5e-3, 1000)
    E = np.array([kinetic_energy(M, x[7:13]) for x in traj])
    np.testing.assert_allclose(E, E[0], rtol=ENERGY_TOL)
    # the motion is not trivial: the body velocity changes direction while E stays
    assert np.linalg.norm(traj[-1, 7:13] - traj[0, 7:13]) > 0.1


def test_energy_constant_for_preset_module_with_added_mass(integrate: Any, p2: Any) -> None:
    """The P2 module (diagonal M_A unequal per axis: Munk moments), undamped and neutrally buoyant with CoB at
    the CoM, keeps its kinetic energy: rigid-body and added-mass Coriolis terms together do no work."""
    params = p2(linear_damping=np.zeros(6), quadratic_damping=np.zeros(6), r_b=np.zeros(3))
    terms = terms_from_params(params, Environment())
    x0 = np.zeros(13)
    x0[3:7] = quat_from_euler(0.1, 0.2, 0.3)
    x0[7:13] = [0.5, -0.3, 0.2, 0.4, -0.2, 0.6]
    traj = integrate(lambda x: module_rhs(NUMPY, x, np.zeros(6), terms), x0, 2.5e-3, 800)
    E = np.array([kinetic_energy(params.M, x[7:13]) for x in traj])
    np.testing.assert_allclose(E, E[0], rtol=ENERGY_TOL)
