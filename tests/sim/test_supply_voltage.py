"""Supply voltage in the simulator (issue 16, item 3) and the electrical energy of a run (item 2).

What each test checks against:

- **the world**: Blue Robotics' published T200 bollard table (``T200 Public Performance Data 10-20V,
  September 2019``, shipped as ``murkit/sysid/data/t200_bluerobotics_2019.csv``; provenance in its README). A
  power-law map fitted on the whole table drives simulated thrusters at 12 V and at 20 V; the thrust the
  simulator applies at each PWM must be the table's at that voltage (both engines).
- **an analytic balance**: a thruster on the CoM of a body with quadratic surge drag only (``X_u = 0``) and a
  map that ignores inflow: at steady state ``T(V) = X_|u|u u^2``, so ``u = sqrt(T(V) / X_|u|u)`` on each
  plateau of a battery sag.
- **a hand integral**: at a constant PWM and voltage the electrical energy is ``E = V I T`` with ``I`` from the
  current law's formula ``k ((x - e) / x_ref)^n`` written out here (independently of murkit's evaluation).
- **the two engines**: the compiled step takes the voltage as an input sampled per step; it must equal the
  NumPy reference step by step through a linear sag.
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest

from murkit.backend import NUMPY
from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.vehicle import ModuleParams
from murkit.propulsion.allocation import allocate
from murkit.propulsion.params import ThrusterParams
from murkit.propulsion.power_law import REFERENCE_US, PowerLawMap, power_law_thrust
from murkit.sim import SimOptions, Simulation
from murkit.sim.inputs import ModuleInput
from murkit.sim.system import ConstraintOptions
from murkit.sysid.data import read_steady_points
from murkit.sysid.power_law_fit import fit_power_law_map

TABLE_TOLERANCE = 0.015
"""Issue 16's accuracy of the fitted map, 1.5 % of the peak thrust at that voltage (here per point, on the
points 1300-1800 us; the fitted map's per-point errors there are below 1 %, its RMS over the table below 0.7 %)."""
TABLE_PWM = (1300.0, 1400.0, 1600.0, 1700.0, 1800.0)
"""PWMs checked against the table, us (one thruster each)."""
PATHS_RTOL = 1e-9
"""The compiled step and the NumPy reference evaluate the same formulas: they agree to round-off."""
STEADY_RTOL = 1e-6
"""The surge speed after 12 s on a plateau (over 30 time constants ``M / (2 X_|u|u u)``) is steady to this."""


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def table():  # type: ignore[no-untyped-def]
    path = resources.files("murkit.sysid") / "data" / "t200_bluerobotics_2019.csv"
    return read_steady_points(str(path))


@pytest.fixture(scope="module")
def t200_map(table) -> PowerLawMap:  # type: ignore[no-untyped-def]
    """The power-law map fitted on the whole published table (10-20 V), with its current law."""
    fit = fit_power_law_map(table.pwm_us, table.thrust, voltage_V=table.voltage_V, current_A=table.current_A)
    return fit.model


def body(quadratic_surge: float = 20.0) -> ModuleParams:
    """A symmetric, neutrally buoyant body, CoB at CoM, with quadratic surge drag only (``X_u = 0``)."""
    return ModuleParams(mass=10.0, inertia=[0.2, 0.3, 0.3], added_mass=[2.0, 5.0, 5.0, 0.01, 0.02, 0.02],
                        linear_damping=[0.0, 6.0, 6.0, 0.1, 0.1, 0.1],
                        quadratic_damping=[quadratic_surge, 40.0, 40.0, 0.2, 0.2, 0.2])  # fmt: skip


