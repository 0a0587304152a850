"""Supply voltage and electrical current of a module's thrusters (issue 16, items 2 and 3).

A module's thrusters share one battery: its voltage ``V`` (V) reaches every voltage-dependent thrust map
(:class:`~murkit.propulsion.power_law.PowerLawMap`, clamped to the voltages it was fitted on). The source's
laws (:class:`~murkit.propulsion.params.PropellerMap`, :class:`~murkit.propulsion.params.StaticPwmMap`) have
no voltage dependence and ignore it. Where every thruster's map carries a current law, the electrical power
drawn is ``P = V sum_j I_j(PWM_j, V)`` (W) and its integral over a run the electrical energy (J).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from murkit.propulsion.params import ThrusterParams
from murkit.propulsion.power_law import PowerLawMap, power_law_current, voltage_note


def voltage_dependent(thrusters: Sequence[ThrusterParams]) -> bool:
    """Whether any thruster of a module has a voltage-dependent map (:class:`PowerLawMap`)."""
    return any(isinstance(th.model, PowerLawMap) for th in thrusters)


def nominal_voltage(thrusters: Sequence[ThrusterParams]) -> float | None:
    """The nominal supply voltage of a module's maps, V: the first :class:`PowerLawMap`'s, else None."""
    for th in thrusters:
        if isinstance(th.model, PowerLawMap):
            return th.model.nominal_voltage_V
    return None


def has_current_law(thrusters: Sequence[ThrusterParams]) -> bool:
    """Whether every thruster of a (non-empty) module has a map with a current law."""
    return bool(thrusters) and all(
        isinstance(th.model, PowerLawMap) and th.model.has_current for th in thrusters
    )


def supply_current(
    pwm_us: np.ndarray, thrusters: Sequence[ThrusterParams], voltage_V: np.ndarray | float
) -> np.ndarray:
    """Current drawn by each thruster at its PWM and the module's supply voltage, A.

    Parameters
    ----------
    pwm_us : (n_thrusters,) or (m, n_thrusters) array
        Commands, us.
    thrusters : sequence of ThrusterParams
        With current laws (:func:`has_current_law`).
    voltage_V : float or (m,) array
        Supply voltage, V, one per row of ``pwm_us`` (each current law clamps it to its fitted range).

    Returns
    -------
    array of the shape of ``pwm_us``
        Current per thruster, A.
    """
    pwm = np.asarray(pwm_us, dtype=float)
    out = np.zeros(pwm.shape)
    for j, th in enumerate(thrusters):
        assert isinstance(th.model, PowerLawMap)
        out[..., j] = power_law_current(pwm[..., j], th.model, voltage_V)
    return out


def supply_voltage_notes(thrusters: Sequence[ThrusterParams], voltages_V: Sequence[float]) -> list[str]:
    """Why some of a module's supply voltages lie outside what its maps were fitted on (one note per map).

    Parameters
    ----------
    thrusters : sequence of ThrusterParams
    voltages_V : sequence of float
        The voltages the module sees (a constant, or the values of its time table), V.

    Returns
    -------
    list of str
        :func:`~murkit.propulsion.power_law.voltage_note` of the lowest and highest voltage outside the
        range of each distinct :class:`PowerLawMap`; empty when all lie inside (or no map depends on voltage).
    """
    notes: list[str] = []
    seen: list[PowerLawMap] = []
    for th in thrusters:
        m = th.model
        if not isinstance(m, PowerLawMap) or m in seen:
            continue
        seen.append(m)
        for v in sorted({min(voltages_V), max(voltages_V)}):
            note = voltage_note(m, v)
            if note is not None:
                notes.append(f"thruster '{th.name}': {note}")
    return notes
