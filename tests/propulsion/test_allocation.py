"""Thrust allocation: wrench -> thrusts -> PWMs, with saturation reported honestly (spec 03, "Geometry")."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.errors import MurkitInputError, ParameterError
from murkit.propulsion import (
    PropellerMap,
    StaticPwmMap,
    ThrusterParams,
    allocate,
    allocation_matrix,
    configuration_matrix,
    dead_zone_edge_thrust,
    heavy_layout,
    standard_layout,
    thrust,
    thrust_limits,
)

RHO = 1000.0
#: Pseudo-inverse plus closed-form thrust inverse: round-off of a 6 x 8 solve on O(10) N thrusts.
WRENCH_ATOL = 1e-9
#: Hand value of the T200 thrust at 1900 us: 0.289 * 1000 * 0.076^4 * (3900.931376 / 60)^2 N (table P6).
T200_MAX_THRUST = 40.75550998


def test_achievable_wrench_is_reproduced_exactly() -> None:
    """Heavy, moderate wrench: B @ thrust = wrench, nothing saturates, PWMs reproduce the thrusts (spec 03).

    The wrenches are chosen so that no thrust falls into the dead-zone gap (|tau| < 0.241 N, which no PWM can
    produce); that precondition is asserted.
    """
    layout = heavy_layout()
    _, edge = dead_zone_edge_thrust(layout[0].model, RHO)
    for wrench in ([10.0, 5.0, -8.0, 0.3, -0.2, 1.0], [-20.0, 12.0, 30.0, -1.5, 2.0, -3.0]):
        alloc = allocate(np.array(wrench), layout, rho=RHO)
        B = configuration_matrix(layout)
        assert np.all(np.abs(allocation_matrix(B) @ np.array(wrench)) > edge)
        np.testing.assert_allclose(B @ alloc.thrust, wrench, atol=WRENCH_ATOL)
        np.testing.assert_allclose(alloc.wrench_achieved, wrench, atol=WRENCH_ATOL)
        np.testing.assert_allclose(alloc.wrench_error, 0.0, atol=WRENCH_ATOL)
        assert not alloc.saturated.any()
        produced = [
            float(thrust(NUMPY, p, 0.0, th.model, RHO)) for p, th in zip(alloc.pwm_us, layout, strict=True)
        ]
        np.testing.assert_allclose(produced, alloc.thrust, rtol=1e-12)
        assert np.all((alloc.pwm_us >= 1100.0) & (alloc.pwm_us <= 1900.0))


def test_unachievable_wrench_saturates_and_reports_the_achieved_wrench() -> None:
    """500 N surge exceeds the Heavy's ~115 N: thrusts clip at +-40.76 N, achieved = B @ clipped thrusts."""
    layout = heavy_layout()
    alloc = allocate(np.array([500.0, 0.0, 0.0, 0.0, 0.0, 0.0]), layout, rho=RHO)
    B = configuration_matrix(layout)
    assert alloc.saturated.any()
    np.testing.assert_allclose(alloc.wrench_achieved, B @ alloc.thrust, atol=1e-12)
    np.testing.assert_allclose(alloc.wrench_error, [500.0, 0, 0, 0, 0, 0] - B @ alloc.thrust, atol=1e-12)
    np.testing.assert_allclose(np.abs(alloc.thrust[alloc.saturated]), T200_MAX_THRUST, rtol=1e-9)
    # four horizontals at full thrust, each contributing 40.76 / sqrt 2 N of surge
    assert alloc.wrench_achieved[0] == pytest.approx(4.0 * T200_MAX_THRUST / np.sqrt(2.0), rel=1e-9)
    assert alloc.wrench_error[0] > 300.0


def test_thrust_limits_are_the_map_at_the_pwm_limits() -> None:
    """Limits = static thrust at pwm_min / pwm_max, zero inflow; reverse one scaled by the reverse ratio."""
    th = heavy_layout(PropellerMap(reverse_ratio=0.7))[0]
    lo, hi = thrust_limits(th, RHO)
    assert hi == pytest.approx(T200_MAX_THRUST, rel=1e-9)
    assert lo == pytest.approx(-0.7 * T200_MAX_THRUST, rel=1e-9)


