"""Free-decay fit (spec 03 step 6) on a stand-in model: a damped roll pendulum integrated with scipy, so the
machinery is tested independently of the morphology simulator (which injects its own ``simulate_roll``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.integrate import odeint

from murkit.sysid.free_decay import DecayRecord, identify_free_decay

INERTIA = 0.5
"""Roll inertia of the stand-in (rigid + added), kg m^2."""
BUOYANCY = 100.0
"""Buoyancy of the stand-in, N (weight at the CoM, the origin)."""
TRUTH = np.array([0.01, -0.05, 0.5, 0.3])
"""[r_b,y m, r_b,z m (CoB above the CoM), D_|v|v, D_v] of the stand-in."""
THETA0 = np.array([0.0, -0.03, 0.2, 0.1])
FS = 20.0
ODE_TOL = 1e-11
"""odeint rtol/atol: far below the difference steps of the fit's Jacobian (1e-6 relative)."""
EXACT_RTOL = 1e-5
"""Noise-free recovery: limited by the integrator tolerance and central differences, not by the data."""
NOISE = 0.003
"""Roll noise of the noisy record, rad (a motion-capture-grade tracker)."""


def stand_in(phi0: float):
    """Roll of I phi'' = -B (r_y cos phi - r_z sin phi) - D_v phi' - D_|v|v |phi'| phi' released at rest at phi0.

    The restoring moment is murkit's ``r_b x (R^T f_b)`` for a roll angle phi (spec 01).
    """

    def simulate_roll(theta: np.ndarray, t: np.ndarray) -> np.ndarray:
        ry, rz, dq, dl = theta

        def rhs(x: np.ndarray, _t: float) -> list[float]:
            phi, p = x
            moment = -BUOYANCY * (ry * math.cos(phi) - rz * math.sin(phi)) - dl * p - dq * abs(p) * p
            return [p, moment / INERTIA]

        return odeint(rhs, [phi0, 0.0], t, rtol=ODE_TOL, atol=ODE_TOL)[:, 0]

    return simulate_roll


def _records(noise: float, seed: int = 4) -> list[DecayRecord]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 8.0, 1.0 / FS)
    out = []
    for k, phi0 in enumerate((0.45, -0.35)):
        sim = stand_in(phi0)
        roll = sim(TRUTH, t) + noise * rng.standard_normal(t.size)
        out.append(DecayRecord(label=f"run{k}", t=t, roll=roll, simulate_roll=sim))
    return out


def test_noise_free_decay_recovers_cob_and_damping() -> None:
    """Exact record: theta recovered to integrator accuracy; the equilibrium equals the analytic
    atan(r_y / r_z) (restoring moment zero with the CoB above the CoM); the other run's MSE is ~0."""
    res = identify_free_decay(_records(0.0), theta0=THETA0)
    np.testing.assert_allclose(res.fit.params, TRUTH, rtol=EXACT_RTOL)
    assert res.equilibrium_angle == pytest.approx(math.atan(TRUTH[0] / TRUTH[1]), abs=1e-6)
    assert res.mse_other_runs["run1"] < 1e-12


def test_noisy_decay_recovers_the_truth_within_the_interval_and_scores_the_other_run() -> None:
    """Noisy record: the truth lies inside each 95 % interval; the other run's MSE is the noise variance within
    the 99.9 % chi-square range for its 160 samples."""
    res = identify_free_decay(_records(NOISE), theta0=THETA0)
    fit = res.fit
    assert np.all((fit.ci_low <= TRUTH) & (TRUTH <= fit.ci_high)), (fit.params, fit.ci_low, fit.ci_high)
    n = 160
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n) / n * NOISE**2
    assert lo <= res.mse_other_runs["run1"] <= hi
    assert res.fit_run == "run0"
