"""Thrust chain of one thruster against the spec's formulas and tables (spec 03, P2, P6).

Every expected value below is either a literal computed by hand from the spec's formula (written out next to
it) or an identity the spec states (``K_T = 4 pi^2 tau / (rho |w| w D^4)`` must give the measured line back).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.propulsion import (
    PropellerMap,
    StaticPwmMap,
    bollard_thrust,
    dead_zone_edge_thrust,
    in_dead_zone,
    propeller_thrust,
    pwm_from_thrust,
    rad_s_from_rpm,
    rpm_from_pwm,
    rpm_from_rad_s,
    shaft_speed_from_pwm,
    static_pwm_thrust,
    thrust,
    thrust_coefficients,
)

RHO = 1000.0  # fresh-water tank of the source (spec 06, "Environment")
#: Closed-form expressions evaluated in float64: only round-off separates them.
EXACT_RTOL = 1e-12
#: Hand-computed literals below are quoted to 10 significant digits.
LITERAL_RTOL = 1e-9
#: The propeller map's edge thrust is evaluated one float above the edge, where the RPM slope is infinite
#: (see the test's docstring): 7.7e-7 relative.
EDGE_RTOL = 2e-6

T200 = PropellerMap()  # table P6 defaults
SPHERE = StaticPwmMap()  # table P2 thruster on the sphere hull


def test_propeller_law_reproduces_measured_kt_line() -> None:
    """Backing out ``K_T = 4 pi^2 tau / (rho |w| w D^4)`` from the thrust gives ``0.289 - 0.24 J`` (spec 03).

    ``J = 2 pi u_a / (w D)``; checked forward and reverse, with inflow from either side.
    """
    D = 0.076
    for omega in (-400.0, -120.0, -30.0, 30.0, 120.0, 400.0):
        for u_a in (-1.5, -0.3, 0.0, 0.4, 1.0, 2.5):
            tau = float(propeller_thrust(NUMPY, omega, u_a, T200, RHO))
            K_T = 4.0 * math.pi**2 * tau / (RHO * abs(omega) * omega * D**4)
            J = 2.0 * math.pi * u_a / (omega * D)
            assert K_T == pytest.approx(0.289 - 0.24 * J, rel=EXACT_RTOL, abs=1e-15)


def test_thrust_coefficients_hand_values() -> None:
    """``T_|w|w = 0.289 rho D^4 / (4 pi^2)``, ``T_|w|u = -0.24 rho D^3 / (2 pi)``, D = 0.076 m (spec 03, P6).

    By hand: 0.289 * 1000 * 0.076^4 / 39.4784176 = 2.442263254e-4 N s^2;
    -0.24 * 1000 * 0.076^3 / 6.283185307 = -1.676764807e-2 N s^2/m.
    """
    T_ww, T_wu = thrust_coefficients(T200, RHO)
    assert T_ww == pytest.approx(2.442263254e-4, rel=LITERAL_RTOL)
    assert T_wu == pytest.approx(-1.676764807e-2, rel=LITERAL_RTOL)


def test_thrust_drops_with_forward_inflow() -> None:
    """At fixed PWM the thrust falls linearly as the axial inflow grows, slope ``T_|w|u |w|`` (spec 03).

    PWM 1700 us: RPM = 194.52 * 175^0.4924 + 299.98 = 2774.187939 (by hand), so the slope is
    -1.676764807e-2 * 2774.187939 * 2 pi / 60 N per m/s.
    """
    u_a = np.linspace(0.0, 2.0, 9)
    tau = np.array([float(thrust(NUMPY, 1700.0, u, T200, RHO)) for u in u_a])
    assert np.all(np.diff(tau) < 0.0)
    slope = -1.676764807e-2 * 2774.187939 * 2.0 * math.pi / 60.0
    np.testing.assert_allclose(np.diff(tau) / np.diff(u_a), slope, rtol=LITERAL_RTOL)


def test_bollard_map_is_the_propeller_law_without_inflow() -> None:
    """``tau = K_T rho D^4 |n| n`` (n in rev/s) equals the propeller law at ``u_a = 0`` (spec 03, P6).

    At 1900 us, by hand: n = 3900.931376 / 60 rev/s, tau = 0.289 * 1000 * 0.076^4 * n^2 = 40.75550999 N.
    """
    for pwm in (1100.0, 1300.0, 1600.0, 1900.0):
        omega = shaft_speed_from_pwm(NUMPY, pwm, T200)
        assert float(bollard_thrust(NUMPY, omega, T200, RHO)) == pytest.approx(
            float(thrust(NUMPY, pwm, 0.0, T200, RHO)), rel=EXACT_RTOL
        )
    assert float(thrust(NUMPY, 1900.0, 0.0, T200, RHO)) == pytest.approx(40.75550999, rel=LITERAL_RTOL)


@pytest.mark.parametrize("model", [T200, SPHERE], ids=["propeller", "static"])
def test_dead_zone_gives_exactly_zero(model: PropellerMap | StaticPwmMap) -> None:
    """Within 1500 +- 25 us (edges included) the thruster does nothing, whatever the inflow (spec 03, P6)."""
    inside = np.array([1475.0, 1476.0, 1490.0, 1499.99, 1500.0, 1510.0, 1524.999, 1525.0])
    for u_a in (-1.0, 0.0, 1.5):
        tau = thrust(NUMPY, inside, np.full(inside.shape, u_a), model, RHO)
        assert np.all(tau == 0.0)
    assert np.all(in_dead_zone(NUMPY, inside, model))
    outside = np.array([1474.999, 1525.001])
    tau_out = thrust(NUMPY, outside, np.zeros(2), model, RHO)
    assert tau_out[0] < 0.0 < tau_out[1]
    assert not np.any(in_dead_zone(NUMPY, outside, model))


def test_rpm_map_hand_values() -> None:
    """``RPM = 194.52 (PWM - 1525)^0.4924 + 299.98``, mirrored below 1475 us (table P6), by hand.

    1526: 194.52 * 1 + 299.98 = 494.50; 1600: 194.52 * 75^0.4924 + 299.98 = 1930.193281;
    1700: 2774.187939; 1900: 194.52 * 375^0.4924 + 299.98 = 3900.931376; 1400 and 1100 mirror 1600 and 1900.
    """
    pwm = np.array([1526.0, 1600.0, 1700.0, 1900.0, 1400.0, 1100.0, 1474.0])
    expected = np.array([494.50, 1930.193281, 2774.187939, 3900.931376, -1930.193281, -3900.931376, -494.50])
    np.testing.assert_allclose(rpm_from_pwm(NUMPY, pwm, T200), expected, rtol=LITERAL_RTOL)


def test_rpm_rad_s_conversion() -> None:
    """60 RPM is one revolution per second, 2 pi rad/s; the two conversions are inverse."""
    assert rad_s_from_rpm(60.0) == pytest.approx(2.0 * math.pi, rel=EXACT_RTOL)
    assert rpm_from_rad_s(rad_s_from_rpm(1234.5)) == pytest.approx(1234.5, rel=EXACT_RTOL)


def test_static_pwm_map_hand_values() -> None:
    """``tau = K_L dPWM + K_Q |dPWM| dPWM`` with K_L = 3.123e-2, K_Q = 2.52e-4 (table P2), by hand.

    dPWM 100: 3.123 + 2.52 = 5.643 N; 400: 12.492 + 40.32 = 52.812 N; 26: 0.81198 + 0.170352 = 0.982332 N.
    """
    pwm = np.array([1600.0, 1900.0, 1526.0, 1400.0, 1100.0])
    expected = np.array([5.643, 52.812, 0.982332, -5.643, -52.812])
    np.testing.assert_allclose(static_pwm_thrust(NUMPY, pwm, SPHERE), expected, rtol=EXACT_RTOL)


@pytest.mark.parametrize(
    "model",
    [PropellerMap(reverse_ratio=0.7), StaticPwmMap(reverse_ratio=0.7)],
    ids=["propeller", "static"],
)
def test_reverse_thrust_is_weaker_by_the_reverse_ratio(model: PropellerMap | StaticPwmMap) -> None:
    """T200: about 30 % less thrust in reverse (spec 07): ``tau(1500 - d) = -0.7 tau(1500 + d)``.

    The forward thrust is the symmetric model's.
    """
    symmetric = PropellerMap() if isinstance(model, PropellerMap) else StaticPwmMap()
    for d in (26.0, 100.0, 250.0, 400.0):
        fwd = float(thrust(NUMPY, 1500.0 + d, 0.0, model, RHO))
        rev = float(thrust(NUMPY, 1500.0 - d, 0.0, model, RHO))
        assert rev == pytest.approx(-0.7 * fwd, rel=EXACT_RTOL)
        assert fwd == pytest.approx(float(thrust(NUMPY, 1500.0 + d, 0.0, symmetric, RHO)), rel=EXACT_RTOL)


@pytest.mark.parametrize(
    "model",
    [
        PropellerMap(),
        PropellerMap(reverse_ratio=0.7),
        StaticPwmMap(),
        StaticPwmMap(reverse_ratio=0.7, K_L=0.0),
    ],
    ids=["propeller", "propeller-asym", "static", "static-quadratic-asym"],
)
def test_pwm_inverse_round_trips(model: PropellerMap | StaticPwmMap) -> None:
    """thrust -> PWM -> thrust and PWM -> thrust -> PWM are identities outside the dead zone (spec 03)."""
    lo_edge, hi_edge = dead_zone_edge_thrust(model, RHO)
    hi = float(thrust(NUMPY, 1900.0, 0.0, model, RHO))
    lo = float(thrust(NUMPY, 1100.0, 0.0, model, RHO))
    taus = np.concatenate([np.linspace(lo, lo_edge, 25), np.linspace(hi_edge, hi, 25)])
    back = thrust(NUMPY, pwm_from_thrust(taus, model, RHO), np.zeros(taus.shape), model, RHO)
    np.testing.assert_allclose(back, taus, rtol=EXACT_RTOL)
    pwm = np.concatenate([np.linspace(1100.0, 1474.0, 20), np.linspace(1526.0, 1900.0, 20)])
    tau = thrust(NUMPY, pwm, np.zeros(pwm.shape), model, RHO)
    np.testing.assert_allclose(pwm_from_thrust(tau, model, RHO), pwm, rtol=EXACT_RTOL)


@pytest.mark.parametrize("model", [T200, SPHERE], ids=["propeller", "static"])
def test_pwm_inverse_at_zero_and_tiny_thrust(model: PropellerMap | StaticPwmMap) -> None:
    """0 N -> neutral PWM exactly; a tiny thrust -> the first PWM just outside the dead zone (spec 03, P6)."""
    assert float(pwm_from_thrust(0.0, model, RHO)) == 1500.0
    up = float(pwm_from_thrust(1e-9, model, RHO))
    down = float(pwm_from_thrust(-1e-9, model, RHO))
    assert 1525.0 < up < 1525.0 + 1e-9
    assert 1475.0 - 1e-9 < down < 1475.0
    assert float(thrust(NUMPY, up, 0.0, model, RHO)) > 0.0
    assert float(thrust(NUMPY, down, 0.0, model, RHO)) < 0.0


def test_dead_zone_edge_thrust_hand_values() -> None:
    """Smallest nonzero thrusts: T200 at 299.98 RPM, static map at dPWM = 25 us (P6, P2), by hand.

    Propeller: 2.442263254e-4 * (299.98 * 2 pi / 60)^2 = 0.2410095838 N; static: 0.78075 + 0.1575 = 0.93825 N.
    The edge thrust is evaluated at the first float above 1525 us, which adds 194.52 * (2.3e-13)^0.4924 =
    1.2e-4 RPM (the map's slope is infinite at the edge): 7.7e-7 relative in thrust, hence ``EDGE_RTOL``.
    """
    lo, hi = dead_zone_edge_thrust(T200, RHO)
    assert hi == pytest.approx(0.2410095838, rel=EDGE_RTOL)
    assert lo == pytest.approx(-0.2410095838, rel=EDGE_RTOL)
    assert hi > 0.2410095838
    lo_s, hi_s = dead_zone_edge_thrust(SPHERE, RHO)
    assert hi_s == pytest.approx(0.93825, rel=LITERAL_RTOL)
    assert lo_s == pytest.approx(-0.93825, rel=LITERAL_RTOL)


def test_unknown_thrust_model_is_rejected() -> None:
    """The dispatcher knows exactly the two models of spec 03; anything else is a programming error."""
    with pytest.raises(TypeError):
        thrust(NUMPY, 1600.0, 0.0, object(), RHO)  # type: ignore[arg-type]
