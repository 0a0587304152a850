"""The samples of a sweep's task stepped together: one compiled call per group of one morphology kind.

A task of a sweep (:func:`murkit.sweep.sample.run_draws`) builds one simulation per sample, as always. Before
they run, :func:`prestep` groups the samples that can be stepped ahead and steps each group in one call of the
compiled library (:func:`murkit.sim.codegen.batch.step_group`); each simulation then runs as it would alone,
its runner serving the chunks from the group's results. What a sample records, the checks after each chunk
(faults, water, runaway) and where and why it stops are therefore those of the sample alone, by construction.

A sample is stepped ahead when (decision 021, session 8):

- it has no controller, no thruster faults and no connect/disconnect events (its chunks are then fixed in
  advance: all of the same length but the last two, :func:`murkit.sim.codegen.batch.chunk_lengths`);
- its simulation steps in compiled C (the library of its kind loaded: a warm cache, or the library the sweep
  compiled), not in CasADi's virtual machine or the NumPy engine;
- its group (the same library, kind, chunks, residual check and command layout) holds the runs in at most
  :data:`~murkit.sim.codegen.batch.GROUP_BYTES_MAX` bytes of states per call (a larger group is split) and
  :data:`TASK_BYTES_MAX` for the whole task (the plans are held until their samples have run; the samples past
  that keep the per-sample path, as does a run too long for one call).

Every other sample keeps the per-sample path. A runner also leaves the group's plan, and steps itself, at the
first chunk that is not the planned one (a projection done by the caller, a state or command that differs in
any bit), so a wrong grouping costs time, never a result.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit.sim.codegen.batch import GROUP_BYTES_MAX, chunk_lengths, run_bytes, step_group
from murkit.sim.inputs import HeldInputs
from murkit.sim.options import MAX_CHUNK

if TYPE_CHECKING:
    from murkit.sim.simulation import Simulation
    from murkit.sweep.sample import SampleJob


def group_inputs(job: SampleJob, sim: Simulation) -> tuple[tuple[Any, ...], dict[str, Any]] | None:
    """The group key of a sample and the arguments of its run, or None where it keeps the per-sample path.

    Parameters
    ----------
    job : SampleJob
        The sample.
    sim : Simulation
        Its simulation, built and not stepped yet.

    Returns
    -------
    (key, run) or None
        ``key``: samples with equal keys are stepped in one call; ``run``: its ``runner``
        (:class:`~murkit.sim.codegen.runner.StepRunner`), its start state ``x0`` (13n,),
        held wrenches ``W`` (6n,), commands ``U`` (the held row, or a row per step boundary: PWM us, supply V),
        chunks ``lens``, residual check ``check_every`` and ``tol``.
    """
    runner = sim.runner
    if job.controller is not None or job.events or job.faults or runner is None or runner.mode != "c":
        return None
    o = sim.options
    n_steps = round(job.duration / o.dt) - sim.steps
    if sim.steps != 0 or n_steps < 1:
        return None
    held = HeldInputs([m.thrusters for m in job.morphology.modules])
    for name, inp in job.inputs.items():
        held.use(job.morphology.index(name), name, inp)
    U = held.command_rows(np.arange(n_steps + 1) * o.dt) if held.varying else held.held_row()
    # the residual check of Simulation._advance: composite bodies have nothing that drifts
    projecting = o.drift == "projection" and bool(sim.connections) and sim.system.components is None
    check = o.project_every if projecting else 0
    lens = chunk_lengths(n_steps, min(MAX_CHUNK, runner.chunk_max))
    key = (id(runner.library), runner.stepper.kind, lens, check, o.projection_tolerance, np.shape(U))
    run = {"runner": runner, "x0": sim.X.reshape(-1).copy(), "W": held.wrench.reshape(-1),
           "U": np.asarray(U, dtype=float), "lens": lens, "check_every": check, "tol": o.projection_tolerance}  # fmt: skip
    return key, run


TASK_BYTES_MAX = 128 * 2**20
"""Most bytes of plans (states and work increments stepped ahead) a task holds at once, all its groups
together: the samples beyond it keep the per-sample path (the grouped path gives no speed today, decision 021
session 8, so it may not cost memory either)."""


def prestep(pairs: Sequence[tuple[SampleJob, Simulation]]) -> dict[int, float]:
    """Step the samples that can go together in one compiled call per group (the module docstring).

    Parameters
    ----------
    pairs : sequence of (SampleJob, Simulation)
        The task's samples and their simulations (built, not stepped).

    Returns
    -------
    dict of int to float
        For each sample stepped ahead (its index in ``pairs``), its share of its group's call, s.
    """
    groups: dict[tuple[Any, ...], list[tuple[int, dict[str, Any]]]] = {}
    for i, (job, sim) in enumerate(pairs):
        found = group_inputs(job, sim)
        if found is not None:
            groups.setdefault(found[0], []).append((i, found[1]))
    shares: dict[int, float] = {}
    budget = TASK_BYTES_MAX  # for the whole task: every plan is held until its sample has run
    for members in groups.values():
        run = members[0][1]
        each = max(1, run_bytes(sum(run["lens"]), run["runner"].stepper.n_modules))
        members = members[: budget // each]
        budget -= len(members) * each
        size = GROUP_BYTES_MAX // each
        for lo in range(0, len(members) if size else 0, max(1, size)):
            part = [m for _, m in members[lo : lo + size]]
            start = time.perf_counter()
            stepped = step_group(
                [m["runner"] for m in part], [m["x0"] for m in part], [m["W"] for m in part],
                [m["U"] for m in part], run["lens"], check_every=run["check_every"], tol=run["tol"],
            )  # fmt: skip
            if stepped:
                seconds = (time.perf_counter() - start) / len(part)
                shares.update({i: seconds for i, _ in members[lo : lo + size]})
    return shares
