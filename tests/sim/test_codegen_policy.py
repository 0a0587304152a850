"""``codegen: auto`` uses a cached library whenever one exists and compiles when the run pays (issue 17, item 1).

The rule (murkit.sim.codegen.policy): compile iff ``n_left * c_vm * (1 - 1/S) > T_compile``, ``T_compile``
the linear model scaled by the median measured/modelled ratio of this machine's recorded compiles. The rule is
checked on hand-computed cases on both sides of the break-even; the runner's decision on a real morphology with
margins of about 40x either way (so the measured per-step cost, which a busy machine changes by a few times,
cannot flip it); the cache hit at creation; and the summary keys through the CLI, cold and warm.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.sim import SimOptions, Simulation
from murkit.sim.codegen import cache, policy
from murkit.sim.codegen.runner import engine_summary

compiler = cache.find_compiler()
needs_cc = pytest.mark.skipif(compiler is None, reason="needs a C compiler")


def test_the_rule_on_both_sides_of_break_even() -> None:
    """1e-4 s per VM step, S = 8: each step left saves 1e-4 * 7/8 = 8.75e-5 s; a 1 s compile breaks even at
    11,428.6 steps."""
    assert policy.C_SPEEDUP == 8.0
    per_step, steps = 1e-4, 1000
    assert not policy.compile_pays(11_428, per_step * steps, steps, 1.0)
    assert policy.compile_pays(11_429, per_step * steps, steps, 1.0)
    assert not policy.compile_pays(10**9, 1.0, policy.MEASURE_STEPS - 1, 1.0)  # not measured yet
    # end unknown: ski rental on the time spent so far
    assert not policy.compile_pays(None, 0.99, steps, 1.0) and policy.compile_pays(None, 1.01, steps, 1.0)


def test_the_model_is_corrected_by_the_machines_measured_compiles(tmp_path: Path) -> None:
    """No record: the model (0.094 s + 1.23e-4 s per instruction: 1.324 s at 10,000). Three compiles measured at
    twice the model and one at four times: the median ratio 2 scales it; a record that is not ours is ignored."""
    assert policy.expected_compile_time(10_000, tmp_path) == pytest.approx(1.324)
    for size, factor in ((2_000, 2.0), (8_000, 2.0), (30_000, 4.0), (5_000, 2.0)):
        policy.record_compile(tmp_path, size, factor * (0.094 + 1.23e-4 * size))
    assert policy.machine_factor(tmp_path) == pytest.approx(2.0)
    assert policy.expected_compile_time(10_000, tmp_path) == pytest.approx(2.648)
    (tmp_path / policy.HISTORY_NAME).write_text("not json")
    assert policy.machine_factor(tmp_path) == 1.0


SCENARIO = """\
murkit: 1
name: tank-pair
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.338, 0]}
connections:
  - {between: [A, B], ports: [starboard, port]}
inputs:
  A: {wrench: [10, 0, 0, 0, 0, 1]}
simulation: {duration: DURATION, dt: 0.005CODEGEN}
"""


def _sim(tmp_path: Path, codegen: str) -> Simulation:
    from murkit.cli.file_kind import load_morphology_scenario

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.replace("DURATION", "1.0").replace("CODEGEN", ""))
    sc = load_morphology_scenario(path)
    opts = SimOptions(dt=0.005, codegen=codegen, energy=True)
    return Simulation(sc.morphology, sc.X0, env=sc.env, inputs=sc.inputs, options=opts)


@needs_cc
def test_the_runner_compiles_for_a_long_run_and_not_for_a_short_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two welded BlueROVs (~5,800 instructions: ~0.8 s to compile; ~6e-5 s per VM step here). 400 steps left
    would save ~0.02 s (40x under the compile time): stays in the VM; 10^6 steps left would save ~50 s (60x
    over): compiles after its first measured chunk. The compiled steps continue the same trajectory (to 1e-12,
    as tests/sim/test_compiled_equals_reference.py requires of the two engines)."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))
    short, long_ = _sim(tmp_path, "auto"), _sim(tmp_path, "auto")
    short.run_until(2.0)
    assert short.engine_summary() == {"engine": "vm", "compile_time_s": 0.0, "compile_cache_hit": None}
    long_._engines.plan(10**6)
    long_.step(400)
    report = long_.engine_summary()
    assert (
        report["engine"] == "vm+c" and report["compile_cache_hit"] is False and report["compile_time_s"] > 0
    )
    np.testing.assert_allclose(long_.X, short.X, rtol=0, atol=1e-12)


@needs_cc
def test_a_cached_library_is_used_from_the_first_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))
    _sim(tmp_path, "always")  # compiles into the cache
    warm = _sim(tmp_path, "auto")
    assert warm.runner is not None and warm.runner.mode == "c" and warm.runner.cache_hit is True
    warm.run_until(0.5)
    assert warm.engine_summary() == {"engine": "c", "compile_time_s": 0.0, "compile_cache_hit": True}


def test_engine_summary_without_compiled_runners() -> None:
    assert engine_summary([], numpy_used=True) == {
        "engine": "numpy",
        "compile_time_s": 0.0,
        "compile_cache_hit": None,
    }


def _cli(tmp_path: Path, name: str, duration: float, codegen: str | None) -> dict:
    path = tmp_path / f"{name}.yaml"
    text = SCENARIO.replace("DURATION", repr(duration))
    path.write_text(text.replace("CODEGEN", f", codegen: {codegen}" if codegen else ""))
    env = {**os.environ, "MURKIT_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / name
    cmd = [sys.executable, "-m", "murkit.cli", "simulate", str(path), "--out", str(out), "--no-figures"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text())


@needs_cc
def test_summary_says_which_engine_ran_cold_and_warm(tmp_path: Path) -> None:
    """Cold cache, a 1 s run: the VM (compiling would not pay). ``codegen: always`` fills the cache (a compile
    of measured time). Then the default run uses the cached library: C, no compile time, a cache hit."""
    cold = _cli(tmp_path, "cold", 1.0, None)
    assert (cold["engine"], cold["compile_time_s"], cold["compile_cache_hit"]) == ("vm", 0.0, None)
    filled = _cli(tmp_path, "fill", 1.0, "always")
    assert filled["engine"] == "c" and filled["compile_cache_hit"] is False and filled["compile_time_s"] > 0
    warm = _cli(tmp_path, "warm", 1.0, None)
    assert (warm["engine"], warm["compile_time_s"], warm["compile_cache_hit"]) == ("c", 0.0, True)
