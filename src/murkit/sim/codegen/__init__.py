"""The compiled engine of the simulator (spec 02).

CasADi graphs of the RK4 step (graph), their C source with the k-step driver (driver), the compiler and its
private cache (cache), the ctypes binding (binding) and the runner (runner).
"""

from murkit.sim.codegen.graph import CompiledStepper, build_stepper
from murkit.sim.codegen.runner import CODEGEN_MODES, StepRunner

__all__ = ["CODEGEN_MODES", "CompiledStepper", "StepRunner", "build_stepper"]
