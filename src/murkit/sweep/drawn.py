"""A sample's modules built from the validated plan, without the scenario loader (a sweep worker's fast path).

The plan's nominal scenario was validated once, in the client, by the strict loader. A sample whose drawn
values are all module parameters of :data:`DIRECT_FIELDS` differs from it only in those parameters, so its
modules are the nominal ones with new :class:`~murkit.params.vehicle.ModuleParams`, built with the same
values and the same arithmetic as the loader's path (:func:`murkit.sweep.plan.sample_document`, then
:func:`murkit.params.preset.preset_from_dict`): the drawn entry written into the nominal vector, the inertia
kept about the centre of mass when the mass varies. Poses, connections, inputs, events and options are the
nominal scenario's (the document's, unchanged by such a draw).

The checks that can fail for a drawn value are kept:

- the plausibility bound of preset numbers (:data:`murkit.formats.limits.MAX_PARAMETER`);
- every check of :class:`~murkit.params.vehicle.ModuleParams`: a positive finite mass, a symmetric positive
  definite inertia (and the rigid-body triangle inequality where the preset does not waive it), hydrodynamic
  coefficients that are positive magnitudes, a positive volume, a positive definite ``M_RB + M_A``;
- RK4's stability for the modules free during the whole run
  (:func:`murkit.scenario.morphology.check_free_modules_stable`).

A draw that fails one of them, or that varies anything else (initial conditions, inputs, volume, centre of
buoyancy: their document paths have more to check), returns None and the caller builds the sample with the
strict loader, which gives its refusal and message (:func:`murkit.sweep.sample.sample_job`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from murkit.errors import MurkitInputError
from murkit.formats.limits import MAX_PARAMETER
from murkit.multibody.morphology import Module
from murkit.params.vehicle import ModuleParams
from murkit.scenario.morphology import MorphologyScenario, check_free_modules_stable
from murkit.sweep.plan import SweepPlan

DIRECT_FIELDS: frozenset[str] = frozenset(
    {"mass", "inertia", "added_mass", "linear_damping", "quadratic_damping"}
)
"""Preset keys whose drawn values are written into the module parameters directly (see the module docstring)."""


def direct_applies(plan: SweepPlan) -> bool:
    """Whether every uncertain parameter of ``plan`` is a module parameter of :data:`DIRECT_FIELDS`."""
    return all(p.group == "preset" and p.field in DIRECT_FIELDS for p in plan.spec.parameters)


def drawn_params(nominal: ModuleParams, drawn: Mapping[tuple[str, int | None], float]) -> ModuleParams:
    """The parameters of a module with drawn values written in (the loader's values, its checks).

    Parameters
    ----------
    nominal : ModuleParams
        The module's nominal parameters (about its centre of mass).
    drawn : mapping of (field, index) to float
        Drawn values: ``("mass", None)``, ``("inertia", i)`` (diagonal entry i, kg m^2), ``(<vector>, i)``
        for the hydrodynamic 6-vectors (positive magnitudes, SI).

    Returns
    -------
    ModuleParams

    Raises
    ------
    ParameterError
        Where :class:`~murkit.params.vehicle.ModuleParams` refuses the values.
    ValueError
        For a value beyond :data:`~murkit.formats.limits.MAX_PARAMETER`.
    """
    changes: dict[str, object] = {}
    inertia = np.array(nominal.inertia, dtype=float)
    for (field, index), value in drawn.items():
        if not abs(value) <= MAX_PARAMETER:
            raise ValueError(f"{field}: {value} is beyond the plausible {MAX_PARAMETER:g}")
        if field == "mass":
            changes["mass"] = float(value)
        elif field == "inertia":
            assert index is not None
            inertia[index, index] = value
        else:
            assert index is not None
            vec = np.array(changes.get(field, getattr(nominal, field)), dtype=float)
            vec[index] = value
            changes[field] = vec
    changes["inertia"] = inertia
    return dataclasses.replace(nominal, **changes)  # type: ignore[arg-type]


def direct_morphology_scenario(plan: SweepPlan, values: Mapping[str, float]) -> MorphologyScenario | None:
    """The scenario of a sample with drawn module parameters, or None where the strict loader must build it.

    Parameters
    ----------
    plan : SweepPlan
        With :func:`direct_applies`.
    values : mapping of label to value
        The sample's drawn values (:func:`murkit.sweep.uncertainty.draw_values`).

    Returns
    -------
    MorphologyScenario or None
        The nominal scenario with the drawn parameters in its modules; None when a check refuses a value
        (the loader then reports it) or when the plan varies anything but :data:`DIRECT_FIELDS`.
    """
    if not direct_applies(plan):
        return None
    nominal = plan.scenario
    per_module: dict[str, dict[tuple[str, int | None], float]] = {}
    for p in plan.spec.parameters:
        for module, label in zip(p.modules, p.labels(), strict=True):
            per_module.setdefault(module, {})[(p.field, p.index)] = float(values[label])
    modules: list[Module] = []
    try:
        for nominal_module in nominal.morphology.modules:
            drawn = per_module.get(nominal_module.name)
            params = nominal_module.params if not drawn else drawn_params(nominal_module.params, drawn)
            modules.append(dataclasses.replace(nominal_module, params=params) if drawn else nominal_module)
        morphology = dataclasses.replace(nominal.morphology, modules=tuple(modules))
        if nominal.options.integrator == "rk4":
            welded = {end for c in nominal.morphology.connections for end in (c.a, c.b)}
            welded |= {end for ev in nominal.events if ev.kind == "connect" for end in (ev.a, ev.b)}
            check_free_modules_stable(morphology, nominal.env, nominal.options.dt, welded, plan.file)
    except (MurkitInputError, ValueError):
        return None
    return dataclasses.replace(nominal, morphology=morphology)
