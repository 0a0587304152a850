"""Thruster geometry against spec 07's BlueROV2 Heavy table and hand-computed single-thruster cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.errors import ParameterError
from murkit.propulsion import (
    PropellerMap,
    StaticPwmMap,
    ThrusterParams,
    angles_from_direction,
    configuration_matrix,
    direction_from_angles,
    heavy_layout,
    inflow_speeds,
    lines_of_action,
    shift_origin,
    standard_layout,
    thrust,
    thruster_thrusts,
    thruster_wrench,
    wrench_from_thrusts,
)

RHO = 1000.0
#: Spec 07's thruster configuration matrix of the BlueROV2 Heavy, verbatim (rows X Y Z K M N).
SPEC07_HEAVY = np.array(
    [
        [0.707, 0.707, -0.707, -0.707, 0.0, 0.0, 0.0, 0.0],
        [-0.707, 0.707, -0.707, 0.707, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, -1.0, 1.0, 1.0, -1.0],
        [0.06, -0.06, 0.06, -0.06, -0.218, -0.218, 0.218, 0.218],
        [0.06, 0.06, -0.06, -0.06, 0.120, -0.120, 0.120, -0.120],
        [-0.1888, 0.1888, 0.1888, -0.1888, 0.0, 0.0, 0.0, 0.0],
    ]
)
#: The table prints 3-4 decimals (0.707 for 1/sqrt 2 = 0.70711, 0.06 for 0.0601): half a unit of the third
#: decimal bounds the printing error.
TABLE_ATOL = 5e-4
#: Closed-form geometry in float64.
EXACT_ATOL = 1e-12


def test_heavy_layout_reproduces_spec07_matrix() -> None:
    """B = [t_j ; p_j x t_j] of the Heavy layout is spec 07's table to its printed precision (TABLE_ATOL)."""
    B = configuration_matrix(heavy_layout())
    assert B.shape == (6, 8)
    np.testing.assert_allclose(B, SPEC07_HEAVY, rtol=0.0, atol=TABLE_ATOL)
    # column signs (handedness) exactly as printed
    assert np.array_equal(np.sign(np.round(B, 3)), np.sign(SPEC07_HEAVY))


def test_lines_of_action_from_spec07_table() -> None:
    """Positions/axes derived from the table rebuild it exactly; spec 07's (0.156, 0.111, 0.085) is on line 1.

    Minimal-norm point of column 1 by hand: t = (1, -1, 0)/sqrt 2, m = (0.06, 0.06, -0.1888)/0.99985;
    t x m = (0.1888/sqrt 2, 0.1888/sqrt 2, 0.12/sqrt 2)/0.99985 = (0.13352, 0.13352, 0.08487) m. The spec's
    point is that one shifted along t by (0.156 - 0.13352) sqrt 2 = 0.0318 m.
    """
    lines = lines_of_action(SPEC07_HEAVY)
    np.testing.assert_allclose(lines.axial_moment, 0.0, atol=EXACT_ATOL)
    np.testing.assert_allclose(lines.positions[0], [0.13352, 0.13352, 0.08487], atol=1e-5)
    np.testing.assert_allclose(
        lines.positions[4:],
        [[0.12, 0.218, 0], [0.12, -0.218, 0], [-0.12, 0.218, 0], [-0.12, -0.218, 0]],
        atol=EXACT_ATOL,
    )
    force_norm = np.linalg.norm(SPEC07_HEAVY[0:3], axis=0)
    rebuilt = np.column_stack(
        [np.concatenate([t, np.cross(p, t)]) for p, t in zip(lines.positions, lines.directions, strict=True)]
    )
    np.testing.assert_allclose(rebuilt, SPEC07_HEAVY / force_norm, atol=EXACT_ATOL)
    # the spec's quoted position of the first thruster is on its line of action
    p_spec = np.array([0.156, 0.111, 0.085])
    offset = float(np.dot(p_spec - lines.positions[0], lines.directions[0]))
    assert offset == pytest.approx(0.0318, abs=2e-4)
    shifted = lines_of_action(SPEC07_HEAVY, offsets=np.r_[offset, np.zeros(7)])
    np.testing.assert_allclose(shifted.positions[0], p_spec, atol=TABLE_ATOL)


