"""Samples of one morphology kind stepped together in one compiled call (issue 17, build item 3; decision 021).

Reference: the per-sample path of a sweep's task (:func:`run_sample` of each sample with the parameters as an
input, each chunk one ``murkit_advance`` call of the same library). A group steps its samples in one
``murkit_advance_batch`` call that runs the same C loop per chunk, so each sample's rows, metrics, status,
message and steps must equal the per-sample path's to the last bit, and a sample whose run stops (a non-finite
state, a runaway) must stop alone, where and why it stops alone. Samples the group cannot hold (events, the
virtual machine) keep the per-sample path; a plan that stops matching the chunks asked for is dropped.
"""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from murkit.sim.codegen import batch
from murkit.sim.codegen.batch import chunk_lengths, step_group
from murkit.sim.codegen.parameters import parameters_as_inputs
from murkit.sim.codegen.runner import StepRunner
from murkit.sim.inputs import ModuleInput
from murkit.sim.options import MAX_CHUNK, Event
from murkit.sweep import group as group_module
from murkit.sweep import load_sweep
from murkit.sweep.aggregate import aggregate
from murkit.sweep.plan import plan_from_dict
from murkit.sweep.runner import SAMPLES_DIR, start_folder, write_sample
from murkit.sweep.sample import (
    _start,
    plan_payload,
    prepare_library,
    run_batch,
    run_draws,
    run_sample,
    sample_job,
)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sweep-case-b.yaml"
HAS_CC = shutil.which("gcc") is not None or shutil.which("cc") is not None
pytestmark = pytest.mark.skipif(not HAS_CC, reason="no C compiler: no compiled library to group on")
DURATION_S = 8.0
"""800 steps of 0.01 s: chunks of 256, 256, 256, 31 and 1 steps (the last one by ``run_until``)."""
RUNAWAY_SURGE_N = 1e5
"""A surge force on each module of case B that takes the pair past the speed of sound before the first chunk
ends (its terminal speed F / X_u is ~1e4 m/s): the runaway check stops the run at step 256."""
UNSTABLE_SURGE_DAMPING_KG_S = 7e3
"""Linear surge damping of module B that puts RK4 at dt = 0.01 s far outside its stability region (the
welded pair's surge time constant (m + X_udot) / X_u ~ 6 ms < dt): the state is non-finite within the first
chunk (step 28 to 36 for the drawn masses of case B's first samples)."""


@pytest.fixture(scope="module", autouse=True)
def _library(tmp_path_factory):
    """One private cache for the module, with case B's parameterised library compiled into it."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MURKIT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        assert prepare_library(jobs(1)[0], 1000)
        yield


def jobs(n, duration=DURATION_S):
    """The first ``n`` samples of case B (drawn damping of B and masses), shortened to ``duration`` s."""
    plan = load_sweep(EXAMPLE)
    return [dataclasses.replace(sample_job(plan, k)[1], duration=duration) for k in range(n)]


def per_sample(js):
    """The reference: each sample on its own simulation, a compiled call per chunk (no group)."""
    with parameters_as_inputs():
        return [run_sample(j) for j in js]


@pytest.fixture
def served(monkeypatch):
    """The runners that got a group's plan (to check that the grouped path really ran)."""
    got: list[StepRunner] = []
    preload = StepRunner.preload

    def spy(self, plan):
        got.append(self)
        preload(self, plan)

    monkeypatch.setattr(StepRunner, "preload", spy)
    return got


def assert_same(a, b):
    """Two outcomes equal to the last bit (``wall_time`` aside)."""
    assert (a.index, a.status, a.message, a.columns, a.steps) == (
        b.index,
        b.status,
        b.message,
        b.columns,
        b.steps,
    )
    assert a.data.shape == b.data.shape and a.data.tobytes() == b.data.tobytes()
    assert a.metrics == b.metrics


def test_chunk_lengths_are_the_chunks_a_sample_asks_for():
    """All but the last step in chunks of MAX_CHUNK (the last of them shorter), then one step."""
    assert chunk_lengths(800, MAX_CHUNK) == (256, 256, 256, 31, 1)
    assert chunk_lengths(257, 256) == (256, 1)
    assert chunk_lengths(1, 256) == (1,)
    assert sum(chunk_lengths(3000, 256)) == 3000
    with pytest.raises(ValueError):
        chunk_lengths(0, 256)


