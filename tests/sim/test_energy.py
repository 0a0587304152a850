"""Energy balance of a run (issue 9, item 4; murkit.sim.energy): the work of the thrusters and of the external
wrenches equals the change of kinetic plus potential energy plus what the damping dissipated, the compiled
quadrature equals the NumPy reference's (an independent implementation), and the work of a constant force is
force times displacement."""

import dataclasses

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology
from murkit.params.vehicle import ModuleParams
from murkit.scenario.morphology import load_scenario
from murkit.sim import SimOptions, Simulation

EXAMPLE = "examples/bluerov-pair-straight.yaml"

#: The powers are integrated with the RK4 weights of the same step as the state, so the balance closes to the
#: global RK4 error (O(dt^4)) plus round-off: measured ~1e-10 of the thruster work over 12 s at dt = 5 ms.
BALANCE_RTOL = 1e-8
#: Compiled (CasADi graph, C) and NumPy (augmented RK4 in Python) integrate the same powers: round-off apart.
PATHS_RTOL = 1e-9


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


#: The example's surge command (thrusters t1..t4 at a 200 us offset, spec 04), here held from t = 0, us.
SURGE_PWM = [1700, 1700, 1300, 1300, 1500, 1500]


def pair_run(backend, codegen, t_end, energy=True):
    sc = load_scenario(EXAMPLE)
    opts = dataclasses.replace(sc.options, energy=energy, backend=backend, codegen=codegen)
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, options=opts)
    for name in ("port_rov", "starboard_rov"):
        sim.set_pwm(name, SURGE_PWM)
    sim.run_until(t_end)
    return sim


def test_pair_under_thrust_balance_closes_and_paths_agree():
    """The two BlueROVs and the bracket of examples/bluerov-pair-straight.yaml with the surge thrusters on:
    thruster work = change of stored energy + dissipation, to BALANCE_RTOL; the bracket has no thrusters (zero
    thruster work) but dissipates; no external wrench, no work. The generated C's quadrature equals the NumPy
    reference's, and accounting does not change the trajectory (same states as without it)."""
    runs = {path: pair_run(*path, 1.5) for path in (("numpy", "never"), ("compiled", "always"))}
    for sim in runs.values():
        e = sim.energy()
        assert e.thruster_work.sum() > 10.0 and e.change > 0.0 and e.dissipated.sum() > 0.0
        assert e.relative_error < BALANCE_RTOL, e.to_dict()
        i_bracket = sim.names.index("bracket")
        assert e.thruster_work[i_bracket] == 0.0 and e.dissipated[i_bracket] > 0.0
        assert np.all(e.external_work == 0.0)
    a, b = (runs[p].energy() for p in runs)
    for field in ("thruster_work", "dissipated"):
        assert np.allclose(getattr(a, field), getattr(b, field), rtol=PATHS_RTOL, atol=0.0), field
    plain = pair_run("compiled", "always", 1.5, energy=False)
    assert np.array_equal(plain.X, runs["compiled", "always"].X)


def surge_body():
    """A symmetric, neutrally buoyant body with CoB at CoM: a surge force keeps it in pure surge."""
    p = ModuleParams(mass=10.0, inertia=[0.2, 0.3, 0.3], added_mass=[2.0, 5.0, 5.0, 0.01, 0.02, 0.02],
                     linear_damping=[4.0, 6.0, 6.0, 0.1, 0.1, 0.1],
                     quadratic_damping=[20.0, 40.0, 40.0, 0.2, 0.2, 0.2])  # fmt: skip
    return Morphology(modules=(Module(name="A", params=p),)), np.array([state_vector()])


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_work_of_a_constant_force_is_force_times_displacement(backend):
    """A constant 30 N surge force on a body that stays level: its work is F * Delta x (the definition of
    work for a constant force along the path), and at the terminal speed u_T (F = X_u u + X_|u|u u^2, solved by
    hand) the kinetic energy is (m + X_udot) u_T^2 / 2, so the dissipated energy is F Delta x - that."""
    force = 30.0
    mor, X = surge_body()
    sim = Simulation(mor, X, options=SimOptions(dt=0.02, energy=True, backend=backend, codegen="never"))
    sim.set_wrench("A", [force, 0, 0, 0, 0, 0])
    sim.run_until(15.0)  # ~50 time constants m / (X_u + 2 X_|u|u u_T) = 0.27 s
    e = sim.energy()
    dx = sim.X[0, 0]
    assert e.external_work[0] == pytest.approx(force * dx, rel=1e-12)
    u_T = (-4.0 + np.sqrt(16.0 + 4 * 20.0 * force)) / (2 * 20.0)
    assert sim.X[0, 7] == pytest.approx(u_T, rel=1e-9)
    assert e.dissipated[0] == pytest.approx(force * dx - 0.5 * 12.0 * u_T**2, rel=BALANCE_RTOL)
    assert e.potential == pytest.approx(e.initial, abs=1e-9) and e.relative_error < BALANCE_RTOL


def test_connect_dissipates_into_the_projection_term():
    """Two free bodies moving apart welded at t = 0.5 s: the impulsive velocity projection (a perfectly
    inelastic impact, spec 02) loses kinetic energy, booked as the projection term (< 0), and the balance still
    closes over the run with damping and a constant force on one of them."""
    mor1, _ = surge_body()
    p = mor1.modules[0].params
    mor = Morphology(modules=(Module(name="A", params=p), Module(name="B", params=p)))
    X = np.array([state_vector((0, 0, 0), velocity=(0.3, 0, 0, 0, 0, 0)), state_vector((0, 0.5, 0))])
    sim = Simulation(mor, X, options=SimOptions(energy=True, codegen="never"))
    sim.set_wrench("B", [0, 5.0, 0, 0, 0, 0])
    sim.run_until(0.5)
    sim.connect("A", "B")
    sim.run_until(2.0)
    e = sim.energy()
    assert e.projections < -1e-3
    assert e.relative_error < BALANCE_RTOL


def test_energy_needs_the_option():
    """Without SimOptions(energy=True) no balance is kept: asking for it is an error, not zeros."""
    mor, X = surge_body()
    with pytest.raises(ValueError, match="energy=True"):
        Simulation(mor, X).energy()
