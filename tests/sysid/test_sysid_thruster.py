"""Thruster identification (spec 03 "Propulsion chain" and step 5; table P6): the K_T / J definitions against the
spec's propeller law, exact recovery of the maps from noise-free data, recovery within the intervals with
noise, the static-map comparison, the thrust-loss map and interval coverage of K_T(J)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from murkit.sysid import synthetic as S
from murkit.sysid.pipeline import identify_thruster
from murkit.sysid.thruster_fit import advance_ratio, fit_kt, fit_rpm_map, fit_static_maps, thrust_coefficient

EXACT_RTOL = 1e-9
"""Noise-free data: solver round-off only."""
RHO = 1000.0
D = 0.076


def test_kt_and_j_definitions_reproduce_the_spec_propeller_law() -> None:
    """tau = T_ww |w| w + T_wu |w| u_a with T_ww = a0 rho D^4 / (4 pi^2), T_wu = a1 rho D^3 / (2 pi) (omega in
    rad/s) must give K_T(J) = a0 + a1 J with murkit's K_T = tau / (rho n^2 D^4), J = u_a / (n D)."""
    a0, a1 = S.P6_KT
    rpm, u_a = 2400.0, 0.6
    w = 2 * math.pi * rpm / 60
    tau = a0 * RHO * D**4 / (4 * math.pi**2) * abs(w) * w + a1 * RHO * D**3 / (2 * math.pi) * abs(w) * u_a
    J = float(advance_ratio(u_a, rpm, D))
    assert J == pytest.approx(2 * math.pi * u_a / (w * D))
    assert float(thrust_coefficient(tau, rpm, RHO, D)) == pytest.approx(a0 + a1 * J, rel=1e-12)


def test_rpm_map_of_table_p6_is_recovered_exactly_from_noise_free_points() -> None:
    """Points on RPM = 194.52 x^0.4924 + 299.98 (mirrored in reverse) give back (a, b, c); dead-zone points are
    left out."""
    pwm = np.array([1100, 1200, 1300, 1400, 1450, 1500, 1550, 1600, 1700, 1800, 1900], dtype=float)
    fit = fit_rpm_map(pwm, S.rpm_of_pwm(pwm)).fit
    np.testing.assert_allclose(fit.params, S.P6_RPM_MAP, rtol=EXACT_RTOL)
    assert fit.y.size == 10


def test_static_maps_pick_the_map_the_data_were_made_with() -> None:
    """Bollard data made with the table-P2 PWM map: K_L, K_Q recovered exactly and the PWM map wins on R^2; made
    with tau = 0.289 rho D^4 |n| n: K_T0 recovered exactly and the quadratic-RPM map wins."""
    pwm = np.array([p for p in range(1100, 1901, 50) if abs(p - 1500) > 25], dtype=float)
    rpm = S.rpm_of_pwm(pwm)
    d = pwm - 1500
    tau_pwm = S.P2_STATIC_MAP[0] * d + S.P2_STATIC_MAP[1] * np.abs(d) * d
    res = fit_static_maps(pwm, tau_pwm, rpm, rho=RHO, diameter=D)
    np.testing.assert_allclose(res.pwm.params, S.P2_STATIC_MAP, rtol=EXACT_RTOL)
    assert res.better == "pwm" and res.r2_pwm == pytest.approx(1.0) and res.r2_quadratic_rpm < 0.99
    n = rpm / 60
    tau_kt = S.BOLLARD_KT0 * RHO * D**4 * np.abs(n) * n
    res = fit_static_maps(pwm, tau_kt, rpm, rho=RHO, diameter=D)
    assert res.quadratic_rpm is not None
    assert res.quadratic_rpm.params[0] == pytest.approx(S.BOLLARD_KT0, rel=EXACT_RTOL)
    assert res.better == "quadratic_rpm"