def test_a_group_gives_each_sample_the_per_sample_path_bit_for_bit(served):
    """Six samples of case B with drawn damping and masses, stepped in one compiled call: every row, metric,
    status and step count equals the per-sample path's, and every chunk of every sample came from the group."""
    js = jobs(6)
    reference = per_sample(js)
    together = run_batch(tuple(js))
    for a, b in zip(reference, together, strict=True):
        assert_same(a, b)
    assert len(served) == len(js)
    assert all(r.prestepped_chunks == len(chunk_lengths(800, MAX_CHUNK)) for r in served)
    assert len({o.metrics["final.A.yaw"] for o in together}) == len(js)  # the samples really differ


def test_a_sample_that_stops_in_a_group_stops_alone_with_its_message(served):
    """A runaway sample (stopped by the chunk-end check) and a non-finite one in a group of five: each fails
    where and with the message it fails alone, the rows before kept; the others are done as alone."""
    js = jobs(5)
    runaway = {k: ModuleInput(wrench=np.array([RUNAWAY_SURGE_N, 0, 0, 0, 0, 0])) for k in js[1].inputs}
    js[1] = dataclasses.replace(js[1], inputs=runaway)
    m = js[3].morphology
    b = m.modules[1]
    damping = np.array([UNSTABLE_SURGE_DAMPING_KG_S, 5, 5, 1e-3, 1e-3, 1e-3])
    unstable = dataclasses.replace(b, params=dataclasses.replace(b.params, linear_damping=damping))
    js[3] = dataclasses.replace(js[3], morphology=dataclasses.replace(m, modules=(m.modules[0], unstable)))
    reference = per_sample(js)
    together = run_batch(tuple(js))
    for a, b in zip(reference, together, strict=True):
        assert_same(a, b)
    assert [o.status for o in together] == ["done", "failed", "done", "failed", "done"]
    assert together[1].message.startswith("SolverError: runaway at t = 2.56 s (step 256)")
    assert together[3].message.startswith("SolverError: numerical fault at t = ")
    assert "became non-finite" in together[3].message and 0 < together[3].steps < 256
    assert len(served) == len(js)  # both were in the group


def pwm_table_plan():
    """One BlueROV (tank preset, six thrusters) under a linear PWM table with its mass drawn: 2 s at 5 ms."""
    rows = [[0.0, *[1500.0] * 6], [1.0, 1700, 1700, 1300, 1300, 1550, 1550], [2.0, *[1450.0] * 6]]
    return plan_from_dict({
        "murkit": 1,
        "name": "pwm-table",
        "modules": {"rov": {"preset": "bluerov-tank", "position": [0, 0, 0]}},
        "inputs": {"rov": {"pwm": {"table": rows, "interpolation": "linear"}}},
        "simulation": {"duration": 2.0, "dt": 0.005, "output_every": 4},
        "uncertainties": {
            "seed": 7,
            "parameters": [{"key": "mass", "modules": ["rov"], "distribution": "normal", "std": 0.05,
                            "relative": True}],
            "bands": ["rov.x"],
            "metrics": ["final.rov.x", "final.rov.yaw"],
        },
    })  # fmt: skip


def test_samples_driven_by_pwm_tables_are_grouped_with_a_command_row_per_step(served):
    """A PWM table interpolated linearly (a command row per step boundary): the samples of a drawn mass are
    grouped, every chunk served, and each equals the per-sample path to the last bit."""
    plan = pwm_table_plan()
    js = [sample_job(plan, k)[1] for k in range(3)]
    assert prepare_library(js[0], 1000)
    reference = per_sample(js)
    together = run_batch(tuple(js))
    for a, b in zip(reference, together, strict=True):
        assert_same(a, b)
    assert [o.status for o in together] == ["done"] * 3
    assert len(served) == 3 and all(r.prestepped_chunks == len(chunk_lengths(400, MAX_CHUNK)) for r in served)
    assert all(r._prestepped is None or r._prestepped.U.ndim == 2 for r in served)
    assert len({o.metrics["final.rov.x"] for o in together}) == 3


def test_samples_with_events_or_in_the_virtual_machine_keep_the_per_sample_path(served):
    """A disconnect event, or no compiled library (codegen: never), leaves a sample out of the group; it and
    the grouped samples beside it give the per-sample path's outcome."""
    js = jobs(4)
    js[1] = dataclasses.replace(js[1], events=(Event(t=3.0, kind="disconnect", a="A", b="B"),))
    js[2] = dataclasses.replace(js[2], options=dataclasses.replace(js[2].options, codegen="never"))
    reference = per_sample(js)
    together = run_batch(tuple(js))
    for a, b in zip(reference, together, strict=True):
        assert_same(a, b)
    assert len(served) == 2


