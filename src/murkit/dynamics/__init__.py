"""Single-module kinetics (spec 01): Fossen's model, restoring forces, current, and the planar reduction."""

from murkit.dynamics.fossen import (
    STATE_SIZE,
    HydroTerms,
    coriolis_matrix,
    damping_force,
    kinetic_energy,
    module_rhs,
    nu_dot_unconstrained,
    restoring_force,
    terms_from_params,
)
from murkit.dynamics.planar import planar_rhs

__all__ = [
    "STATE_SIZE",
    "HydroTerms",
    "coriolis_matrix",
    "damping_force",
    "kinetic_energy",
    "module_rhs",
    "nu_dot_unconstrained",
    "planar_rhs",
    "restoring_force",
    "terms_from_params",
]
