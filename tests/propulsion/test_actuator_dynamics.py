"""Optional actuator dynamics: thrust lag and DC motor model (spec 03), against analytic solutions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from murkit.backend import NUMPY
from murkit.errors import ParameterError
from murkit.propulsion import (
    DcMotorParams,
    PropellerMap,
    motor_rhs,
    propeller_torque,
    rpm_from_pwm,
    thrust_lag_rhs,
)

#: solve_ivp with rtol 1e-10 / atol 1e-12 against closed-form exponentials.
ODE_RTOL = 1e-7


def test_thrust_lag_follows_the_exponential_step_response() -> None:
    """``thrust_dot = (tau_s - thrust)/T`` from rest: thrust(t) = tau_s (1 - exp(-t/T)) (first-order lag)."""
    T, tau_s = 0.08, 12.0
    t_eval = np.linspace(0.0, 0.5, 11)
    sol = solve_ivp(
        lambda t, y: thrust_lag_rhs(NUMPY, y, tau_s, T),
        (0.0, 0.5),
        [0.0],
        t_eval=t_eval,
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_allclose(sol.y[0], tau_s * (1.0 - np.exp(-t_eval / T)), rtol=ODE_RTOL, atol=1e-9)


def test_thrust_lag_needs_a_positive_time_constant() -> None:
    """Time constant 0 means "static thrust" (no lag state); asking for a lag with it is a parameter error."""
    with pytest.raises(ParameterError):
        thrust_lag_rhs(NUMPY, 0.0, 1.0, 0.0)


def test_motor_constants_satisfy_ki_kt_equal_one() -> None:
    """``k_i k_t = 1`` (spec 03); 400 RPM/V is the assumed speed constant of the defaults."""
    motor = DcMotorParams()
    assert motor.k_i * motor.k_t == pytest.approx(1.0, rel=1e-15)
    assert motor.k_i * 60.0 / (2.0 * math.pi) == pytest.approx(400.0, rel=1e-12)


def test_motor_steady_state_is_the_quadratic_root() -> None:
    """With u_a = 0, ``omega_dot = 0`` is ``Q w^2 + (k_q k_t / R + k_f) w - k_q V / R = 0`` (spec 03).

    The assumed defaults put this at about the P6 map's top speed (3900.93 RPM at 1900 us), within 1 %.
    """
    m = DcMotorParams()
    V = 16.0
    b = m.k_q * m.k_t / m.R_m + m.k_f
    c = m.k_q * V / m.R_m
    w_ss = (-b + math.sqrt(b * b + 4.0 * m.Q_absw_w * c)) / (2.0 * m.Q_absw_w)
    assert float(motor_rhs(NUMPY, w_ss, V, 0.0, m)) == pytest.approx(0.0, abs=1e-9)
    assert float(motor_rhs(NUMPY, 0.9 * w_ss, V, 0.0, m)) > 0.0  # stable: accelerates below ...
    assert float(motor_rhs(NUMPY, 1.1 * w_ss, V, 0.0, m)) < 0.0  # ... and decelerates above
    p6_top = float(rpm_from_pwm(NUMPY, 1900.0, PropellerMap())) * 2.0 * math.pi / 60.0
    assert w_ss == pytest.approx(p6_top, rel=0.01)


def test_motor_without_propeller_is_a_first_order_system() -> None:
    """With Q = 0 the motor is linear: w(t) = w_ss (1 - exp(-t/T)) (spec 03, analytic).

    With a = k_q k_t / R + k_f: T = J / a and w_ss = k_q V / (R a).
    """
    m = dataclasses.replace(DcMotorParams(), Q_absw_w=0.0, Q_wu=0.0)
    V = 5.0
    a = m.k_q * m.k_t / m.R_m + m.k_f
    T = m.J_m / a
    w_ss = m.k_q * V / m.R_m / a
    t_eval = np.linspace(0.0, 5.0 * T, 11)
    sol = solve_ivp(
        lambda t, y: motor_rhs(NUMPY, y, V, 0.0, m),
        (0.0, t_eval[-1]),
        [0.0],
        t_eval=t_eval,
        rtol=1e-10,
        atol=1e-9,
    )
    np.testing.assert_allclose(sol.y[0], w_ss * (1.0 - np.exp(-t_eval / T)), rtol=ODE_RTOL, atol=1e-6)


def test_propeller_torque_drops_with_forward_inflow() -> None:
    """``Q_p = Q_|w|w |w| w - Q_wu w u_a`` (spec 03), by hand at w = 300 rad/s, u_a = 0 and 1 m/s."""
    m = DcMotorParams(Q_absw_w=2.0e-6, Q_wu=1.0e-4)
    assert float(propeller_torque(NUMPY, 300.0, 0.0, m)) == pytest.approx(0.18, rel=1e-12)
    assert float(propeller_torque(NUMPY, 300.0, 1.0, m)) == pytest.approx(0.18 - 0.03, rel=1e-12)
    assert float(propeller_torque(NUMPY, -300.0, 0.0, m)) == pytest.approx(-0.18, rel=1e-12)


def test_motor_parameters_are_validated() -> None:
    """Non-positive inertia or resistance are parameter errors naming the key."""
    with pytest.raises(ParameterError) as err:
        DcMotorParams(R_m=0.0)
    assert err.value.key == "R_m"
    with pytest.raises(ParameterError):
        DcMotorParams(k_f=-1.0)