def surge_thrusters(model: PowerLawMap, n: int) -> tuple[ThrusterParams, ...]:
    """``n`` thrusters at the CoM pushing along +x (no moment: the body stays in pure surge)."""
    return tuple(
        ThrusterParams(name=f"t{j + 1}", position=np.zeros(3), direction=[1.0, 0.0, 0.0], model=model)
        for j in range(n)
    )


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_simulated_thrust_follows_the_published_table_at_its_voltage(table, t200_map, backend) -> None:  # type: ignore[no-untyped-def]
    """World: the thrust applied at each PWM is the published one at the module's battery voltage.

    Two unconnected modules, one at 12 V and one at 20 V (peak thrust differs by about 1.8x there), each with
    one thruster per PWM of TABLE_PWM; the recorded thrust at t = 0 is compared with the table's row.
    """
    voltages = {"low": 12.0, "high": 20.0}
    thr = surge_thrusters(t200_map, len(TABLE_PWM))
    mods = tuple(Module(name=n, params=body(), thrusters=thr) for n in voltages)
    X0 = np.array([state_vector((0.0, 0.0, 0.0)), state_vector((0.0, 5.0, 0.0))])
    inputs = {
        n: ModuleInput(pwm_values=np.array([TABLE_PWM]), voltage_values=np.array([v]))
        for n, v in voltages.items()
    }
    opts = SimOptions(dt=0.01, backend=backend, codegen="never")
    sim = Simulation(Morphology(modules=mods), X0, inputs=inputs, options=opts)
    sim.step(1)
    traj = sim.trajectory()
    for name, v in voltages.items():
        rows = table.voltage_V == v
        peak = float(np.max(np.abs(table.thrust[rows])))
        for j, pwm in enumerate(TABLE_PWM):
            published = float(table.thrust[rows & (table.pwm_us == pwm)][0])
            simulated = traj.column(f"{name}.thrust{j + 1}")[0]
            assert abs(simulated - published) < TABLE_TOLERANCE * peak, (name, pwm, simulated, published)
    # the voltage matters: 1700 us gives about 12.6 N at 12 V and 18.8 N at 20 V in the table
    assert traj.column("high.thrust4")[0] > 1.4 * traj.column("low.thrust4")[0]


def test_a_battery_sag_lowers_the_steady_surge_speed_as_the_drag_balance_predicts(t200_map) -> None:
    """Analytic: on each plateau of a sag 20 V -> 12 V the steady surge speed is ``sqrt(T(V) / X_|u|u)``.

    The power-law map has no inflow term, so thrust depends on PWM and voltage alone; with ``X_u = 0`` the
    steady surge balance is ``T = X_|u|u u^2``. T(V) is the map at that voltage (20 V, 12 V) at 1700 us.
    """
    dq = 20.0
    mor = Morphology(modules=(Module(name="A", params=body(dq), thrusters=surge_thrusters(t200_map, 1)),))
    sag = ModuleInput(
        pwm_values=np.array([[1700.0]]),
        voltage_times=np.array([0.0, 12.0, 13.0, 40.0]),
        voltage_values=np.array([20.0, 20.0, 12.0, 12.0]),
    )
    sim = Simulation(mor, np.array([state_vector()]), inputs={"A": sag},
                     options=SimOptions(dt=0.01, codegen="never"))  # fmt: skip
    speeds = []
    for t_end, volt in ((12.0, 20.0), (25.0, 12.0)):
        sim.run_until(t_end)
        thrust = float(power_law_thrust(NUMPY, 1700.0, t200_map, volt))
        speeds.append(sim.X[0, 7])
        assert sim.X[0, 7] == pytest.approx(math.sqrt(thrust / dq), rel=STEADY_RTOL), volt
    assert speeds[1] < 0.85 * speeds[0]


@pytest.mark.parametrize("codegen", ["never", "always"])
def test_compiled_step_takes_the_sampled_voltage_like_the_reference(t200_map, codegen) -> None:  # type: ignore[no-untyped-def]
    """Engines: through a linear sag 16 V -> 9 V (below the fitted 10 V: clamped) with a PWM table on one
    module and a constant 12 V on another, a passive module between them, the compiled step (CasADi's virtual
    machine and generated C; voltages packed after the PWM, sampled per step) equals the NumPy reference."""
    thr = surge_thrusters(t200_map, 2)
    mods = (Module(name="A", params=body(), thrusters=thr), Module(name="P", params=body()),
            Module(name="C", params=body(), thrusters=thr))  # fmt: skip
    X0 = np.array([state_vector(), state_vector((0.0, 3.0, 0.0)), state_vector((0.0, 6.0, 0.0))])
    inputs = {
        "A": ModuleInput(
            pwm_times=np.array([0.0, 0.5]),
            pwm_values=np.array([[1750.0, 1300.0], [1650.0, 1800.0]]),
            voltage_times=np.array([0.0, 1.0]),
            voltage_values=np.array([16.0, 9.0]),
        ),
        "C": ModuleInput(pwm_values=np.array([[1450.0, 1700.0]]), voltage_values=np.array([12.0])),
    }
    runs = []
    for backend in ("numpy", "compiled"):
        sim = Simulation(Morphology(modules=mods), X0, inputs=inputs,
                         options=SimOptions(dt=0.01, backend=backend, codegen=codegen))  # fmt: skip
        sim.run_until(1.0)
        traj = sim.trajectory()
        runs.append((sim.X.copy(), traj.column("A.thrust1"), traj.column("C.thrust2")))
    for ref, comp in zip(*runs, strict=True):
        assert np.allclose(ref, comp, rtol=PATHS_RTOL, atol=1e-12)
    assert runs[0][0][0, 7] > 0.1 and runs[0][0][2, 7] > 0.05  # both moved


