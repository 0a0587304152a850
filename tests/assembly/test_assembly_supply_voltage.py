"""The closed-loop assembly controller allocates at the battery's voltage (issue 16, item 3; decision 014).

A BlueROV (preset bluerov-tank) whose six thrusters follow the power-law map fitted on Blue Robotics' published
T200 table (``T200 Public Performance Data 10-20V, September 2019``, shipped as
``murkit/sysid/data/t200_bluerobotics_2019.csv``; the fit as in ``tests/sim/test_supply_voltage.py``) holds
station at 1 m depth against a constant push of 15 N forward and 10 N down while its battery sags from 16 V
(the map's nominal voltage) to 12 V between t = 4 s and 5 s. What each test checks against:

- **the map, inverted at the run's voltage**: every PWM the controller sends after the sag produces, by the
  map at the battery's voltage (the table interpolated here, not read from the simulator), the thrust it
  allocated, within the map's own inversion tolerance (its inverse is closed form: round-off); the simulator's
  applied thrust is the same (the engine's evaluation of the map).
- **the closed loop**: with the inversion exact the applied wrench is the commanded one, so tracking through
  and after the sag is that of a run on a full battery; the only difference is the ramp inside each 50 ms
  control period (the PWM is held while the battery drops 0.2 V).
- **the analytic miss of the old behaviour** (inversion at the nominal voltage, what the controller did before):
  a wanted forward thrust T gets ``x_0 = e_0 + x_ref (T / k_0)^(1/n_0)`` (coefficients at 16 V), which at 12 V
  gives ``k_V ((x_0 - e_V) / x_ref)^(n_V)``, about 30 % less at the thrusts here; a run whose controller cannot
  see the battery (its simulation hides it) applies exactly that, leaves the full-battery path by centimetres
  until its integral action has made up the loss, and tracks the sag worse.
"""

from __future__ import annotations

import dataclasses
from importlib import resources

import numpy as np
import pytest
from assembly_morphologies import build

from murkit.assembly.controller import AssemblyController, ControllerConfig
from murkit.backend import NUMPY
from murkit.multibody.morphology import Morphology
from murkit.propulsion.power_law import REFERENCE_US, PowerLawMap, power_law_thrust
from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import SimOptions, Simulation
from murkit.sysid.data import read_steady_points
from murkit.sysid.power_law_fit import fit_power_law_map

PERIOD = 0.05
SAG_TIMES = np.array([0.0, 4.0, 5.0, 30.0])
"""Battery table times, s: full until 4 s, a linear sag over 1 s, then held."""
FULL_V, LOW_V = 16.0, 12.0
PUSH = np.array([15.0, 0.0, 10.0, 0.0, 0.0, 0.0])
"""Constant external body wrench, N and N m: every thruster works well outside its dead band, inside its range."""
DURATION = 12.0
INVERSION_RTOL = 1e-9
"""The power-law inverse is closed form: map(inverse(T)) = T to round-off (the allocation's own check, 1e-9)."""
TRACKING_RTOL = 0.02
"""Sag run vs full-battery run, RMS position error after the sag's onset (measured: 0.1 % apart; the push's
own transient, 13 cm at 4 s decaying to 1.7 cm at 12 s, dominates both). The held PWM over each period while
the battery ramps is the only difference."""
DEVIATION_BOUND = 2e-3
"""Largest distance between the sag run's and the full-battery run's positions, m (measured 0.44 mm; the old
inversion: 37 mm)."""


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def t200_map() -> PowerLawMap:
    """The power-law map fitted on the whole published table (10-20 V, nominal 16 V)."""
    table = read_steady_points(str(resources.files("murkit.sysid") / "data" / "t200_bluerobotics_2019.csv"))
    return fit_power_law_map(table.pwm_us, table.thrust, voltage_V=table.voltage_V).model


