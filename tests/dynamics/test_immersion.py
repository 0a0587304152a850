"""Buoyancy of the immersed part of a hull box (issue 18, item 4; murkit.dynamics.immersion).

References, none produced by the code under test:
- Archimedes for a box floating level: the immersed fraction that balances the weight is W / B, the draft
  ``T = 2 c W / B`` (analytic);
- the wall-sided box heeled by a plane through its side walls: volume, centroid (closed forms integrated by hand
  in the test) and the transverse/longitudinal metacentric heights ``GM = BM - z_B``, ``BM = (2b)^2 / (12 T)``
  (naval architecture's ``BM = I_wp / V``);
- conservation: force and moment are the gradient of the potential (central differences);
- an independent brute-force volume of the box below the plane on a fine grid, where a face cuts the water;
- today's formula (spec 01's ``g(eta)``), bit for bit, for a hull far below the surface.
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.backend import CASADI, NUMPY
from murkit.dynamics.casadi_functions import module_rhs_function
from murkit.dynamics.fossen import module_rhs, restoring, restoring_force, terms_from_params
from murkit.dynamics.immersion import (
    EPS,
    METACENTRE_RELATIVE_ERROR,
    HullWater,
    buoyancy_potential,
    immersed_moments,
)
from murkit.kinematics.rotations import R_from_euler, R_from_quat, quat_from_euler, quat_mult
from murkit.params.vehicle import Environment, ModuleParams

SIZE = np.array([0.46, 0.34, 0.26])
"""Hull box of a BlueROV2-like module, m."""
A, B_HALF, C = 0.5 * SIZE
PARAMS = ModuleParams(
    mass=11.4,
    inertia=[0.16, 0.16, 0.16],
    added_mass=[5.5, 12.7, 14.57, 0.12, 0.12, 0.12],
    linear_damping=[4.03, 6.22, 5.18, 0.07, 0.07, 0.07],
    quadratic_damping=[18.18, 21.66, 36.99, 1.55, 1.55, 1.55],
    r_b=[0.0, 0.0, -0.05],
    volume=0.0207,
)
"""W = 111.8 N, B = 203.1 N: a float (W / B = 0.55), CoB 5 cm above the CoM."""
SURFACE_Z = 0.3
ENV = Environment(surface_z=SURFACE_Z)
TERMS = terms_from_params(PARAMS, ENV, SIZE)
W, BUOY = TERMS.W, TERMS.B
ROUND_TOL = 1e-12
"""Relative rounding of sums over 16 columns."""
#: The EPS regularisation changes a column's depth spread by a relative EPS^2 tan^2(tilt) / 2 and adds
#: centroid terms of relative size 6 f (1 - f) EPS^2 (module docstring); 1e-3 bounds both for tilts <= 0.3 rad.
WALL_SIDED_TOL = 1e-3
#: Central differences of a piecewise-quadratic potential (step 1e-6): rounding ~ 1e-16 * 100 J / 1e-6.
FD_STEP = 1e-6
FD_TOL = 1e-6


def _pose(z: float, phi: float = 0.0, theta: float = 0.0, psi: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    return np.array([0.1, -0.2, z]), np.asarray(R_from_euler(NUMPY, phi, theta, psi))


def _equilibrium_z() -> float:
    """CoM depth of the level box floating with draft T = 2 c W / B (Archimedes)."""
    draft = 2.0 * C * W / BUOY
    return SURFACE_Z + draft - C - PARAMS.r_b[2]


def test_level_box_floats_with_the_immersed_fraction_that_balances_its_weight() -> None:
    """Archimedes: at the analytic draft the vertical force vanishes; deeper it pushes up, shallower down."""
    z_eq = _equilibrium_z()
    p, R = _pose(z_eq)
    F, _, _ = immersed_moments(NUMPY, R, p, TERMS.r_b, TERMS.water)
    assert F == pytest.approx(W / BUOY, rel=ROUND_TOL)
    g = restoring(NUMPY, R, p, TERMS)
    assert np.abs(g).max() < ROUND_TOL * W
    # heave stiffness of the waterplane: B / (2c) per metre of draft (the box's volume grows linearly)
    dz = 1e-3
    g_deep = restoring(NUMPY, R, p + np.array([0.0, 0.0, dz]), TERMS)
    assert g_deep[2] == pytest.approx(BUOY / (2 * C) * dz, rel=1e-9)


def _wall_sided_reference(R: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    """Immersed fraction and centroid (box coordinates) of a box cut through its side walls, by hand.

    Immersed part of the column at (x, y): ``s_z > h = (t - n_x x - n_y y) / n_z``, ``t = z_s - z_centre``.
    Over the face: mean of ``c - h`` is ``c - t / n_z``; ``int x (c - h) = n_x / n_z * a^2 / 3`` (per unit
    area), likewise y; ``int (c^2 - h^2) / 2`` with ``mean h^2 = (t/n_z)^2 + (n_x^2 a^2 + n_y^2 b^2) / (3 n_z^2)``.
    """
    n = R[2, :]
    t = SURFACE_Z - (p[2] + n @ PARAMS.r_b)
    mean_len = C - t / n[2]
    F = mean_len / (2 * C)
    x = n[0] / n[2] * A**2 / 3 / mean_len
    y = n[1] / n[2] * B_HALF**2 / 3 / mean_len
    mean_h2 = (t / n[2]) ** 2 + (n[0] ** 2 * A**2 + n[1] ** 2 * B_HALF**2) / (3 * n[2] ** 2)
    z = (C**2 - mean_h2) / 2 / mean_len
    return F, np.array([x, y, z])


@pytest.mark.parametrize(("phi", "theta", "dz"), [(0.1, 0.0, 0.0), (0.0, -0.15, 0.02), (0.2, 0.1, -0.03)])
def test_heeled_wall_sided_box_matches_the_hand_integrated_volume_and_centroid(
    phi: float, theta: float, dz: float
) -> None:
    """A heel whose waterline crosses only the side walls: fraction and centroid of the immersed part."""
    p, R = _pose(_equilibrium_z() + dz, phi, theta, 0.4)
    F_ref, c_ref = _wall_sided_reference(R, p)
    F, S, _ = immersed_moments(NUMPY, R, p, TERMS.r_b, TERMS.water)
    assert F == pytest.approx(F_ref, rel=WALL_SIDED_TOL)
    np.testing.assert_allclose(S / F - PARAMS.r_b, c_ref, rtol=0, atol=WALL_SIDED_TOL * C)


@pytest.mark.parametrize(("axis", "half_width"), [(3, B_HALF), (4, A)])
def test_roll_and_pitch_stiffness_is_weight_times_metacentric_height(axis: int, half_width: float) -> None:
    """``dK/dphi = W GM`` with ``GM = BM - z_B``, ``BM = (2 b)^2 / (12 T)`` and ``z_B`` the immersed centroid
    below the CoM (z down; the porous fill cancels from ``I_wp / V``); likewise in pitch with the length."""
    draft = 2.0 * C * W / BUOY
    z_b = PARAMS.r_b[2] + C - draft / 2
    bm = (2 * half_width) ** 2 / (12 * draft)
    gm = bm - z_b
    h = 1e-5
    angles = np.zeros(3)
    angles[axis - 3] = h
    gp = restoring(NUMPY, _pose(_equilibrium_z(), *angles)[1], _pose(_equilibrium_z())[0], TERMS)
    gm_ = restoring(NUMPY, _pose(_equilibrium_z(), *(-angles))[1], _pose(_equilibrium_z())[0], TERMS)
    slope = (gp[axis] - gm_[axis]) / (2 * h)
    assert gm > 0.0
    # the EPS terms stiffen by at most METACENTRE_RELATIVE_ERROR of the waterplane part W BM
    assert slope == pytest.approx(W * gm, abs=METACENTRE_RELATIVE_ERROR * W * bm + 1e-6 * W)


def _potential(p: np.ndarray, q: np.ndarray) -> float:
    R = np.asarray(R_from_quat(NUMPY, q))
    return float(-W * p[2] + buoyancy_potential(NUMPY, R, p, TERMS.r_b, BUOY, TERMS.water))


@pytest.mark.parametrize(("z", "phi", "theta"), [(0.35, 0.3, -0.2), (0.2, 1.2, 0.4), (0.3, 1.5707, 0.0)])
def test_buoyancy_is_the_gradient_of_its_potential(z: float, phi: float, theta: float) -> None:
    """Conservation: ``g = [R^T grad_p U; dU/dtheta_b]`` (body-fixed rotations), also on its side."""
    p = np.array([0.0, 0.0, z])
    q = np.asarray(quat_from_euler(phi, theta, 0.3))
    R = np.asarray(R_from_quat(NUMPY, q))
    g = restoring(NUMPY, R, p, TERMS)
    grad = np.zeros(6)
    for k in range(3):
        e = np.zeros(3)
        e[k] = FD_STEP
        grad[k] = (_potential(p + R @ e, q) - _potential(p - R @ e, q)) / (2 * FD_STEP)
        half = np.concatenate([[1.0], 0.5 * e])
        q_p = quat_mult(NUMPY, q, half / np.linalg.norm(half))
        half[1:] *= -1
        q_m = quat_mult(NUMPY, q, half / np.linalg.norm(half))
        grad[3 + k] = (_potential(p, q_p) - _potential(p, q_m)) / (2 * FD_STEP)
    np.testing.assert_allclose(g, grad, rtol=0, atol=FD_TOL * W)


def _brute_force_fraction(R: np.ndarray, p: np.ndarray, n: int = 120) -> float:
    """Share of a fine midpoint grid of the box below the surface (an independent volume)."""
    s = (np.arange(n) + 0.5) / n * 2 - 1
    X, Y, Z = np.meshgrid(A * s, B_HALF * s, C * s, indexing="ij")
    depth = p[2] + R[2] @ PARAMS.r_b + R[2, 0] * X + R[2, 1] * Y + R[2, 2] * Z
    return float(np.mean(depth > SURFACE_Z))


@pytest.mark.parametrize(("dz", "phi", "theta"), [(0.1, 0.6, 0.2), (-0.05, 0.9, -0.4), (0.0, 0.0, 0.7)])
def test_fraction_where_a_face_cuts_the_water_is_close_to_the_exact_volume(
    dz: float, phi: float, theta: float
) -> None:
    """Beyond the wall-sided case the 4 x 4 columns approximate the volume: within 1.5 % of the box volume of
    a brute-force count (measured worst 0.9 % over these poses; the grid count itself is good to 0.1 %)."""
    p, R = _pose(_equilibrium_z() + dz, phi, theta)
    F, _, _ = immersed_moments(NUMPY, R, p, TERMS.r_b, TERMS.water)
    assert abs(F - _brute_force_fraction(R, p)) < 0.015


def test_far_below_the_surface_it_is_todays_formula_bit_for_bit() -> None:
    """A fully immersed hull gives exactly spec 01's g(eta), and a module far down the same x_dot."""
    rng = np.random.default_rng(3)
    plain = terms_from_params(PARAMS, Environment())
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x = np.concatenate([[0.0, 0.0, 5.0], q, rng.normal(size=6)])
        R = np.asarray(R_from_quat(NUMPY, q))
        old = restoring_force(NUMPY, R, plain.W, plain.B, plain.r_b)
        assert np.array_equal(restoring(NUMPY, R, x[0:3], TERMS), old)
        tau = rng.normal(size=6)
        assert np.array_equal(module_rhs(NUMPY, x, tau, TERMS), module_rhs(NUMPY, x, tau, plain))