def test_noise_free_bollard_and_tow_recover_every_map_exactly(bollard_runs, tow_runs) -> None:
    """Noise-free bollard pull + thruster tows (4 thrusters at 45 deg, table P4 hull drag): RPM map, K_L/K_Q and
    K_T(J) = 0.289 - 0.24 J to solver tolerance; the loss map equals the difference of the truth's thrusts."""
    res = identify_thruster(
        bollard_runs(S.bollard_dataset(noise=None)),
        tow_runs(S.thruster_tow_dataset(noise=None)),
        hull=S.P4_DRAG["surge"],
        thruster_count=S.TOW_THRUSTERS,
        axis_cos=S.TOW_AXIS_COS,
    )
    assert res.rpm_fit is not None and res.static_maps is not None and res.kt_fit is not None
    np.testing.assert_allclose(res.rpm_fit.fit.params, S.P6_RPM_MAP, rtol=EXACT_RTOL)
    np.testing.assert_allclose(res.static_maps.pwm.params, S.P2_STATIC_MAP, rtol=EXACT_RTOL)
    np.testing.assert_allclose(res.kt_fit.fit.params, S.P6_KT, rtol=EXACT_RTOL)
    lm = res.loss_map
    assert lm is not None
    expected = S.thrust_per_thruster(lm.pwm_us[:, None], 0.0) - S.thrust_per_thruster(
        lm.pwm_us[:, None], lm.u_a[None, :]
    )
    np.testing.assert_allclose(lm.loss, expected, rtol=1e-7, atol=1e-9)


def test_noisy_shipped_seeds_recover_every_map_within_its_interval(bollard_runs, tow_runs) -> None:
    """Shipped seeds (noise on thrust, RPM, load cells, speed): truth inside each 95 % interval, and the loss map's
    band contains the true loss at every grid point."""
    res = identify_thruster(
        bollard_runs(S.bollard_dataset()),
        tow_runs(S.thruster_tow_dataset()),
        hull=S.P4_DRAG["surge"],
        thruster_count=S.TOW_THRUSTERS,
        axis_cos=S.TOW_AXIS_COS,
    )
    assert res.rpm_fit is not None and res.static_maps is not None and res.kt_fit is not None
    for fit, truth in (
        (res.rpm_fit.fit, S.P6_RPM_MAP),
        (res.static_maps.pwm, S.P2_STATIC_MAP),
        (res.kt_fit.fit, S.P6_KT),
    ):
        assert np.all((fit.ci_low <= np.array(truth)) & (np.array(truth) <= fit.ci_high)), (
            fit.names,
            fit.params,
        )
    assert res.static_maps.better == "pwm"
    lm = res.loss_map
    assert lm is not None
    true_loss = S.thrust_per_thruster(lm.pwm_us[:, None], 0.0) - S.thrust_per_thruster(
        lm.pwm_us[:, None], lm.u_a[None, :]
    )
    assert np.all((lm.loss_low <= true_loss + 1e-12) & (true_loss <= lm.loss_high + 1e-12))


def test_kt_interval_coverage_across_seeds() -> None:
    """200 seeds of Gaussian K_T points on the table-P6 line with known variances: coverage counts of alpha0 and
    alpha1 in the 99.9 % binomial band of Bin(200, 0.95), [179, 198]."""
    J = np.tile(np.linspace(0.0, 0.3, 5), 4)
    sig = 0.002 * (1 + J)
    truth = np.array(S.P6_KT)
    hits = np.zeros(2, dtype=int)
    n_seeds = 200
    for seed in range(n_seeds):
        rng = np.random.default_rng(7000 + seed)
        KT = truth[0] + truth[1] * J + sig * rng.standard_normal(J.size)
        fit = fit_kt(J, KT, variances=sig**2).fit
        hits += (fit.ci_low <= truth) & (truth <= fit.ci_high)
    lo = stats.binom.ppf(0.0005, n_seeds, 0.95)
    hi = stats.binom.isf(0.0005, n_seeds, 0.95)
    assert np.all((hits >= lo) & (hits <= hi)), hits


def test_tows_without_hull_drag_are_refused(tow_runs) -> None:
    """Thrust from a tow needs the hull drag (spec 03 step 5: thrust = measured + bracket + hull drag)."""
    with pytest.raises(ValueError, match="hull drag"):
        identify_thruster([], tow_runs(S.thruster_tow_dataset(noise=None)))
