"""The asymmetric, voltage-dependent power-law thrust map (murkit.propulsion.power_law; issue 16).

Reference: the map's own definition (module docstring of :mod:`murkit.propulsion.power_law`) -- these are
checks of the code against its own model (algebraic properties, NumPy against CasADi, inverse against
forward). The map fitted on Blue Robotics' published T200 table is checked against the world in
tests/sysid/test_sysid_power_law.py.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from murkit.backend import CASADI, NUMPY
from murkit.errors import ParameterError
from murkit.propulsion import (
    PowerLawMap,
    PropellerMap,
    power_law_current,
    power_law_electrical_power,
    pwm_from_thrust,
    thrust,
    thrust_map_table,
    voltage_note,
)
from murkit.propulsion.power_law import PowerLaw

ROUND_OFF = 1e-9
"""Relative tolerance of exact identities evaluated in floating point."""

MAP = PowerLawMap.from_laws(
    PowerLaw(gain=7.0, gain_per_V=0.05, gain_per_V2=-0.002, edge_us=16.0, edge_per_V=-2.0, exponent=1.5),
    PowerLaw(gain=5.5, gain_per_V=0.04, edge_us=18.0, edge_per_V=-1.5, exponent=1.45, exponent_per_V=0.01),
    forward_current=PowerLaw(gain=1.2, edge_us=17.0, exponent=2.3),
    reverse_current=PowerLaw(gain=0.9, edge_us=8.0, exponent=2.4),
    nominal_voltage_V=16.0,
    voltage_min_V=12.0,
    voltage_max_V=20.0,
)
"""An asymmetric map with voltage terms in every direction (values of the order of the T200's)."""


def test_zero_at_neutral_and_inside_the_edges_sign_by_direction() -> None:
    """Own model: 0 N at neutral and within each edge; positive above neutral, negative below."""
    pwm = np.array([1500.0, 1484.0, 1510.0, 1516.0, 1600.0, 1400.0, 1900.0, 1100.0])
    tau = thrust(NUMPY, pwm, np.zeros(pwm.size), MAP, 1000.0)
    assert tau[0] == 0.0 and tau[1] == 0.0 and tau[2] == 0.0 and tau[3] == 0.0
    assert np.all(tau[[4, 6]] > 0.0) and np.all(tau[[5, 7]] < 0.0)
    # the gain is the thrust 100 us beyond the edge at the nominal voltage
    assert thrust(NUMPY, np.array([1500.0 + 16.0 + 100.0]), np.zeros(1), MAP, 1000.0)[0] == pytest.approx(7.0)
    assert thrust(NUMPY, np.array([1500.0 - 18.0 - 100.0]), np.zeros(1), MAP, 1000.0)[0] == pytest.approx(
        -5.5
    )


def test_numpy_and_casadi_agree() -> None:
    """Own model: the CasADi graph of the same function gives the NumPy values (one physics, two backends)."""
    pwm = np.linspace(1100.0, 1900.0, 41)
    sym = ca.SX.sym("pwm", pwm.size)
    f = ca.Function("t", [sym], [thrust(CASADI, sym, ca.DM.zeros(pwm.size), MAP, 1000.0, 14.0)])
    np.testing.assert_allclose(
        np.array(f(pwm)).ravel(), thrust(NUMPY, pwm, np.zeros(pwm.size), MAP, 1000.0, 14.0), rtol=1e-12
    )


@pytest.mark.parametrize("voltage", [12.0, 14.8, 16.0, 20.0])
def test_inverse_reproduces_the_command(voltage: float) -> None:
    """Own model: pwm_from_thrust(thrust(PWM)) = PWM outside the edges, at any voltage in range."""
    pwm = np.concatenate([np.linspace(1100.0, 1470.0, 30), np.linspace(1530.0, 1900.0, 30)])
    tau = thrust(NUMPY, pwm, np.zeros(pwm.size), MAP, 1000.0, voltage)
    back = pwm_from_thrust(tau, MAP, 1000.0, voltage)
    np.testing.assert_allclose(back, pwm, rtol=ROUND_OFF)
    assert pwm_from_thrust(np.array([0.0]), MAP, 1000.0, voltage)[0] == 1500.0


def test_voltage_is_clamped_to_the_fitted_range_and_flagged() -> None:
    """Own model: a voltage outside [min, max] is evaluated at the nearest end, and the note says so."""
    pwm = np.array([1800.0])
    at_max = thrust(NUMPY, pwm, np.zeros(1), MAP, 1000.0, 20.0)
    assert thrust(NUMPY, pwm, np.zeros(1), MAP, 1000.0, 25.0)[0] == at_max[0]
    assert voltage_note(MAP, 18.0) is None
    note = voltage_note(MAP, 25.0)
    assert note is not None and "12..20 V" in note and "20 V" in note
    assert "no voltage dependence" in str(voltage_note(PropellerMap(), 12.0))
    # higher voltage, more thrust (this map's gains grow with the voltage)
    assert thrust(NUMPY, pwm, np.zeros(1), MAP, 1000.0, 12.0)[0] < at_max[0]


def test_table_grid_and_current_power() -> None:
    """Own model: the table has the manufacturer's grid; electrical power is V times the current law."""
    pwm, tau, note = thrust_map_table(MAP, voltage_V=14.0)
    assert note is None and pwm.size == 201 and pwm[0] == 1100.0 and pwm[-1] == 1900.0
    np.testing.assert_array_equal(np.diff(pwm), 4.0)
    np.testing.assert_allclose(tau, thrust(NUMPY, pwm, np.zeros(201), MAP, 1000.0, 14.0), rtol=0.0)
    i = power_law_current(pwm, MAP, 14.0)
    assert np.all(i >= 0.0) and i[100] == 0.0
    np.testing.assert_allclose(power_law_electrical_power(pwm, MAP, 14.0), 14.0 * i, rtol=ROUND_OFF)
    assert i[-1] == pytest.approx(1.2 * ((400.0 - 17.0) / 100.0) ** 2.3)


def test_invalid_maps_are_refused_naming_the_key() -> None:
    """Own model: the checks of PowerLawMap name the field."""
    with pytest.raises(ParameterError, match="reverse_gain"):
        PowerLawMap(reverse_gain=0.0)
    with pytest.raises(ParameterError, match="nominal_voltage_V"):
        PowerLawMap(nominal_voltage_V=22.0, voltage_min_V=10.0, voltage_max_V=20.0)
    with pytest.raises(ParameterError, match="no current law"):
        power_law_current(1700.0, PowerLawMap())
