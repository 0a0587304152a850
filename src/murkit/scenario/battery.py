"""The ``battery_voltage`` of a scenario's modules: a constant or a time table, into each module's input.

``modules.<name>.battery_voltage`` is a supply voltage in V, or a table ``[[t_s, V], ...]`` linearly
interpolated in time (held before the first and after the last row), e.g. a sag. Left out, a module runs at
its preset's ``nominal_voltage`` (else at the nominal voltage of its thrust maps). Only voltage-dependent maps
(``type: power-law``) use it; the source's laws (``t200``, ``pwm-static``) have no voltage dependence and
ignore it, which the loader says in a note. A voltage outside the range a map was fitted on is clamped to it,
and said once in a note (:func:`murkit.propulsion.supply.supply_voltage_notes`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from murkit.errors import ScenarioError
from murkit.multibody.morphology import Module
from murkit.params.preset import Preset
from murkit.propulsion.supply import supply_voltage_notes, voltage_dependent
from murkit.scenario.morphology_schema import MAX_BATTERY_V, ModuleSpec
from murkit.sim.inputs import ModuleInput


def _table(spec: ModuleSpec, key: str, file: str | None) -> tuple[np.ndarray | None, np.ndarray]:
    """(times, voltages) of a module's ``battery_voltage`` (times None for a constant)."""
    value = spec.battery_voltage
    assert value is not None  # only called for a module that gives one
    if isinstance(value, int | float):
        return None, np.array([float(value)])
    if any(len(row) != 2 for row in value):
        raise ScenarioError("each battery voltage table row must be [t_s, V] (2 numbers)", file=file, key=key)
    rows = np.asarray(value, dtype=float)
    times, volts = rows[:, 0], rows[:, 1]
    if np.any(times < 0.0) or np.any(np.diff(times) <= 0.0):
        raise ScenarioError(
            "battery voltage table: times (s, first column) must be >= 0 and strictly increasing",
            file=file,
            key=key,
        )
    if np.any(volts <= 0.0) or np.any(volts > MAX_BATTERY_V):
        raise ScenarioError(
            f"battery voltage table: voltages (V, second column) must be in (0, {MAX_BATTERY_V:g}]",
            file=file,
            key=key,
        )
    return times, volts


def with_battery_voltages(
    specs: Mapping[str, ModuleSpec],
    modules: Mapping[str, Module],
    presets: Mapping[str, Preset],
    inputs: Mapping[str, ModuleInput],
    file: str | None,
) -> tuple[dict[str, ModuleInput], tuple[str, ...]]:
    """The inputs with each module's supply voltage, and the notes about voltages (module docstring).

    Parameters
    ----------
    specs : mapping of module name to ModuleSpec
    modules : mapping of module name to Module
    presets : mapping of module name to the Preset it was built from
    inputs : mapping of module name to ModuleInput
        The inputs of the ``inputs:`` section (wrench, PWM).
    file : str or None
        The scenario file, for messages.

    Returns
    -------
    inputs : dict of module name to ModuleInput
        With ``voltage_times``/``voltage_values`` set where a voltage is given or the preset has a nominal one.
    notes : tuple of str
        Voltages ignored (the source's laws) or clamped (outside a map's fitted range), one note each.
    """
    out = dict(inputs)
    notes: list[str] = []
    for name, spec in specs.items():
        key = f"modules.{name}.battery_voltage"
        thrusters = modules[name].thrusters
        if spec.battery_voltage is not None:
            times, volts = _table(spec, key, file)
            if thrusters and not voltage_dependent(thrusters):
                notes.append(
                    f"{key}: the thrust maps of '{name}' have no voltage dependence (the source's laws); "
                    "the voltage is ignored"
                )
        elif presets[name].nominal_voltage_V is not None and voltage_dependent(thrusters):
            times, volts = None, np.array([presets[name].nominal_voltage_V])
        else:
            continue
        if voltage_dependent(thrusters):
            notes.extend(f"{key}: {n}" for n in supply_voltage_notes(thrusters, list(volts)))
        base = out.get(name, ModuleInput())
        out[name] = dataclasses.replace(base, voltage_times=times, voltage_values=volts)
    return out, tuple(notes)