def test_a_plan_that_stops_matching_is_dropped_and_the_run_steps_itself(served, monkeypatch):
    """A plan planned with other chunks than the simulation asks for (the third chunk shorter): the first two
    are served, then the runner leaves the plan and steps in C itself, and the sample equals the per-sample
    path; a plan with other wrenches is never served."""
    real = group_module.chunk_lengths
    monkeypatch.setattr(
        group_module, "chunk_lengths", lambda n, m: (256, 256, 128, 159, 1) if n == 800 else real(n, m)
    )
    js = jobs(2)
    reference = per_sample(js)
    together = run_batch(tuple(js))
    for a, b in zip(reference, together, strict=True):
        assert_same(a, b)
    assert [r.prestepped_chunks for r in served] == [2, 2]
    with parameters_as_inputs():
        sim = _start(js[0])[0]
    run = group_module.group_inputs(js[0], sim)[1]
    runner = sim.runner
    assert step_group([runner], [run["x0"]], [run["W"] + 1e-9], [run["U"]], run["lens"], check_every=0,
                      tol=run["tol"])  # fmt: skip
    done, _ = runner.advance(run["x0"], run["W"], run["U"], 256, tol=run["tol"])
    assert done == 256 and runner.prestepped_chunks == 0
    assert np.array_equal(runner.out[:done], reference_chunk(js[0]))


def reference_chunk(job):
    """The first chunk of ``job`` stepped by a runner of its own, without a plan."""
    with parameters_as_inputs():
        sim = _start(job)[0]
    run = group_module.group_inputs(job, sim)[1]
    done, _ = sim.runner.advance(run["x0"], run["W"], run["U"], 256, tol=run["tol"])
    return sim.runner.out[:done].copy()


RUN_BYTES = 800 * 16 * 2 * 8  # the plan of one of jobs()'s runs


@pytest.mark.parametrize(("task_runs", "expected"), [(None, [2, 2, 1]), (3, [2, 1])])
def test_groups_are_split_per_call_and_bounded_per_task(served, monkeypatch, task_runs, expected):
    """With room for two runs per call, five samples are stepped in three calls, each as alone; with room for
    three runs' plans in the task as well, three are stepped ahead (in calls of two and one) and the other two
    step alone. Every outcome is the one of its sample alone."""
    monkeypatch.setattr(group_module, "GROUP_BYTES_MAX", 2 * RUN_BYTES)
    if task_runs is not None:
        monkeypatch.setattr(group_module, "TASK_BYTES_MAX", task_runs * RUN_BYTES)
    calls = []
    real = group_module.step_group
    monkeypatch.setattr(
        group_module, "step_group", lambda rs, *a, **k: calls.append(len(rs)) or real(rs, *a, **k)
    )
    js = jobs(5)
    reference = per_sample(js)
    for a, b in zip(reference, run_batch(tuple(js)), strict=True):
        assert_same(a, b)
    assert calls == expected and batch.GROUP_BYTES_MAX > 2 * RUN_BYTES


def test_a_sweeps_files_are_byte_identical_with_and_without_groups(tmp_path, monkeypatch, served):
    """The files the client writes from a task's outcomes (every sample CSV, metrics.csv, bands.csv) are the
    same bytes with groups as without; the sample records differ only in wall_time."""
    plan = load_sweep(EXAMPLE)
    payload = plan_payload(plan)
    indices = tuple(range(6))
    folders = {}
    for name in ("groups", "alone"):
        if name == "alone":
            monkeypatch.setattr("murkit.sweep.sample.prestep", lambda pairs: {})
        out = start_folder(tmp_path / name, plan, len(indices))
        for outcome, values in run_draws(payload, indices):
            write_sample(out, plan, outcome, values)
        aggregate(out, plan, len(indices))
        folders[name] = out
    a, b = folders["groups"], folders["alone"]
    assert len(served) == len(indices)  # the first run was grouped, the second not
    for name in ("metrics.csv", "bands.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    for k in indices:
        stem = f"sample-{k:05d}"
        assert (a / SAMPLES_DIR / f"{stem}.csv").read_bytes() == (
            b / SAMPLES_DIR / f"{stem}.csv"
        ).read_bytes()
        ra, rb = (json.loads((f / SAMPLES_DIR / f"{stem}.json").read_text()) for f in (a, b))
        assert ra.pop("wall_time") > 0 and rb.pop("wall_time") > 0
        assert ra == rb
