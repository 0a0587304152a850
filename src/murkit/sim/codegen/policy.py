"""When compiling pays: the compile-time model and the ``codegen: auto`` decision (issue 17, build item 1).

**Use the cache first.** A library already compiled for the same C source (same morphology, step and
options) is loaded whenever it is in the cache: it costs the C generation and a hash check, tens of ms.

**Compile when this run pays for it.** Otherwise the run starts in CasADi's virtual machine (VM) and, once it
has measured the VM's cost of a step on its first :data:`MEASURE_STEPS` steps, compiles if and only if the
time the remaining steps would save exceeds the expected compile time::

    compile  <=>  n_left * c_vm * (1 - 1 / C_SPEEDUP)  >  T_compile(size)

with ``n_left`` the steps still to run (known from :meth:`murkit.sim.Simulation.run_until`), ``c_vm`` the
measured VM seconds per step (the recorded outputs included), ``C_SPEEDUP`` the lower bound of the measured
ratio VM / C per step, and the compile-time model, linear in the size of the generated code
(:attr:`~murkit.sim.codegen.graph.CompiledStepper.code_size`, instructions)::

    T_compile(size) = machine_factor * (COMPILE_FIXED_S + COMPILE_S_PER_INSTRUCTION * size)

fitted to C generation plus ``gcc -O1`` measured on the shared 2-core development machine at seven sizes
(2,221 to 34,375 instructions, 0.38 s to 4.5 s; one BlueROV, the BlueROV pair with its bracket, welded chains of
4 to 32 modules). ``machine_factor`` is the median ratio measured / modelled of the last
:data:`HISTORY_LENGTH` compiles on this machine, recorded in :data:`HISTORY_NAME` in the cache folder (1 with
no record), so a faster or busier machine corrects the model by itself. When the end of the run is not known
(stepping by hand), the ski-rental rule applies: compile once the VM has spent ``T_compile`` seconds.
"""

from __future__ import annotations

import json
import math
import os
import statistics
from pathlib import Path

#: Fixed part of the compile-time model, s (process start, headers, linking).
COMPILE_FIXED_S = 0.094
#: Compile seconds per instruction of the generated code (least squares over the seven measured sizes).
COMPILE_S_PER_INSTRUCTION = 1.23e-4
#: Lower bound of the measured ratio of a VM step to a C step, recorded outputs included (CPU time per step with
#: energy accounting: 13.6x one BlueROV, 12.7x the pair with its bracket, 11.1x two welded BlueROVs, 8.1x a
#: welded chain of 16; the lower bound keeps the decision on the safe side).
C_SPEEDUP = 8.0
#: VM steps measured before the decision (the first chunk of a run).
MEASURE_STEPS = 64
#: The record of measured compiles in the cache folder, and how many are kept.
HISTORY_NAME = "compile-times.json"
HISTORY_LENGTH = 16


def modelled_compile_time(code_size: int) -> float:
    """The compile-time model without the machine factor, s.

    Parameters
    ----------
    code_size : int
        Instructions of the generated code.
    """
    return COMPILE_FIXED_S + COMPILE_S_PER_INSTRUCTION * max(0, int(code_size))


def _history(folder: Path | None) -> list[tuple[int, float]]:
    """The recorded (code size, seconds) pairs; empty when there is no usable record."""
    if folder is None:
        return []
    try:
        doc = json.loads((folder / HISTORY_NAME).read_text(encoding="utf-8"))
        pairs = [(int(size), float(sec)) for size, sec in doc["compiles"]]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [(n, s) for n, s in pairs if n > 0 and math.isfinite(s) and s > 0.0][-HISTORY_LENGTH:]


def machine_factor(folder: Path | None) -> float:
    """Median of measured / modelled compile time over the recorded compiles (1 without a record).

    Parameters
    ----------
    folder : Path or None
        The cache folder holding :data:`HISTORY_NAME`.
    """
    pairs = _history(folder)
    if not pairs:
        return 1.0
    return float(statistics.median(s / modelled_compile_time(n) for n, s in pairs))


def expected_compile_time(code_size: int, folder: Path | None) -> float:
    """Expected seconds to generate and compile C for code of this size on this machine.

    Parameters
    ----------
    code_size : int
        Instructions of the generated code.
    folder : Path or None
        The cache folder (its record of measured compiles corrects the model).
    """
    return machine_factor(folder) * modelled_compile_time(code_size)


def record_compile(folder: Path, code_size: int, seconds: float) -> None:
    """Add a measured compile to the record (best effort: a record that cannot be written is skipped).

    Parameters
    ----------
    folder : Path
        The (trusted) cache folder.
    code_size : int
        Instructions of the generated code.
    seconds : float
        Wall time of C generation and compilation, s.
    """
    pairs = [*_history(folder), (int(code_size), float(seconds))][-HISTORY_LENGTH:]
    tmp = folder / f".{HISTORY_NAME}.{os.getpid()}.tmp"
    try:
        tmp.write_text(json.dumps({"compiles": pairs}), encoding="utf-8")
        os.chmod(tmp, 0o600)
        os.replace(tmp, folder / HISTORY_NAME)
    except OSError:
        tmp.unlink(missing_ok=True)


def compile_pays(steps_left: int | None, vm_seconds: float, vm_steps: int, compile_seconds: float) -> bool:
    """Whether compiling now pays (the module docstring's rule).

    Parameters
    ----------
    steps_left : int or None
        Steps the run still has to go; None when not known (the ski-rental rule then).
    vm_seconds : float
        Seconds spent in the VM so far, s.
    vm_steps : int
        Steps run in the VM so far.
    compile_seconds : float
        Expected compile time, s (:func:`expected_compile_time`).

    Returns
    -------
    bool
        False until :data:`MEASURE_STEPS` steps are measured.
    """
    if vm_steps < MEASURE_STEPS:
        return False
    if steps_left is None:
        return vm_seconds > compile_seconds
    per_step = vm_seconds / vm_steps
    return steps_left * per_step * (1.0 - 1.0 / C_SPEEDUP) > compile_seconds