def test_line_of_action_is_not_unique() -> None:
    """Any shift of a thruster along its own axis leaves its column unchanged (p x t with p -> p + s t)."""
    rng = np.random.default_rng(7)
    offsets = rng.uniform(-0.5, 0.5, 8)
    a = lines_of_action(SPEC07_HEAVY)
    b = lines_of_action(SPEC07_HEAVY, offsets=offsets)
    np.testing.assert_allclose(np.linalg.norm(b.positions - a.positions, axis=1), np.abs(offsets), atol=1e-12)
    Ba = np.column_stack([np.r_[t, np.cross(p, t)] for p, t in zip(a.positions, a.directions, strict=True)])
    Bb = np.column_stack([np.r_[t, np.cross(p, t)] for p, t in zip(b.positions, b.directions, strict=True)])
    np.testing.assert_allclose(Ba, Bb, atol=EXACT_ATOL)


def test_axial_moment_is_reported_not_lost() -> None:
    """A column with a moment along its own axis (0.01 N m per N about x) cannot come from a position."""
    column = np.array([[1.0], [0.0], [0.0], [0.01], [0.0], [0.2]])  # thruster at y = -0.2 plus axial torque
    lines = lines_of_action(column)
    assert lines.axial_moment[0] == pytest.approx(0.01, abs=EXACT_ATOL)
    np.testing.assert_allclose(lines.positions[0], [0.0, -0.2, 0.0], atol=EXACT_ATOL)
    with pytest.raises(ParameterError):
        lines_of_action(np.zeros((6, 1)))


def test_direction_from_angles_hand_values() -> None:
    """t = [cos a cos b, -cos a sin b, sin a] (spec 03): b = 45 deg: Heavy thruster 1; a = 90 deg: down."""
    s = 1.0 / math.sqrt(2.0)
    np.testing.assert_allclose(direction_from_angles(NUMPY, 0.0, math.pi / 4), [s, -s, 0.0], atol=EXACT_ATOL)
    np.testing.assert_allclose(
        direction_from_angles(NUMPY, math.pi / 2, 0.3), [0.0, 0.0, 1.0], atol=EXACT_ATOL
    )
    for a, b in ((0.2, -2.5), (-0.7, 1.0), (0.0, 3.0)):
        t = direction_from_angles(NUMPY, a, b)
        np.testing.assert_allclose(t, ThrusterParams.direction_from_angles(a, b), atol=EXACT_ATOL)
        assert angles_from_direction(t) == pytest.approx((a, b), abs=1e-12)


def test_shift_origin_transports_moments() -> None:
    """Moving the origin to r_g changes each moment column by -r_g x t (rigid-body moment transport, spec 07).

    Wu 2018's Heavy has its CoG 0.02 m below the body origin: r_g = [0, 0, 0.02].
    """
    r_g = np.array([0.0, 0.0, 0.02])
    B0 = configuration_matrix(heavy_layout())
    B1 = configuration_matrix(shift_origin(heavy_layout(), r_g))
    np.testing.assert_allclose(B1[0:3], B0[0:3], atol=EXACT_ATOL)
    np.testing.assert_allclose(B1[3:6], B0[3:6] - np.cross(r_g, B0[0:3].T).T, atol=EXACT_ATOL)
    # e.g. thruster 1's roll arm drops from 0.085 to 0.065 m: K = 0.065 / sqrt 2
    assert B1[3, 0] == pytest.approx(0.065 / math.sqrt(2.0), abs=EXACT_ATOL)


