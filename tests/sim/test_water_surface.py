"""Runs in water with a surface and a floor (issue 18, item 4): floating, breaching, grounding.

References: Archimedes (a positively buoyant BlueROV settles with the immersed fraction W / B of its hull box,
level, at the analytic draft), the NumPy reference engine against the compiled one (independent
implementations of one formula), and today's run bit for bit for a module far below the surface.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector, terms_from_params
from murkit.kinematics.rotations import quat_from_euler
from murkit.multibody import Module, Morphology
from murkit.params.vehicle import Environment
from murkit.sim import SimOptions, Simulation

#: The preset's linear heave damping (0.19 kg/s) leaves small heave oscillations for minutes (the quadratic
#: term vanishes with the speed); the settling tests give it Z_w = 30 kg/s, K_p = M_q = 3 N m s (the
#: equilibrium does not depend on damping): time constants 2 (m + Z_wdot) / Z_w < 2 s in heave, about 0.3 s in
#: roll/pitch, so after 60 s the transient is far below 1e-4 m of its 1 m start.
SETTLE_ATOL = 1e-4
SETTLE_DAMPING = (0.0, 0.26, 30.0, 3.0, 3.0, 4.64)
#: The two engines differ by floating-point association only (issue 7's 1e-9 for a trajectory), over 10 s of a
#: nonlinear heave through the surface: 1e-8 m.
ENGINES_ATOL = 1e-8


def _rov(name: str = "rov", **changes: object) -> Module:
    m = Module.from_preset("bluerov-tank", name)
    return dataclasses.replace(m, params=dataclasses.replace(m.params, **changes)) if changes else m


def _sim(
    env: Environment, z0: float, backend: str = "numpy", euler=(0.0, 0.0, 0.0), m: Module | None = None
) -> Simulation:
    m = m or _rov()
    X0 = state_vector((0.0, 0.0, z0), quat_from_euler(*euler))[None]
    opts = SimOptions(dt=0.01, backend=backend, codegen="never")
    return Simulation(Morphology(modules=(m,)), X0, env=env, options=opts)


@pytest.mark.parametrize("volume", [None, 0.019])
def test_buoyant_rov_rises_and_floats_at_the_archimedes_draft(volume: float | None) -> None:
    """From 1 m deep, tilted, it rises, breaches and settles level with F = W / B of its hull box: the issue's
    ~1 N buoyant BlueROV (its top 2 mm above the water) and a float with W / B = 0.6 (waterline mid-box)."""
    changes: dict[str, object] = {"linear_damping": SETTLE_DAMPING}
    if volume is not None:
        changes["volume"] = volume
    m = _rov(**changes)
    env = Environment(surface_z=0.0)
    t = terms_from_params(m.params, env, m.size)
    assert t.B > t.W
    c = 0.5 * m.size[2]
    draft = 2.0 * c * t.W / t.B
    z_eq = env.surface_z + draft - c - m.params.r_b[2]
    sim = _sim(env, 1.0, euler=(0.1, -0.05, 0.3), m=m)
    sim.run_until(60.0)
    x = sim.state("rov")
    assert x[2] == pytest.approx(z_eq, abs=SETTLE_ATOL)
    assert abs(x[4]) < SETTLE_ATOL and abs(x[5]) < SETTLE_ATOL  # level: roll and pitch parts of q vanish
    breaches = [e for e in sim.event_log if e["type"] == "breach"]
    # one breach episode: the 1 N case bobs its top through the water while settling, never 5 cm under again
    assert len(breaches) == 1 and breaches[0]["module"] == "rov" and "note" not in breaches[0]
    assert 0.0 < breaches[0]["t"] < 60.0


def test_numpy_and_compiled_engines_agree_through_the_surface() -> None:
    """The compiled step uses the same immersion formula as the NumPy reference."""
    env = Environment(surface_z=0.0)
    runs = []
    for backend in ("numpy", "compiled"):
        sim = _sim(env, 0.4, backend, euler=(0.2, 0.1, 0.0))
        sim.run_until(10.0)
        runs.append(sim.trajectory().data)
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=ENGINES_ATOL)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_far_below_the_surface_a_run_is_todays_bit_for_bit(backend: str) -> None:
    """Setting a surface 100 m above a module changes nothing in its (10 s) run."""
    finals = []
    for env in (Environment(), Environment(surface_z=-100.0)):
        sim = _sim(env, 5.0, backend, euler=(0.3, -0.2, 0.1))
        sim.run_until(10.0)
        finals.append(sim.state("rov"))
        assert not sim.event_log
    assert np.array_equal(finals[0], finals[1])


def test_rising_above_z0_without_a_surface_is_reported_with_a_warning_note() -> None:
    """No surface set: the buoyant module rises wholly above z = 0 (as today) and the event says it is unmodelled."""
    sim = _sim(Environment(), 0.5)
    sim.run_until(20.0)
    assert sim.state("rov")[2] < 0.0  # buoyancy unchanged: it keeps rising
    assert not sim.event_log  # the run's own events are today's
    ev = sim.water_warnings
    assert len(ev) == 1 and ev[0]["type"] == "breach" and "no water surface set" in ev[0]["note"]


def test_sinking_module_grounds_and_the_run_stops_with_a_grounded_fault() -> None:
    """A heavy module (weight doubled) sinks onto a floor 2 m down: ground event, fault, run stopped there."""
    from murkit.errors import SolverError

    m = _rov()
    heavy = _rov(mass=2 * m.params.mass)
    env = Environment(surface_z=0.0, floor_z=2.0)
    sim = Simulation(
        Morphology(modules=(heavy,)), state_vector((0.0, 0.0, 1.0))[None], env=env,
        options=SimOptions(dt=0.01, backend="numpy"),
    )  # fmt: skip
    with pytest.raises(SolverError, match="sea floor"):
        sim.run_until(30.0)
    assert sim.fault is not None and sim.fault.kind == "grounded"
    ground = [e for e in sim.event_log if e["type"] == "ground"]
    assert len(ground) == 1 and ground[0]["module"] == "rov"
    # the hull's deepest point (CoB + half height, level) has reached the floor within the last step
    x = sim.state("rov")
    bottom = x[2] + m.params.r_b[2] + 0.5 * m.size[2]
    assert 2.0 <= bottom < 2.0 + abs(x[9]) * 0.01
    assert sim.t == pytest.approx(ground[0]["t"])


#: The preset's own (weak, mostly quadratic) heave damping leaves a millimetre-scale bob after 60 s (measured
#: -0.4 mm at 60 s, -1.4 mm at 120 s); 5 mm is far below the 0.9 m rise and the 0.7 m overshoot of the issue.
CHAIN_FLOAT_ATOL = 5e-3
#: Energy balance of a floating run: RK4's error over the kinks where the top face meets the water, measured
#: 7e-6 of the stored energy over 120 s; 1e-4 would still catch a non-conservative buoyancy (the centroid
#: terms wrong by EPS^2 alone give 1e-3 here).
ENERGY_REL_TOL = 1e-4


def test_issue_three_welded_buoyant_rovs_float_instead_of_rising_above_the_surface() -> None:
    """Issue 18: three welded BlueROVs (each ~1 N buoyant) from z = 1 m rose to z = -0.7 m. With a surface they
    float level at the single module's Archimedes draft (identical modules, level chain), breach together, and
    the energy balance closes."""
    from murkit.multibody.assemble import initial_state, weld_at_ports

    mods = [_rov(n) for n in "ABC"]
    conns = tuple(weld_at_ports(mods[i], "starboard", mods[i + 1], "port") for i in range(2))
    morph = Morphology(modules=tuple(mods), connections=conns)
    env = Environment(surface_z=0.0)
    t = terms_from_params(mods[0].params, env, mods[0].size)
    c = 0.5 * mods[0].size[2]
    z_eq = 2.0 * c * t.W / t.B - c - mods[0].params.r_b[2]
    opts = SimOptions(dt=0.01, backend="compiled", codegen="never", energy=True)
    sim = Simulation(morph, initial_state(morph, np.array([0.0, 0.0, 1.0])), env=env, options=opts)
    sim.run_until(60.0)
    np.testing.assert_allclose(sim.X[:, 2], z_eq, atol=CHAIN_FLOAT_ATOL)
    # the rise overshoots: the top breaches, falls back more than 5 cm, breaches again (3 episodes measured,
    # then a millimetre bob that is no new episode); the level chain breaches all at once
    times = {n: [e["t"] for e in sim.event_log if e["type"] == "breach" and e["module"] == n] for n in "ABC"}
    assert times["A"] == times["B"] == times["C"] and 1 <= len(times["A"]) <= 4
    assert sim.energy().to_dict()["relative_error"] < ENERGY_REL_TOL
