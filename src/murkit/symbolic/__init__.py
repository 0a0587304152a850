"""The CasADi view of the vehicle model: named ``casadi.Function`` objects and C code generation."""

from murkit.symbolic.functions import (
    casadi_terms,
    generate_c,
    module_rhs_function,
    planar_rhs_function,
    symbolic_terms,
    terms_to_casadi,
)

__all__ = [
    "casadi_terms",
    "generate_c",
    "module_rhs_function",
    "planar_rhs_function",
    "symbolic_terms",
    "terms_to_casadi",
]
