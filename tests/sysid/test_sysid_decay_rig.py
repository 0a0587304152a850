"""Free-decay fit on murkit's morphology simulator (spec 03 item 6): the sphere pair of table P3.

References: the one-degree-of-freedom pendulum of spec 02, case A (integrated independently with scipy), the
equilibrium of spec 02 case A (-45 deg for CoB offsets ``[0, 0, -0.1]``), and the truth the synthetic
records were simulated with. Speed choices (the fit simulates the pair ~50 times): records of 20 s at 5 Hz,
the fit's default 0.1 s step, and the automatic pendulum-equation start (within ~10 % of the optimum).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from murkit.errors import MurkitInputError
from murkit.params.preset import load_preset
from murkit.sysid.data import DecayRun
from murkit.sysid.decay_rig import DecayRig, equilibrium_roll, initial_guess, pendulum_roll
from murkit.sysid.decay_simulation import identify_rig, simulate_decay

TRUTH = np.array([0.0025, -0.0114, 3.8, 0.67])
"""[r_b,y m, r_b,z m, D_|v|v kg/m, D_v kg/s]: table P2's CoB height with a lateral offset, table P3 drag."""
FS = 5.0
"""Sample rate of the test records, Hz."""
DURATION = 20.0
"""Record length, s (about 2.4 swings)."""
NOISE = math.radians(0.2)
"""Tracker noise of the noisy records, rad."""
RK4_ERROR = 1e-5
"""Simulator (RK4, 0.1 s) vs the pendulum equation (DOP853, 1e-10): the step's error is ~2e-6 rad in 30 s."""
EXACT_RTOL = 1e-8
"""Noise-free recovery: the data are the fit's own model (same step and grid), so the residual vanishes at the
truth and only the solver's tolerance (1e-10 relative on theta) limits it (observed ~1e-14)."""
GUESS_RTOL = 0.15
"""The damped-sinusoid start is an approximation (large swings are not sinusoidal)."""


@pytest.fixture(scope="module")
def rig() -> DecayRig:
    return DecayRig(hull=load_preset("sphere-hull").params)


def _times() -> np.ndarray:
    return np.arange(0.0, DURATION + 0.5 / FS, 1.0 / FS)


def _run(rig: DecayRig, phi0_deg: float, noise: float, rng: np.random.Generator, k: int) -> DecayRun:
    t = _times()
    roll = simulate_decay(rig, TRUTH, math.radians(phi0_deg), t) + noise * rng.standard_normal(t.size)
    return DecayRun(label=f"run{k}", file="mem", t=t, roll=roll, roll0=math.radians(phi0_deg))


def test_simulated_pair_follows_the_pendulum_equation_of_spec02(rig: DecayRig) -> None:
    """murkit's two welded hulls (Udwadia-Kalaba, compiled RK4) swing exactly as the 1-DOF pendulum about the
    common CoM (spec 02 case A, with the hulls' own roll inertia and damping), integrated independently."""
    t = np.arange(0.0, 30.0 + 1e-9, 0.1)
    for phi0 in (0.0, math.radians(25.0), math.radians(-100.0)):
        sim = simulate_decay(rig, TRUTH, phi0, t)
        ref = pendulum_roll(rig, TRUTH, phi0, t)
        np.testing.assert_allclose(sim, ref, rtol=0.0, atol=RK4_ERROR)
    # off-grid times (Hermite interpolation between steps) agree too
    t_off = np.linspace(0.0, 12.0, 37)
    np.testing.assert_allclose(
        simulate_decay(rig, TRUTH, 0.3, t_off), pendulum_roll(rig, TRUTH, 0.3, t_off), atol=RK4_ERROR
    )


def test_equilibrium_of_spec02_case_a_and_of_the_simulation(rig: DecayRig) -> None:
    """CoB offsets [0, 0, -0.1] in both hulls, B rolled 90 deg: A heads towards -45 deg (spec 02, case A).
    With heavy damping the simulated pair settles at the analytic equilibrium of the same theta."""
    assert math.degrees(equilibrium_roll(rig, np.array([0.0, -0.1, 3.8, 0.67]))) == pytest.approx(-45.0)
    theta = np.array([0.0025, -0.0114, 3.8, 30.0])
    t = np.array([0.0, 200.0])
    end = simulate_decay(rig, theta, 0.0, t)[-1]
    assert end == pytest.approx(equilibrium_roll(rig, theta), abs=1e-6)


def test_initial_guess_reads_the_decay_through_the_pendulum(rig: DecayRig) -> None:
    """A noise-free decay read as a damped sinusoid gives theta within 15 % (CoB to the stiffness and the
    equilibrium, drag to the decay rate)."""
    t = _times()
    roll = pendulum_roll(rig, TRUTH, 0.0, t)
    np.testing.assert_allclose(initial_guess(rig, t, roll), TRUTH, rtol=GUESS_RTOL)


def test_noise_free_decay_recovers_cob_and_damping_to_solver_tolerance(rig: DecayRig) -> None:
    """Exact record simulated with theta: the fit from the automatic start returns theta; the other run
    (another release angle) is reproduced, MSE at round-off."""
    rng = np.random.default_rng(0)
    runs = [_run(rig, 0.0, 0.0, rng, 0), _run(rig, -100.0, 0.0, rng, 1)]
    res, _, _ = identify_rig(rig, runs)
    np.testing.assert_allclose(res.fit.params, TRUTH, rtol=EXACT_RTOL)
    assert res.mse_other_runs["run1"] < 1e-14
    assert res.equilibrium_angle == pytest.approx(equilibrium_roll(rig, TRUTH), abs=1e-7)


def test_noisy_decay_covers_the_truth_and_scores_the_other_run(rig: DecayRig) -> None:
    """0.2 deg tracker noise: the truth lies in each 95 % interval; the other run's MSE is the noise variance
    within the 99.9 % chi-square range of its samples."""
    rng = np.random.default_rng(11)
    runs = [_run(rig, 25.0, NOISE, rng, 0), _run(rig, -100.0, NOISE, rng, 1)]
    res, _, _ = identify_rig(rig, runs)
    fit = res.fit
    assert np.all((fit.ci_low <= TRUTH) & (TRUTH <= fit.ci_high)), (fit.params, fit.ci_low, fit.ci_high)
    n = runs[1].t.size
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n) / n * NOISE**2
    assert lo <= res.mse_other_runs["run1"] <= hi
    assert res.fit_run == "run0"


def test_rig_refuses_a_mount_that_cancels_the_cob_offsets() -> None:
    """Hull B upside down relative to hull A (180 deg): s = r + R_x(pi) r = 0, no restoring moment, nothing to
    identify; and damping axes must be translational."""
    hull = load_preset("sphere-hull").params
    with pytest.raises(MurkitInputError) as info:
        DecayRig(hull=hull, mount_roll=math.pi)
    assert info.value.key == "mount_roll"
    with pytest.raises(MurkitInputError):
        DecayRig(hull=hull, damping_axes=("roll",))
