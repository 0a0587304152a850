"""RK4's stability bound on a module's modes, and the scenario refusal built on it (issue 15, item 5).

Measured on 499f2c6: a strongly damped ``test-module`` at ``dt: 1.0`` exited 0 "completed" at x = -3.2e7 m.
References: the classical RK4 step's stability region meets the negative real axis at z = -2.785293563
(Hairer & Wanner, Solving ODEs II, section IV.2) and the imaginary axis at |z| = 2*sqrt(2); and the integrator
itself: a step just below the bound must damp a perturbation, one just above must amplify it.
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.errors import ScenarioError, SolverError
from murkit.multibody import Module, Morphology, initial_state
from murkit.params.vehicle import Environment
from murkit.scenario.morphology import scenario_from_dict
from murkit.sim import SimOptions, simulate
from murkit.sim.stability import max_stable_dt, rest_modes, rk4_amplification

RK4_REAL_AXIS = 2.785293563
RK4_IMAGINARY_AXIS = 2.0 * np.sqrt(2.0)


@pytest.mark.parametrize("rate", [0.5, 8.84, 114.0])
def test_bound_on_a_damped_mode_is_rk4s_real_axis_limit(rate: float) -> None:
    assert max_stable_dt(np.array([-rate + 0j])) == pytest.approx(RK4_REAL_AXIS / rate, rel=1e-8)


def test_bound_on_an_oscillatory_mode_is_rk4s_imaginary_axis_limit() -> None:
    omega = 3.0
    assert max_stable_dt(np.array([1j * omega, -1j * omega])) == pytest.approx(
        RK4_IMAGINARY_AXIS / omega, rel=1e-6
    )
    assert rk4_amplification(1j * RK4_IMAGINARY_AXIS) == pytest.approx(1.0, abs=1e-9)


def test_growing_and_zero_modes_do_not_bound_the_step() -> None:
    assert max_stable_dt(np.array([0.0 + 0j, 0.3 + 0j])) == np.inf


def _perturbed_run(factor: float) -> float:
    """Largest body velocity after 60 steps of factor x the bound, from 1e-3 in every component."""
    v = Module.from_preset("test-module", "a")
    dt = factor * max_stable_dt(rest_modes(v.params, Environment()))
    one = Morphology(modules=(v,))
    X0 = initial_state(one)
    X0[0, 7:13] = 1e-3
    traj = simulate(one, X0, 60 * dt, options=SimOptions(dt=dt, codegen="never"))
    return float(np.abs(traj.states("a")[-1, 7:13]).max())


def test_the_integrator_damps_a_perturbation_below_the_bound() -> None:
    """Simulated, not computed: just below the bound the perturbation decays."""
    assert _perturbed_run(0.9) < 1e-3


def test_the_integrator_runs_away_above_the_bound() -> None:
    """Simulated: just above the bound the perturbation grows until the run's own fault check stops it."""
    with pytest.raises(SolverError, match="non-finite"):
        _perturbed_run(1.1)


def _free(dt: float, preset: str = "test-module", integrator: str = "rk4") -> dict[str, object]:
    return {
        "murkit": 1,
        "name": "stability",
        "modules": {"a": {"preset": preset, "position": [0, 0, 0]}},
        "simulation": {"duration": 20 * dt, "dt": dt, "integrator": integrator},
    }


def test_a_step_beyond_the_bound_is_refused_with_the_bound() -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_free(1.0))
    assert err.value.key == "simulation.dt" and "0.0248" in str(err.value)


def test_steps_within_the_bound_and_the_adaptive_integrator_load() -> None:
    scenario_from_dict(_free(0.02))
    scenario_from_dict(_free(0.5, preset="sphere-hull"))
    scenario_from_dict(_free(1.0, integrator="adaptive"))
