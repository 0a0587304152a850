"""Fit of the asymmetric, voltage-dependent power-law thruster map (murkit.sysid.power_law_fit; issue 16).

Two kinds of check, said per test:

- **against the world**: Blue Robotics' published T200 bollard table (``T200 Public Performance Data 10-20V,
  September 2019``, shipped as ``murkit/sysid/data/t200_bluerobotics_2019.csv``; provenance in the data
  README): the fitted map must be within 1.5 % RMS of peak thrust at each voltage, its reverse/forward ratio
  within 3 % of the table's, and a fit on some voltages must predict the voltages between them within 3 %
  (the figures issue 16 asks for).
- **against its own model**: points made from a known asymmetric, voltage-dependent PowerLawMap with
  Gaussian noise (seeded); the 95 % intervals must contain the coefficients they were made with.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.propulsion.power_law import PowerLaw, PowerLawMap, power_law_thrust
from murkit.sysid.data import read_steady_points
from murkit.sysid.power_law_fit import PowerLawFitError, cross_voltage_rms, fit_power_law_map

RMS_TARGET = 0.015
"""Issue 16: fitted map within 1.5 % RMS of peak thrust at each voltage of the fit."""
RATIO_TARGET = 0.03
"""Issue 16: reverse/forward ratio within 3 % (relative) of the table's."""
SIMULTANEOUS = 1.0 - 0.05 / 18
"""Per-coefficient level of 95 % simultaneous intervals on the 18 coefficients of a map (Bonferroni)."""
CROSS_TARGET = 0.03
"""Issue 16: a fit on some voltages predicts the others within 3 % RMS of their peak."""


@pytest.fixture(scope="module")
def table() -> object:
    path = resources.files("murkit.sysid") / "data" / "t200_bluerobotics_2019.csv"
    return read_steady_points(str(path))


def test_published_table_fitted_within_targets(table) -> None:  # type: ignore[no-untyped-def]
    """World: per-voltage RMS < 1.5 % of peak; reverse/forward ratio within 3 % of the table's."""
    fit = fit_power_law_map(table.pwm_us, table.thrust, voltage_V=table.voltage_V, current_A=table.current_A)
    assert fit.voltages == (10.0, 12.0, 16.0, 18.0, 20.0)
    for v, rms in fit.rms_fraction.items():
        assert rms < RMS_TARGET, (v, rms)
    for v, ratio in fit.reverse_ratio_data.items():
        assert 0.74 < ratio < 0.80  # the table itself: reverse at 0.75..0.79 of forward
        assert abs(fit.reverse_ratio_fit[v] / ratio - 1.0) < RATIO_TARGET, v
    assert fit.model.has_current and fit.model.voltage_min_V == 10.0 and fit.model.voltage_max_V == 20.0


@pytest.mark.parametrize(
    ("train", "held_out"),
    [
        ((10.0, 16.0, 20.0), (12.0, 18.0)),
        ((10.0, 12.0, 18.0, 20.0), (16.0,)),
        ((12.0, 16.0, 20.0), (18.0,)),
    ],
)
def test_published_table_predicted_across_voltages(table, train, held_out) -> None:  # type: ignore[no-untyped-def]
    """World: fitted on some voltages, the map predicts the table at the voltages between them within 3 %."""
    rms = cross_voltage_rms(table.pwm_us, table.thrust, table.voltage_V, train)
    for v in held_out:  # between the fitted voltages; outside them the map is clamped and flagged
        assert rms[v] < CROSS_TARGET, (v, rms[v])


def test_synthetic_asymmetric_voltage_dependent_truth_recovered_within_intervals() -> None:
    """Own model: points from a known map (3 voltages, 0.2 N noise, seed 1601) -> intervals contain the truth.

    Eighteen coefficients are checked at once, so the intervals are simultaneous ones (Bonferroni: each at
    1 - 0.05 / 18); at 95 % each, some coefficient would miss in most seeds by design.
    """
    truth = PowerLawMap.from_laws(
        PowerLaw(
            gain=7.0,
            gain_per_V=0.08,
            gain_per_V2=-0.004,
            edge_us=15.0,
            edge_per_V=-1.0,
            exponent=1.5,
            exponent_per_V=0.02,
            exponent_per_V2=0.002,
        ),
        PowerLaw(
            gain=5.4,
            gain_per_V=0.07,
            gain_per_V2=-0.003,
            edge_us=20.0,
            edge_per_V=-1.5,
            exponent=1.42,
            exponent_per_V=0.015,
            exponent_per_V2=0.001,
        ),
        nominal_voltage_V=16.0,
        voltage_min_V=12.0,
        voltage_max_V=20.0,
    )
    rng = np.random.default_rng(1601)
    pwm = np.tile(np.arange(1100.0, 1901.0, 8.0), 3)
    volts = np.repeat([12.0, 16.0, 20.0], pwm.size // 3)
    tau = np.concatenate([power_law_thrust(NUMPY, pwm[volts == v], truth, v) for v in (12.0, 16.0, 20.0)])
    tau = tau + np.where(tau != 0.0, rng.normal(0.0, 0.2, tau.size), 0.0)
    fit = fit_power_law_map(
        pwm, tau, voltage_V=volts, nominal_voltage_V=16.0, outlier_alpha=None, confidence=SIMULTANEOUS
    )
    for direction_fit in fit.thrust_fits:
        law = truth.law(direction_fit.direction)
        true = [
            np.log(law.gain),
            law.gain_per_V,
            law.gain_per_V2,
            law.edge_us,
            law.edge_per_V,
            law.edge_per_V2,
            law.exponent,
            law.exponent_per_V,
            law.exponent_per_V2,
        ]
        f = direction_fit.fit
        for k, name in enumerate(f.names):
            assert f.ci_low[k] <= true[k] <= f.ci_high[k], (
                direction_fit.direction,
                name,
                f.params[k],
                true[k],
            )


def test_unphysical_tables_are_refused_with_the_cause() -> None:
    """Own model: noise without a law fails the R^2 floor; a thrust against its command's sign is refused."""
    rng = np.random.default_rng(1602)
    pwm = np.arange(1100.0, 1901.0, 20.0)
    noise = np.sign(pwm - 1500.0) * np.abs(rng.normal(5.0, 3.0, pwm.size))
    with pytest.raises(PowerLawFitError, match="R\\^2"):
        fit_power_law_map(pwm, noise, voltage_V=16.0)
    tau = np.sign(pwm - 1500.0) * np.abs(pwm - 1500.0) / 10.0
    tau[3] = -tau[3]
    with pytest.raises(PowerLawFitError, match="wrong sign"):
        fit_power_law_map(pwm, tau, voltage_V=16.0)
