"""A morphology kind's library, once loaded from the cache, serves the process's later runners of the kind
(issue 17, sweeps, session 7; decision 021).

Reference: a runner that looks the library up in the cache the usual way (the hash of the C source, the
trusted-library check of the file): the later runner steps with the same library, so its states equal that
runner's to the last bit; and the CasADi virtual machine (an independent engine) to the trajectory tolerance.
A cache folder without the library is not answered from memory.
"""

import shutil

import numpy as np
import pytest
from test_codegen_parameters import TRAJECTORY_ATOL, bluerov_pair

from murkit.params.vehicle import Environment
from murkit.sim.codegen import StepRunner, build_stepper
from murkit.sim.codegen import runner as runner_module
from murkit.sim.system import MorphologySystem

pytestmark = pytest.mark.skipif(
    shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler"
)


def _steps(runner: StepRunner, X: np.ndarray, k: int = 150) -> np.ndarray:
    W = np.tile([1.0, -0.5, 0.3, 0.02, -0.01, 0.03], runner.stepper.n_modules)
    U = np.full(sum(runner.stepper.n_thrusters), 1560.0)
    done, _ = runner.advance(X.reshape(-1), W, U, k)
    assert done == k
    return runner.out[:k].copy()


def test_a_kinds_library_is_looked_up_once_per_cache_folder(tmp_path, monkeypatch):
    """After one runner of a kind loaded its library from the cache, a runner of the same kind with other
    module parameters takes it without the cache lookup and steps as a runner that did the lookup; another,
    empty cache folder is looked up again (no library there: the virtual machine)."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(runner_module, "_KIND_LIBRARIES", {})
    first_mor, X = bluerov_pair(1.0, 4.0)
    other_mor, _ = bluerov_pair(1.08, 6.5)
    first = build_stepper(MorphologySystem(morphology=first_mor, env=Environment()), 0.01, baked=False)
    other = build_stepper(MorphologySystem(morphology=other_mor, env=Environment()), 0.01, baked=False)
    assert first.kind == other.kind and not np.array_equal(first.params, other.params)
    assert StepRunner(first, codegen="always").mode == "c"  # compiled into the cache
    looked_up = StepRunner(other, codegen="auto")  # a fresh process's first runner: the cache lookup
    assert looked_up.mode == "c" and looked_up.cache_hit
    reference = _steps(looked_up, X)

    def no_lookup(*_: object, **__: object) -> None:
        raise AssertionError("the kind's library was looked up again")

    lookup = runner_module.cached_library
    monkeypatch.setattr(runner_module, "cached_library", no_lookup)
    again = StepRunner(other, codegen="auto")
    assert again.mode == "c" and again.cache_hit
    assert np.array_equal(_steps(again, X), reference)
    vm = _steps(StepRunner(other, codegen="never"), X)
    assert np.max(np.abs(vm - reference)) <= TRAJECTORY_ATOL
    assert np.max(np.abs(vm - _steps(StepRunner(first, codegen="never"), X))) > 1e-6  # the parameters differ

    monkeypatch.setattr(runner_module, "cached_library", lookup)  # the memo of the first folder is kept
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "empty"))
    assert StepRunner(other, codegen="auto").mode == "vm"