def test_voltages_outside_the_fitted_range_are_clamped(t200_map) -> None:
    """A battery above the fitted 10..20 V gives the thrust at 20 V (the map is not extrapolated)."""
    mor = Morphology(modules=(Module(name="A", params=body(), thrusters=surge_thrusters(t200_map, 1)),))
    thrusts = []
    for volt in (20.0, 25.2):
        inp = ModuleInput(pwm_values=np.array([[1800.0]]), voltage_values=np.array([volt]))
        sim = Simulation(mor, np.array([state_vector()]), inputs={"A": inp},
                         options=SimOptions(codegen="never"))  # fmt: skip
        sim.step(1)
        thrusts.append(sim.trajectory().column("A.thrust1")[0])
    assert thrusts[0] == thrusts[1]


def test_allocation_at_low_voltage_needs_more_pwm(t200_map) -> None:
    """Allocation inverts the map at the battery's voltage: the same surge force needs a larger PWM offset at
    12 V than at 20 V, and at each voltage the PWM is the closed-form inverse ``e + x_ref (T / k)^(1/n)``
    (forward law) and produces the wanted thrust there."""
    thr = surge_thrusters(t200_map, 1)
    wanted = 15.0
    pwm = {}
    for volt in (12.0, 20.0):
        alloc = allocate([wanted, 0, 0, 0, 0, 0], thr, voltage_V=volt)
        k, e, n = t200_map.law("forward").at(volt - t200_map.nominal_voltage_V)
        assert alloc.pwm_us[0] == pytest.approx(
            1500.0 + e + REFERENCE_US * (wanted / k) ** (1.0 / n), rel=1e-12
        )
        assert alloc.thrust[0] == pytest.approx(wanted, rel=1e-9)
        pwm[volt] = alloc.pwm_us[0]
    assert pwm[12.0] > pwm[20.0] + 20.0


