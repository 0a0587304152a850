"""The per-chunk checks' screens give the exact checks' answers (issue 17, session 6; decision 025).

After every chunk of steps the simulation checks for a runaway (:mod:`murkit.sim.runaway`) and for hulls at
the surface or the floor (:mod:`murkit.sim.water`). Both first screen the chunk with bounds that can only clear
what the exact test clears too. References here: the exact tests themselves (:func:`state_runaway`,
:func:`energy_runaway` on :meth:`EnergyAccount.balance`, the hull-box scan of :class:`WaterWatch`), run on the
same inputs, the per-module stored energy of :func:`murkit.sim.energy.stored_total` (a rotation matrix per
module: an independent evaluation of the same potential), and whole runs with every screen switched off,
which must give the same rows, events and fault step bit for bit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from murkit.errors import SolverError
from murkit.multibody import Module, Morphology
from murkit.params.vehicle import Environment
from murkit.scenario.morphology import load_scenario
from murkit.sim import SimOptions
from murkit.sim.energy import EnergyAccount, StoredEnergyForm, stored_total
from murkit.sim.runaway import (
    ENERGY_ABSOLUTE_FLOOR,
    ENERGY_RELATIVE_LIMIT,
    SOUND_SPEED,
    RunawayWatch,
    energy_runaway,
    state_runaway,
)
from murkit.sim.simulation import Simulation
from murkit.sim.system import MorphologySystem
from murkit.sim.water import WaterWatch

ROUND_OFF = 1e-12
"""Relative agreement of two evaluations of the same stored energy (sums of ~30 terms in another order)."""


def _modules() -> tuple[Module, ...]:
    return (
        Module.from_preset("bluerov-tank", "a"),
        Module.from_preset("test-module", "b"),
        Module.from_preset("bluerov-tank", "c"),
    )


def _states(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    X = rng.normal(scale=scale, size=(n, 13))
    X[:, 3:7] /= np.linalg.norm(X[:, 3:7], axis=1)[:, None]
    return X


def test_the_quadratic_form_is_the_stored_energy_of_every_module() -> None:
    """E = sum 1/2 nu^T M nu - W z + B z_CoB with z_CoB from R(q) (stored_total) equals the form, also for
    quaternions off the unit sphere (R_from_quat's entries are the same polynomials)."""
    system = MorphologySystem(morphology=Morphology(modules=_modules()), env=Environment())
    form = StoredEnergyForm(system)
    rng = np.random.default_rng(7)
    for _ in range(50):
        X = _states(rng, 3, scale=3.0)
        X[:, 3:7] *= rng.uniform(0.5, 1.5, size=(3, 1))
        exact = stored_total(system, X)
        assert abs(form.total(X) - exact) <= ROUND_OFF * form.magnitude(X, exact)


def test_a_water_surface_has_no_quadratic_form() -> None:
    """With a surface the buoyancy follows the immersed volume (not a polynomial): the screen is not used."""
    mods = _modules()
    assert StoredEnergyForm.applies(MorphologySystem(morphology=Morphology(modules=mods), env=Environment()))
    surface = MorphologySystem(morphology=Morphology(modules=mods), env=Environment(surface_z=0.0))
    assert not StoredEnergyForm.applies(surface)


def _faults_equal(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is b
    return (a.kind, a.module, a.step, a.terms, a.value) == (b.kind, b.module, b.step, b.terms, b.value)


def test_the_state_screen_decides_as_the_exact_test_around_the_speed_of_sound() -> None:
    """Speeds and hull-tip speeds from well below to beyond 1500 m/s, in random directions, with NaNs."""
    mods = _modules()
    system = MorphologySystem(morphology=Morphology(modules=mods), env=Environment())
    sizes = np.array([m.size for m in mods], dtype=float)
    watch = RunawayWatch([m.name for m in mods], sizes, system)
    rng = np.random.default_rng(3)
    seen = set()
    for speed in np.geomspace(100.0, 3000.0, 60):
        for _ in range(5):
            X = _states(rng, 3)
            X[:, 7:13] *= speed / np.linalg.norm(X[:, 7:13], axis=1)[:, None] * rng.uniform(0.2, 1.0, (3, 1))
            if rng.uniform() < 0.05:
                X[rng.integers(3), 7 + rng.integers(6)] = np.nan
            got = watch.check(system, X, None, t=1.0, step=200, dt=0.005)
            ref = state_runaway(watch.names, X, sizes, t=1.0, step=200, dt=0.005)
            assert _faults_equal(got, ref)
            seen.add(ref is None)
    assert seen == {True, False}  # both answers were asked for


def _account(
    system: MorphologySystem, X: np.ndarray, rng: np.random.Generator, error: float
) -> EnergyAccount:
    """An account whose balance at X misses by ``error`` J, its flows of random size and sign."""
    account = EnergyAccount(system, X[::-1].copy())  # any initial state: the modules swapped
    account.work = rng.normal(scale=rng.choice([1.0, 30.0, 1e4]), size=account.work.shape)
    account.work[:, 2] = np.abs(account.work[:, 2])
    account.projections = float(rng.normal(scale=0.3))
    change = stored_total(system, X) - account.initial
    supplied = account.work[:, 0].sum() + account.work[:, 1].sum() - account.work[:, 2].sum()
    account.work[0, 0] += change - error - supplied - account.projections
    return account


def test_the_energy_screen_decides_as_the_exact_balance_around_its_limits() -> None:
    """Errors on both sides of the absolute floor and of the relative limit, flows of several sizes."""
    mods = _modules()
    system = MorphologySystem(morphology=Morphology(modules=mods), env=Environment())
    watch = RunawayWatch([m.name for m in mods], np.array([m.size for m in mods], dtype=float), system)
    rng = np.random.default_rng(11)
    answers = set()
    for _ in range(400):
        X = _states(rng, 3, scale=rng.choice([0.1, 2.0, 50.0]))
        X[:, 7:13] = np.clip(X[:, 7:13], -10.0, 10.0)
        account = _account(system, X, rng, 0.0)
        scale = account.balance(system, X, 1.0).scale
        limit = max(ENERGY_ABSOLUTE_FLOOR, ENERGY_RELATIVE_LIMIT * scale)
        error = limit * rng.choice([0.5, 0.999999, 1.000001, 2.0]) * rng.choice([-1.0, 1.0])
        account = _account(system, X, rng, error)
        got = watch.check(system, X, account, t=1.0, step=200, dt=0.005)
        ref = energy_runaway(account.balance(system, X, 1.0), step=200, dt=0.005)
        assert _faults_equal(got, ref)
        answers.add(ref is None)
    assert answers == {True, False}


def _scan_pair(modelled: bool, floor: float | None, seed: int) -> tuple[int, int]:
    """One random run of hull depths through a screened and an unscreened watch: equal results required.

    Returns how many chunks the screen decided and how many it left to the hull boxes.
    """
    mods = _modules()
    env = Environment(surface_z=0.0 if modelled else None, floor_z=floor)
    screened, exact = (WaterWatch(Morphology(modules=mods), env, unit_quaternions=u) for u in (True, False))
    rng = np.random.default_rng(seed)
    s0, quiet, boxes = 0, 0, 0
    z = rng.uniform(-1.0, 2.0, size=3)
    for _ in range(60):
        k = int(rng.integers(1, 120))
        # CoM depths wandering across the surface, the rearm depth and the floor; random tumbling attitudes
        z = z + np.cumsum(rng.normal(scale=rng.choice([0.002, 0.05]), size=(k, 3)), axis=0)
        X = _states(rng, 3 * k).reshape(k, 3, 13)
        X[:, :, 2] = z
        z = z[-1]
        out = X.reshape(k, 39)
        decided = screened._quiet(
            out
        )  # before the scans: the latches it reads are those of the chunk's start
        quiet, boxes = quiet + int(decided), boxes + int(not decided)
        results = []
        for watch in (screened, exact):
            events: list[dict[str, Any]] = []
            warnings: list[dict[str, Any]] = []
            fault, keep = watch.scan(out, s0, 0.005, events, warnings)
            results.append((events, warnings, None if fault is None else fault.to_dict(), keep))
        assert results[0] == results[1]
        assert np.array_equal(screened.breaching, exact.breaching)
        if results[0][2] is not None:  # grounded: the run would stop; start over deep in the water
            z = rng.uniform(-1.0, 2.0, size=3)
        s0 += k
    return quiet, boxes


@pytest.mark.parametrize("modelled", [True, False])
@pytest.mark.parametrize("floor", [None, 2.5])
def test_the_water_screen_changes_no_event_fault_or_latch(modelled: bool, floor: float | None) -> None:
    quiet = boxes = 0
    for seed in range(8):
        q, b = _scan_pair(modelled, floor, seed)
        quiet, boxes = quiet + q, boxes + b
    assert quiet > 0 and boxes > 0  # both paths were compared


EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

PAIR = """\
murkit: 1
name: pair
environment: ENV
modules:
  A: {preset: bluerov-tank, position: [0, 0, Z]}
  B: {preset: bluerov-tank, position: [0, 0.338, Z]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {wrench: [10, 0, FZ, 0, 0, 1]}
  B: {wrench: [10, 0, FZ, 0, 0, 0]}
simulation: {duration: 20.0, dt: DT, codegen: never}
"""


def _run(tmp_path: Path, text: str, exact: bool, t_end: float) -> tuple[Any, ...]:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    sc = load_scenario(path)
    options = dataclasses.replace(sc.options, energy=True)  # as murkit simulate runs it
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, inputs=sc.inputs, options=options)
    if exact:  # every chunk through the exact tests
        sim._runaway._quick_speed = -np.inf
        sim._runaway._form = None
        sim._water._screened = False
    try:
        sim.run_until(t_end)
    except SolverError:
        pass
    traj = sim.trajectory()
    fault = None if sim.fault is None else sim.fault.to_dict()
    return traj.data, traj.residuals, sim.event_log, sim.water_warnings, fault, sim.energy().to_dict()


@pytest.mark.parametrize(
    ("env", "z", "fz", "dt", "t_end"),
    [
        ("{}", 0.0, 0.0, 0.005, 20.0),  # floats out of unmodelled water: warnings, then the latch holds
        ("{surface_z: 0.0, floor_z: 3.0}", 2.0, 30.0, 0.005, 20.0),  # sinks to the floor: grounded
        ("{surface_z: 0.0}", 0.5, -25.0, 0.005, 20.0),  # pushed through the surface: breach events
        ("{}", 0.0, 0.0, 0.1, 20.0),  # a step too long at speed: the energy balance runs away
    ],
)
def test_a_run_with_the_screens_is_the_run_without_them(
    tmp_path: Path, env: str, z: float, fz: float, dt: float, t_end: float
) -> None:
    text = PAIR.replace("ENV", env).replace("FZ", str(fz)).replace("DT", str(dt)).replace(" Z]", f" {z}]")
    if dt == 0.1:
        text = text.replace("[10, 0,", "[1000, 0,")
    screened = _run(tmp_path, text, exact=False, t_end=t_end)
    exact = _run(tmp_path, text, exact=True, t_end=t_end)
    np.testing.assert_array_equal(screened[0], exact[0])
    np.testing.assert_array_equal(screened[1], exact[1])
    assert screened[2:] == exact[2:]
    assert screened[2] or screened[3] or screened[4]  # something happened to compare


def test_the_state_runaway_is_caught_at_the_same_step_with_and_without_the_screen() -> None:
    a = Module.from_preset("test-module", "a")
    steps = []
    for exact in (False, True):
        sim = Simulation(Morphology(modules=(a,)), np.r_[0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0][None],
                         options=SimOptions(dt=0.02, codegen="never"))  # fmt: skip
        if exact:
            sim._runaway._quick_speed = -np.inf
        sim.set_wrench("a", [1e5, 0, 0, 0, 0, 0])
        with pytest.raises(SolverError, match="speed of sound"):
            sim.run_until(20.0)
        assert sim.fault is not None and sim.fault.value > SOUND_SPEED
        steps.append((sim.fault.step, sim.trajectory().data.shape[0]))
    assert steps[0] == steps[1]