def test_casadi_function_agrees_with_numpy_near_the_surface() -> None:
    """One formula, two backends: module_rhs_function with the hull against NumPy module_rhs (1e-12)."""
    f = module_rhs_function(PARAMS, ENV, size=SIZE)
    rng = np.random.default_rng(5)
    for z in (0.1, 0.3, 0.45, 0.6, 2.0):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x = np.concatenate([[0.2, 0.1, z], q, rng.normal(size=6)])
        tau = rng.normal(size=6)
        ref = module_rhs(NUMPY, x, tau, TERMS)
        got = np.asarray(f(x, tau)).ravel()
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * max(1.0, np.abs(ref).max()))


def test_out_of_the_water_there_is_no_buoyancy() -> None:
    """A hull wholly above the surface feels its weight only."""
    p, R = _pose(SURFACE_Z - 1.0, 0.3, 0.2)
    F, S, _ = immersed_moments(NUMPY, R, p, TERMS.r_b, TERMS.water)
    assert F == 0.0 and np.all(S == 0.0)
    g = restoring(NUMPY, R, p, TERMS)
    np.testing.assert_allclose(g, np.concatenate([-R.T @ [0, 0, W], np.zeros(3)]), atol=ROUND_TOL * W)


def test_regulariser_is_small() -> None:
    """The documented bound of the stiffness error stays below 0.1 %."""
    assert METACENTRE_RELATIVE_ERROR < 1e-3 and EPS > 0.0


def test_bad_hull_is_refused() -> None:
    """A hull size that is not 3 positive numbers is refused naming the key."""
    from murkit.errors import ParameterError

    with pytest.raises(ParameterError, match="size"):
        HullWater.of_size([0.4, 0.0, 0.2], 0.0)
    with pytest.raises(ParameterError, match="floor_z"):
        Environment(surface_z=1.0, floor_z=0.5)
    assert CASADI.name == "casadi"