class _HiddenBattery(Simulation):
    """A simulation whose battery the controller cannot see: it allocates at the map's nominal voltage."""

    @property
    def supply_voltages(self) -> dict[str, float]:
        return {}


def _run(model: PowerLawMap, volts: list[float], sim_type: type[Simulation] = Simulation):  # type: ignore[no-untyped-def]
    morph, X = build("single", depth=1.0)
    mod = morph.modules[0]
    thr = tuple(dataclasses.replace(th, model=model) for th in mod.thrusters)
    morph = Morphology(modules=(dataclasses.replace(mod, thrusters=thr),))
    inp = ModuleInput(wrench=PUSH, voltage_times=SAG_TIMES, voltage_values=np.array(volts))
    sim = sim_type(morph, X, inputs={"v0": inp}, options=SimOptions(dt=0.01, output_every=5))
    ctl = AssemblyController(ControllerConfig(period=PERIOD))
    calls = []

    def callback(t: float, s: Simulation) -> None:
        ctl(t, s)
        unit = ctl.units[0]
        assert unit.last is not None
        calls.append((t, unit.last.thrust_wanted.copy(), ctl.commanded["v0"].copy(), unit.layout))

    sim.set_controller(callback, PERIOD)
    sim.run_until(DURATION)
    log = {k: np.array([r[k] for r in ctl.log]) for k in ctl.log[0]}
    return sim, ctl, log, calls


def _miss_by_hand(model: PowerLawMap, tau: np.ndarray, volt: float) -> np.ndarray:
    """Thrust (N) at ``volt`` of the PWM that the nominal-voltage inverse gives for ``tau`` (module docstring)."""
    out = np.zeros(tau.shape)
    dv = volt - model.nominal_voltage_V
    for sign, direction in ((1.0, "forward"), (-1.0, "reverse")):
        k0, e0, n0 = model.law(direction).at(0.0)
        kv, ev, nv = model.law(direction).at(dv)
        x0 = e0 + REFERENCE_US * (np.abs(tau) / k0) ** (1.0 / n0)
        out = np.where(np.sign(tau) == sign, sign * kv * ((x0 - ev) / REFERENCE_US) ** nv, out)
    return out


def test_pwm_sent_after_a_sag_gives_the_allocated_thrust_at_the_battery_voltage(t200_map) -> None:  # type: ignore[no-untyped-def]
    """Map: after the sag every command gives, at the battery's voltage, the thrust allocated (1e-9)."""
    sim, ctl, _, calls = _run(t200_map, [FULL_V, FULL_V, LOW_V, LOW_V])
    checked = 0
    for t, wanted, pwm, layout in calls:
        volt = float(np.interp(t, SAG_TIMES, [FULL_V, FULL_V, LOW_V, LOW_V]))
        if t < SAG_TIMES[1]:
            continue
        # the allocated thrusts lie inside the range and outside the dead band at that voltage (no rounding)
        assert np.all((wanted > layout.lo) & (wanted < layout.hi)), t
        assert np.all((wanted > layout.edge_hi) | (wanted < layout.edge_lo)), t
        produced = power_law_thrust(NUMPY, pwm, t200_map, volt)
        assert np.allclose(produced, wanted, rtol=INVERSION_RTOL, atol=0.0), (t, volt)
        checked += 1
    assert checked == round((DURATION - SAG_TIMES[1]) / PERIOD)
    # the engine applies the same thrust: the last sample holds the last command at 12 V (no inflow term)
    traj = sim.trajectory()
    applied = np.array([traj.column(f"v0.thrust{j + 1}")[-1] for j in range(6)])
    assert np.allclose(applied, calls[-1][1], rtol=INVERSION_RTOL, atol=0.0)
    # the layout's limits are the 12 V ones: peak forward thrust of the table's map at 12 V, below 16 V's
    assert calls[-1][3].hi[0] == pytest.approx(float(power_law_thrust(NUMPY, 1900.0, t200_map, LOW_V)))
    assert calls[-1][3].hi[0] < 0.8 * calls[0][3].hi[0]
    assert not ctl.detections  # the detector expects the thrust of the voltage held: no false alarm


