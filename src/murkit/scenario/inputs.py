"""The ``inputs:`` section of a morphology scenario and each module's ``battery_voltage`` (spec 00).

``inputs.<name>`` gives a module a constant body wrench and PWM per thruster (a list, or a table
``{table: [[t, pwm_1 .. pwm_n], ...], interpolation}``); ``modules.<name>.battery_voltage`` its supply voltage
(:mod:`murkit.scenario.battery`). Together they become the module's :class:`~murkit.sim.inputs.ModuleInput`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.limits import MAX_DURATION_S
from murkit.multibody.morphology import Module
from murkit.params.preset import Preset
from murkit.propulsion.params import pwm_limits
from murkit.scenario.battery import with_battery_voltages
from murkit.scenario.morphology_schema import InputSpec, PwmTableSpec, ScenarioSpec
from murkit.sim.inputs import ModuleInput


def _pwm_table(key: str, table: PwmTableSpec, n_thr: int, file: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and PWM rows (us) of a PWM table: one column per thruster, times within the run bound."""
    rows = table.table
    if not rows or any(len(r) != n_thr + 1 for r in rows):
        raise ScenarioError(
            f"each table row must be [t, pwm_1 .. pwm_{n_thr}] ({n_thr + 1} numbers)",
            file=file,
            key=f"{key}.pwm.table",
        )
    arr = np.asarray(rows, dtype=float)
    times = arr[:, 0]
    if np.any(times < 0.0) or np.any(times > MAX_DURATION_S):
        raise ScenarioError(
            f"table times (first column) must lie in [0, {MAX_DURATION_S:g}] s",
            file=file,
            key=f"{key}.pwm.table",
        )
    return times, arr[:, 1:]


def _check_pwm_range(key: str, values: np.ndarray, table: bool, module: Module, file: str | None) -> None:
    """Refuse a PWM command outside its thruster's ``pwm_min_us .. pwm_max_us`` (where its thrust map holds)."""
    thr = module.thrusters
    lo, hi = pwm_limits(thr)
    bad = np.argwhere((values < lo) | (values > hi))
    if bad.size:
        r, k = (int(v) for v in bad[0])
        raise ScenarioError(
            f"PWM {values[r, k]:g} us is outside thruster {thr[k].name}'s range {thr[k].pwm_min_us:g}.."
            f"{thr[k].pwm_max_us:g} us (its preset's pwm_min_us, pwm_max_us; the thrust map holds only there)",
            file=file,
            key=f"{key}.pwm.table[{r}][{k + 1}]" if table else f"{key}.pwm[{k}]",
        )


def _pwm_input(key: str, inp: InputSpec, module: Module, file: str | None) -> dict[str, Any]:
    """The PWM fields of a module's :class:`~murkit.sim.inputs.ModuleInput` (none without a ``pwm`` key)."""
    if inp.pwm is None:
        return {}
    n_thr = len(module.thrusters)
    if n_thr == 0:
        raise ScenarioError(
            f"module '{module.name}' has no thrusters; use 'wrench'", file=file, key=f"{key}.pwm"
        )
    if isinstance(inp.pwm, PwmTableSpec):
        times, values = _pwm_table(key, inp.pwm, n_thr, file)
        _check_pwm_range(key, values, True, module, file)
        return {"pwm_times": times, "pwm_values": values, "interpolation": inp.pwm.interpolation}
    if len(inp.pwm) != n_thr:
        raise ScenarioError(
            f"module '{module.name}' has {n_thr} thrusters but {len(inp.pwm)} PWM values were given",
            file=file,
            key=f"{key}.pwm",
        )
    values = np.asarray([inp.pwm], dtype=float)
    _check_pwm_range(key, values, False, module, file)
    return {"pwm_values": values}


def _inputs(spec: ScenarioSpec, modules: Mapping[str, Module], file: str | None) -> dict[str, ModuleInput]:
    """Each module's inputs; the keys left out take :class:`~murkit.sim.inputs.ModuleInput`'s defaults."""
    out: dict[str, ModuleInput] = {}
    for name, inp in spec.inputs.items():
        key = f"inputs.{name}"
        if name not in modules:
            raise ScenarioError(
                f"inputs for unknown module '{name}' (modules: {', '.join(modules)})", file=file, key=key
            )
        fields = _pwm_input(key, inp, modules[name], file)
        if inp.wrench is not None:
            fields["wrench"] = np.asarray(inp.wrench)
        try:
            out[name] = ModuleInput(**fields)
        except MurkitInputError as err:
            raise ScenarioError(err.message, file=file, key=f"{key}.{err.key}") from None
    return out


def module_inputs(
    spec: ScenarioSpec, modules: Mapping[str, Module], presets: Mapping[str, Preset], file: str | None
) -> tuple[dict[str, ModuleInput], tuple[str, ...]]:
    """Each module's :class:`~murkit.sim.inputs.ModuleInput` and the notes about its supply voltage.

    Parameters
    ----------
    spec : ScenarioSpec
        The validated file.
    modules : mapping of module name to Module
    presets : mapping of module name to the Preset it was built from
    file : str or None
        The scenario file, for messages.

    Returns
    -------
    inputs : dict of module name to ModuleInput
    notes : tuple of str
        :func:`murkit.scenario.battery.with_battery_voltages`.

    Raises
    ------
    ScenarioError
        Naming the file and key of a wrong input.
    """
    return with_battery_voltages(spec.modules, modules, presets, _inputs(spec, modules, file), file)
