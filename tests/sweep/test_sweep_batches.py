"""Batches of samples in one task and one library per morphology kind (issue 17, build item 3; decision 021).

References: each sample run alone (:func:`run_sample`: a plain :class:`Simulation` of the sample with the
baked compiled step, pinned bit for bit against the public API by ``test_sweep_closed_loop``) and the NumPy
engine. A batch must give every sample the trajectory, end metrics and status it has alone, to the rounding of
the parameterised step; a sample that fails fails alone.
"""

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from murkit.sim.codegen.parameters import TEMPLATES, parameters_as_inputs
from murkit.sim.simulation import Simulation
from murkit.sweep import load_sweep
from murkit.sweep.runner import batch_size
from murkit.sweep.sample import prepare_library, run_batch, run_sample, sample_job

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sweep-case-b.yaml"
#: The parameterised step differs from the baked one by CasADi's constant folding (~1e-14 per step); over
#: 3000 steps of case B's damped surge the positions (m) agree far below this.
BATCH_ATOL = 1e-10
HAS_CC = shutil.which("gcc") is not None or shutil.which("cc") is not None


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Compiled libraries go to a temporary cache."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def jobs(n, duration=5.0):
    """The first ``n`` samples of case B, shortened to ``duration`` s."""
    plan = load_sweep(EXAMPLE)
    out = []
    for k in range(n):
        _, job = sample_job(plan, k)
        out.append(dataclasses.replace(job, duration=duration))
    return out


def test_a_batch_gives_each_sample_what_it_gives_alone():
    """Samples of case B with drawn damping and masses: in one batch (one set of graphs for all of them, the
    parameters as an input) each has the rows, end metrics and status it has when run alone (baked)."""
    TEMPLATES.clear()
    js = jobs(4)
    alone = [run_sample(j) for j in js]
    together = run_batch(tuple(js))
    assert [o.index for o in together] == [j.index for j in js]
    for a, b in zip(alone, together, strict=True):
        assert a.status == b.status == "done"
        assert a.data.shape == b.data.shape and a.columns == b.columns
        assert np.max(np.abs(a.data - b.data)) <= BATCH_ATOL
        for name, value in a.metrics.items():
            assert b.metrics[name] == pytest.approx(value, abs=BATCH_ATOL)
    # the drawn parameters really differ between the samples (else the test would prove nothing)
    assert len({round(o.metrics["final.A.yaw"], 9) for o in together}) == len(js)


def test_a_failing_sample_in_a_batch_fails_alone():
    """A sample whose state is not finite is recorded failed with its message, and the other samples of its
    batch are done as they are alone."""
    js = jobs(3, duration=1.0)
    bad = dataclasses.replace(js[1], X0=np.full_like(js[1].X0, np.nan))
    out = run_batch((js[0], bad, js[2]))
    assert [o.status for o in out] == ["done", "failed", "done"]
    assert out[1].message
    ref = run_sample(js[2])
    assert np.max(np.abs(out[2].data - ref.data)) <= BATCH_ATOL


def test_batch_size_keeps_every_worker_busy():
    """At least four batches per worker where there are samples enough, never more than sixteen samples per
    task, at least one."""
    assert batch_size(8, 2) == 1
    assert batch_size(1000, 2) == 16
    assert batch_size(100, 2) == 12
    assert batch_size(0, 4) == 1
    for n, w in [(10, 1), (1000, 8), (57, 3)]:
        b = batch_size(n, w)
        assert 1 <= b <= 16 and (n // b >= 4 * w or b == 1)


@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_the_sweep_library_is_compiled_once_and_every_sample_steps_in_c():
    """For a sweep whose steps repay the compile, the client compiles the parameterised library once; a later
    sample of another drawn mass and damping finds it in the cache and steps in C from its first step."""
    js = jobs(2)
    assert prepare_library(js[0], 1000)
    with parameters_as_inputs():
        sim = Simulation(
            js[1].morphology, js[1].X0, env=js[1].env, inputs=js[1].inputs, options=js[1].options
        )
    assert sim.runner is not None and sim.runner.mode == "c" and sim.runner.cache_hit
    # a baked simulation of the same sample has its own source, not in the cache
    plain = Simulation(js[1].morphology, js[1].X0, env=js[1].env, inputs=js[1].inputs, options=js[1].options)
    assert plain.runner is not None and plain.runner.mode == "vm"
    # a sweep too short to repay a compile compiles nothing
    short = dataclasses.replace(js[0], duration=0.5, options=dataclasses.replace(js[0].options, dt=0.02))
    assert not prepare_library(short, 1)