def current_by_hand(model: PowerLawMap, pwm: float, volt: float) -> float:
    """The forward current law ``k(V) ((x - e(V)) / x_ref)^n(V)`` written out from the map's coefficients, A."""
    dv = volt - model.nominal_voltage_V
    k = model.forward_current_gain * math.exp(
        model.forward_current_gain_per_V * dv + model.forward_current_gain_per_V2 * dv**2
    )
    e = (
        model.forward_current_edge_us
        + model.forward_current_edge_per_V * dv
        + model.forward_current_edge_per_V2 * dv**2
    )
    n = (
        model.forward_current_exponent
        + model.forward_current_exponent_per_V * dv
        + model.forward_current_exponent_per_V2 * dv**2
    )
    return k * ((pwm - 1500.0 - e) / 100.0) ** n


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_electrical_energy_of_a_constant_command_is_v_i_t(table, t200_map, backend) -> None:  # type: ignore[no-untyped-def]
    """Hand integral: two thrusters at 1700 us for 2 s on a 16 V battery draw ``E = V (2 I) T``.

    I is the current law written out by hand; it is also within 5 % of the table's measured current at that
    point (16 V, 1700 us), so the energy is the hardware's. A module without a current law reports none.
    """
    thr = surge_thrusters(t200_map, 2)
    passive = Module(name="P", params=body())
    mor = Morphology(modules=(Module(name="A", params=body(), thrusters=thr), passive))
    X0 = np.array([state_vector(), state_vector((0.0, 5.0, 0.0))])
    inp = ModuleInput(pwm_values=np.array([[1700.0, 1700.0]]), voltage_values=np.array([16.0]))
    sim = Simulation(mor, X0, inputs={"A": inp},
                     options=SimOptions(dt=0.01, energy=True, backend=backend, codegen="never"))  # fmt: skip
    sim.run_until(2.0)
    current = current_by_hand(t200_map, 1700.0, 16.0)
    measured = float(table.current_A[(table.voltage_V == 16.0) & (table.pwm_us == 1700.0)][0])
    assert current == pytest.approx(measured, rel=0.05)
    e = sim.energy()
    assert e.electrical[0] == pytest.approx(16.0 * 2 * current * 2.0, rel=1e-12)
    assert math.isnan(e.electrical[1])
    summary = e.to_dict()
    assert summary["electrical_J"] == pytest.approx(e.electrical[0], rel=1e-15)
    assert "electrical_J" not in summary["per_module"]["P"]
    # the electrical energy exceeds the thrusters' mechanical work (propulsive efficiency < 1)
    assert e.electrical[0] > e.thruster_work[0] > 0.0


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_the_composite_rigid_body_takes_the_supply_voltage_like_the_reference(t200_map, backend) -> None:  # type: ignore[no-untyped-def]
    """Engines: the same sag on a welded chain A-P-C (one rigid component), integrated as one composite rigid
    body (decision 013), equals the Udwadia–Kalaba reference on the NumPy engine (1e-9): the voltage reaches every
    module's thrust inside the component, not only free modules'."""
    thr = surge_thrusters(t200_map, 2)
    mods = (Module(name="A", params=body(), thrusters=thr), Module(name="P", params=body()),
            Module(name="C", params=body(), thrusters=thr))  # fmt: skip
    X0 = np.array([state_vector(), state_vector((0.0, 0.5, 0.0)), state_vector((0.0, 1.0, 0.0))])
    welds = tuple(
        connection_from_poses(
            a, b, X0[i, 0:3], X0[i, 3:7], X0[j, 0:3], X0[j, 3:7], 0.5 * (X0[i, 0:3] + X0[j, 0:3])
        )
        for a, b, i, j in (("A", "P", 0, 1), ("P", "C", 1, 2))
    )
    inputs = {
        "A": ModuleInput(pwm_values=np.array([[1750.0, 1650.0]]), voltage_times=np.array([0.0, 1.0]),
                         voltage_values=np.array([16.0, 10.5])),
        "C": ModuleInput(pwm_values=np.array([[1450.0, 1700.0]]), voltage_values=np.array([12.0])),
    }  # fmt: skip
    finals = []
    for b, method in (("numpy", "udwadia-kalaba"), (backend, "composite")):
        opts = SimOptions(dt=0.01, backend=b, codegen="always" if b == "compiled" else "never",
                          constraints=ConstraintOptions(method=method))  # fmt: skip
        sim = Simulation(Morphology(modules=mods, connections=welds), X0, inputs=inputs, options=opts)
        sim.run_until(1.0)
        finals.append((sim.X.copy(), sim.trajectory().column("A.thrust1")))
    assert np.allclose(finals[0][0], finals[1][0], rtol=0, atol=1e-9)
    assert np.allclose(finals[0][1], finals[1][1], rtol=0, atol=1e-9)
    assert finals[0][0][0, 7] > 0.05  # the chain moved


def test_the_simulation_reports_the_voltage_held_over_the_next_step(t200_map) -> None:  # type: ignore[no-untyped-def]
    """``Simulation.supply_voltages``: the table linearly interpolated at the current time (the value the next
    step holds, as the engines sample it), the map's nominal voltage without an input, nothing for a module
    whose maps ignore voltage (here: no thrusters)."""
    mods = (Module(name="A", params=body(), thrusters=surge_thrusters(t200_map, 1)),
            Module(name="B", params=body(), thrusters=surge_thrusters(t200_map, 1)), Module(name="P", params=body()))  # fmt: skip
    X0 = np.array([state_vector(), state_vector((0.0, 3.0, 0.0)), state_vector((0.0, 6.0, 0.0))])
    sag = ModuleInput(voltage_times=np.array([0.0, 1.0]), voltage_values=np.array([16.0, 12.0]))
    sim = Simulation(
        Morphology(modules=mods), X0, inputs={"A": sag}, options=SimOptions(dt=0.01, codegen="never")
    )
    assert sim.supply_voltages == {"A": 16.0, "B": t200_map.nominal_voltage_V}
    sim.run_until(0.25)
    assert sim.supply_voltages["A"] == pytest.approx(15.0, rel=1e-12)
    assert "P" not in sim.supply_voltages