def test_weighted_pseudo_inverse_is_the_constrained_minimum() -> None:
    """B_W^+ w minimises sum w_j tau_j^2 subject to B tau = w: compare with the KKT system solved directly."""
    B = configuration_matrix(heavy_layout())
    weights = np.array([1.0, 2.0, 3.0, 4.0, 0.5, 1.5, 2.5, 10.0])
    wrench = np.array([3.0, -2.0, 5.0, 0.2, 0.1, -0.4])
    n = B.shape[1]
    kkt = np.block([[2.0 * np.diag(weights), B.T], [B, np.zeros((6, 6))]])
    ref = np.linalg.solve(kkt, np.r_[np.zeros(n), wrench])[:n]
    np.testing.assert_allclose(allocation_matrix(B, weights) @ wrench, ref, atol=1e-12)


def test_rank_deficient_layout_gives_least_squares_wrench() -> None:
    """Standard BlueROV2 (rank 5) cannot make a pure pitch moment: it gets the least-squares fit.

    Normal equations: B^T (w - B tau) = 0 for the unsaturated least-squares solution.
    """
    layout = standard_layout()
    wrench = np.array([0.0, 0.0, 0.0, 0.0, 20.0, 0.0])
    alloc = allocate(wrench, layout, rho=RHO)
    B = configuration_matrix(layout)
    assert not alloc.saturated.any()
    np.testing.assert_allclose(B.T @ alloc.wrench_error, 0.0, atol=1e-9)
    assert alloc.wrench_error[4] > 19.0  # pitch is barely achieved ...
    assert alloc.wrench_achieved[0] != pytest.approx(0.0)  # ... and drags surge along (0.085 m arm)


def test_zero_wrench_gives_neutral_pwm_exactly() -> None:
    """No wrench -> every thruster at the neutral 1500 us, zero thrust (dead zone, spec 03)."""
    alloc = allocate(np.zeros(6), heavy_layout(), rho=RHO)
    assert np.all(alloc.pwm_us == 1500.0)
    assert np.all(alloc.thrust == 0.0)


def test_dead_zone_gap_is_rounded_to_the_nearer_thrust() -> None:
    """A single surge thruster cannot make 0.1 N (edge thrust 0.241 N): 0.1 -> 0 N, 0.2 -> 0.241 N (P6)."""
    th = ThrusterParams(name="t1", position=np.zeros(3), direction=np.array([1.0, 0.0, 0.0]))
    _, edge = dead_zone_edge_thrust(th.model, RHO)
    low = allocate(np.array([0.1, 0, 0, 0, 0, 0]), [th], rho=RHO)
    assert low.pwm_us[0] == 1500.0 and low.thrust[0] == 0.0
    assert low.wrench_error[0] == pytest.approx(0.1)
    high = allocate(np.array([0.2, 0, 0, 0, 0, 0]), [th], rho=RHO)
    assert 1525.0 < high.pwm_us[0] < 1525.0 + 1e-9
    assert high.thrust[0] == pytest.approx(edge, rel=1e-12)
    assert high.wrench_achieved[0] == pytest.approx(edge, rel=1e-12)


def test_bad_inputs_are_user_errors() -> None:
    """A malformed wrench or non-positive weights raise MurkitInputError (CLI exit 2), not a traceback."""
    layout = heavy_layout()
    with pytest.raises(MurkitInputError):
        allocate(np.zeros(5), layout)
    with pytest.raises(MurkitInputError):
        allocate(np.array([np.nan, 0, 0, 0, 0, 0]), layout)
    with pytest.raises(ParameterError):
        allocate(np.zeros(6), layout, weights=np.r_[np.ones(7), 0.0])


def test_mixed_thrust_models_are_each_inverted_with_their_own_map() -> None:
    """Static-map verticals (P2), T200 horizontals (P6): the wrench is met, each PWM gives its own thrust."""
    horizontal = heavy_layout(PropellerMap(reverse_ratio=0.7))[0:4]
    vertical = heavy_layout(StaticPwmMap())[4:8]
    layout = horizontal + vertical
    wrench = np.array([-20.0, 12.0, 30.0, -3.0, 4.0, -3.0])  # no thrust in a dead-zone gap (asserted)
    gap = np.r_[np.full(4, dead_zone_edge_thrust(layout[0].model, RHO)[1]), np.full(4, 0.93825)]
    assert np.all(np.abs(allocation_matrix(configuration_matrix(layout)) @ wrench) > gap)
    alloc = allocate(wrench, layout, rho=RHO)
    np.testing.assert_allclose(alloc.wrench_achieved, wrench, atol=WRENCH_ATOL)
    for p, t, th in zip(alloc.pwm_us, alloc.thrust, layout, strict=True):
        assert float(thrust(NUMPY, p, 0.0, th.model, RHO)) == pytest.approx(t, rel=1e-12)