def test_single_thruster_wrench_with_pure_inflow_by_hand() -> None:
    """One surge thruster at p = (0.2, 0.1, -0.05): wrench = [tau, 0, 0, 0, p_z tau, -p_y tau] (spec 03).

    PWM 1700 us: omega = 2774.187939 * 2 pi / 60 rad/s; u_a = u + (omega_b x p)_x - v_c,x = 0.8 - r p_y - 0.3
    with r = 0.5 rad/s, so u_a = 0.45 m/s; tau = T_ww w^2 + T_wu w u_a with T_ww = 2.442263254e-4,
    T_wu = -1.676764807e-2 (spec 03, P6).
    """
    th = ThrusterParams(name="t1", position=np.array([0.2, 0.1, -0.05]), direction=np.array([1.0, 0.0, 0.0]))
    nu = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.5])
    v_c_b = np.array([0.3, 0.0, 0.0])
    u_a = float(inflow_speeds(NUMPY, nu, v_c_b, [th])[0])
    assert u_a == pytest.approx(0.45, abs=EXACT_ATOL)
    w = 2774.187939 * 2.0 * math.pi / 60.0
    tau = 2.442263254e-4 * w * w - 1.676764807e-2 * w * 0.45
    wrench = thruster_wrench(NUMPY, np.array([1700.0]), nu, v_c_b, [th], RHO)
    np.testing.assert_allclose(wrench, [tau, 0, 0, 0, -0.05 * tau, -0.1 * tau], rtol=1e-9, atol=1e-12)
    # with the current matching the body velocity there is no inflow: the bollard thrust
    still = thruster_thrusts(NUMPY, np.array([1700.0]), np.zeros(6), np.zeros(3), [th], RHO)
    assert float(still[0]) == pytest.approx(2.442263254e-4 * w * w, rel=1e-9)


def test_wrench_is_configuration_matrix_times_thrusts() -> None:
    """Summing ``[t_j tau_j ; p_j x t_j tau_j]`` over thrusters is ``B @ tau`` (spec 03, "Geometry")."""
    layout = heavy_layout(PropellerMap(reverse_ratio=0.7))
    rng = np.random.default_rng(3)
    pwm = rng.uniform(1100.0, 1900.0, 8)
    nu = rng.normal(0.0, 0.3, 6)
    v_c = rng.normal(0.0, 0.2, 3)
    tau = thruster_thrusts(NUMPY, pwm, nu, v_c, layout, RHO)
    np.testing.assert_allclose(
        thruster_wrench(NUMPY, pwm, nu, v_c, layout, RHO), configuration_matrix(layout) @ tau, atol=1e-12
    )
    np.testing.assert_allclose(wrench_from_thrusts(NUMPY, tau, layout), configuration_matrix(layout) @ tau)


def test_standard_layout_shares_the_heavy_horizontals() -> None:
    """Standard BlueROV2: same 4 horizontal columns as the Heavy; verticals at the assumed (0, +-0.11, 0) m.

    With x = 0 the verticals produce no pitch moment, and the horizontals' pitch moment is 0.085 m times their
    surge force, so the 6 x 6 matrix has rank 5 (the Heavy's is 6).
    """
    Bs = configuration_matrix(standard_layout())
    Bh = configuration_matrix(heavy_layout())
    np.testing.assert_allclose(Bs[:, 0:4], Bh[:, 0:4], atol=EXACT_ATOL)
    np.testing.assert_allclose(Bs[:, 4], [0, 0, -1, -0.11, 0, 0], atol=EXACT_ATOL)
    np.testing.assert_allclose(Bs[:, 5], [0, 0, 1, -0.11, 0, 0], atol=EXACT_ATOL)
    assert np.linalg.matrix_rank(Bs) == 5
    assert np.linalg.matrix_rank(Bh) == 6


def test_mixed_models_thrusts_are_per_thruster() -> None:
    """With different models per thruster each thrust is its own model's map at its own inflow (spec 03)."""
    layout = heavy_layout(PropellerMap())[0:4] + heavy_layout(StaticPwmMap())[4:8]
    rng = np.random.default_rng(5)
    pwm = rng.uniform(1100.0, 1900.0, 8)
    nu = rng.normal(0.0, 0.3, 6)
    v_c = rng.normal(0.0, 0.1, 3)
    u_a = inflow_speeds(NUMPY, nu, v_c, layout)
    expected = [float(thrust(NUMPY, p, u, th.model, RHO)) for p, u, th in zip(pwm, u_a, layout, strict=True)]
    np.testing.assert_allclose(thruster_thrusts(NUMPY, pwm, nu, v_c, layout, RHO), expected, rtol=1e-12)
    # inflow by the definition u_a = t . (v + omega x p - v_c), one thruster at a time
    for u, th in zip(u_a, layout, strict=True):
        assert u == pytest.approx(
            float(th.direction @ (nu[0:3] + np.cross(nu[3:6], th.position) - v_c)), abs=1e-12
        )