def test_tracking_through_a_sag_matches_a_full_battery_and_the_old_inversion_misses(t200_map) -> None:  # type: ignore[no-untyped-def]
    """Closed loop: position error after the sag's onset is that of a full battery (2 %); the nominal-voltage
    inversion applies the analytically predicted, ~30 % smaller thrust and tracks the sag worse."""
    _, _, full, _ = _run(t200_map, [FULL_V] * 4)
    _, _, sag, _ = _run(t200_map, [FULL_V, FULL_V, LOW_V, LOW_V])
    old_sim, _, old, old_calls = _run(t200_map, [FULL_V, FULL_V, LOW_V, LOW_V], _HiddenBattery)

    def rms_after(log: dict[str, np.ndarray]) -> float:
        e = log["position_error"][log["t"] >= SAG_TIMES[1]]
        return float(np.sqrt(np.mean(e**2)))

    def deviation(log: dict[str, np.ndarray]) -> float:
        d = [log[k] - full[k] for k in ("x", "y", "z")]
        return float(np.max(np.linalg.norm(np.stack(d, axis=1), axis=1)))

    assert rms_after(sag) <= (1.0 + TRACKING_RTOL) * rms_after(full)
    assert deviation(sag) < DEVIATION_BOUND
    assert not np.any(sag["saturated"])
    # the old behaviour: the simulator applies the analytic miss of the nominal inversion at 12 V
    wanted = old_calls[-1][1]
    traj = old_sim.trajectory()
    applied = np.array([traj.column(f"v0.thrust{j + 1}")[-1] for j in range(6)])
    by_hand = _miss_by_hand(t200_map, wanted, LOW_V)
    assert np.allclose(applied, by_hand, rtol=1e-9, atol=0.0)
    assert np.all(np.abs(by_hand) < 0.8 * np.abs(wanted))  # the map predicts > 20 % less thrust
    assert deviation(old) > 10.0 * DEVIATION_BOUND
    assert rms_after(old) > (1.0 + 10.0 * TRACKING_RTOL) * rms_after(full)


def test_the_cheap_voltage_update_equals_a_layout_built_at_that_voltage(t200_map) -> None:  # type: ignore[no-untyped-def]
    """Independent path: updating a 16 V layout to 12 V gives the limits and dead-zone edges of a layout built
    from scratch at 12 V (``assembly_layout(..., voltages=)``), the same geometry, and the QP allocator on it
    the same PWMs; an unchanged voltage returns the layout itself."""
    from murkit.assembly.allocation import QpAllocator, assembly_layout, layout_at_voltages
    from murkit.assembly.frame import assembly_frame

    morph, X = build("single", depth=1.0)
    mod = morph.modules[0]
    thr = tuple(dataclasses.replace(th, model=t200_map) for th in mod.thrusters)
    morph = Morphology(modules=(dataclasses.replace(mod, thrusters=thr),))
    frame = assembly_frame(morph, X, ["v0"])
    full = assembly_layout(frame, morph, voltages={"v0": FULL_V})
    low = assembly_layout(frame, morph, voltages={"v0": LOW_V})
    cheap = layout_at_voltages(full, {"v0": LOW_V})
    for name in ("B", "lo", "hi", "edge_lo", "edge_hi"):
        assert np.array_equal(getattr(cheap, name), getattr(low, name)), name
    assert layout_at_voltages(cheap, {"v0": LOW_V}) is cheap
    assert not np.allclose(full.hi, low.hi)
    qp = QpAllocator(full)
    qp.use_layout(cheap)
    a, b = qp.allocate(PUSH), QpAllocator(low).allocate(PUSH)
    assert np.allclose(a.pwm_us["v0"], b.pwm_us["v0"], rtol=0.0, atol=1e-6)
