"""A group of runs of one morphology kind stepped in one compiled call (issue 17, build item 3; decision 021).

The runs of a sweep's samples that share a morphology kind share one compiled library (the module parameters
are an input of the generated code). :func:`step_group` steps such a group in one call of
``murkit_advance_batch`` (:mod:`murkit.sim.codegen.driver`): each run from its own initial state, under its own
held wrenches and command rows, with its own parameter vector, through the chunks its simulation will ask for
(:func:`chunk_lengths`). The C loop of each chunk is the one ``murkit_advance`` runs, so every state is the one
a call per chunk gives, bit for bit.

Each run's results are handed to its :class:`~murkit.sim.codegen.runner.StepRunner` as a :class:`PreStepped`
plan: the runner's :meth:`~murkit.sim.codegen.runner.StepRunner.advance` then serves each chunk from the plan
instead of calling C, as long as the chunk asked for is the one planned (its length, its first step, the
residual check, the start state, the wrenches and the commands, all compared exactly); at the first chunk that
differs the plan is dropped and the runner steps as it always does. The simulation around the runner is
unchanged: it records the same rows, runs the same fault, water and runaway checks after every chunk and stops
*that* run at its fault, with its message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from murkit.sim.codegen.binding import ptr

if TYPE_CHECKING:
    from murkit.sim.codegen.runner import StepRunner

GROUP_BYTES_MAX = 64 * 2**20
"""Most bytes of states (and work increments) one :func:`step_group` call holds (the group's plans)."""


def run_bytes(n_steps: int, n_modules: int) -> int:
    """Bytes a :func:`step_group` call holds per run: the states and work increments of every step.

    Parameters
    ----------
    n_steps : int
        Steps of the run.
    n_modules : int
        Modules of the morphology (13 state and 3 work entries each per step, float64).
    """
    return n_steps * 16 * n_modules * 8


def chunk_lengths(n_steps: int, chunk_max: int) -> tuple[int, ...]:
    """The chunks a sweep sample runs without a controller or events (:func:`murkit.sweep.sample._simulate`).

    All but the last step go in one ``Simulation.step`` (chunks of ``chunk_max`` steps, the last shorter), the
    last step in ``Simulation.run_until``.

    Parameters
    ----------
    n_steps : int
        Steps of the run (>= 1).
    chunk_max : int
        Most steps of a chunk (:data:`murkit.sim.options.MAX_CHUNK`).

    Returns
    -------
    tuple of int
        The steps of each chunk, in order; they sum to ``n_steps``.
    """
    if n_steps < 1:
        raise ValueError("a run of at least one step")
    head = n_steps - 1
    lens = [chunk_max] * (head // chunk_max)
    if head % chunk_max:
        lens.append(head % chunk_max)
    return (*lens, 1)


@dataclass(kw_only=True)
class PreStepped:
    """The chunks of one run, stepped ahead by :func:`step_group` (served by the run's runner).

    Attributes
    ----------
    lens : tuple of int
        Steps asked of each chunk.
    starts : tuple of int
        The run's step count at the start of each chunk.
    x0 : (13n,) array
        State at the start of the first chunk.
    W : (6n,) array
        Body wrenches held over the run (N, N m).
    U : (n_in,) or (n_steps + 1, n_in) array
        The held command row, or the command row of every step boundary of the run (PWM us, supply V).
    check_every : int
    tol : float
        The residual check of every chunk (:meth:`~murkit.sim.codegen.runner.StepRunner.advance`).
    X : (n_steps, 13n) array
        State after each step of the run (valid up to where a chunk stopped).
    E : (n_steps, 3n) array or None
        Work increments of each step (J), with an energy stepper.
    info : (n_chunks, 6) array
        The ``info`` of each chunk (:data:`murkit.sim.stepping.INFO_FIELDS`).
    dones : (n_chunks,) int array
        Steps each chunk did (-1: the compiled step failed; 0 after the chunk where the run stopped).
    next : int
        The chunk to serve next.
    """

    lens: tuple[int, ...]
    starts: tuple[int, ...]
    x0: np.ndarray
    W: np.ndarray
    U: np.ndarray
    check_every: int
    tol: float
    X: np.ndarray
    E: np.ndarray | None
    info: np.ndarray
    dones: np.ndarray
    next: int = field(default=0)

    def matches(
        self, x0: np.ndarray, W: np.ndarray, U: np.ndarray, k: int, check_every: int, offset: int, tol: float
    ) -> bool:
        """Whether the chunk asked for is the next planned one (every argument compared exactly).

        Parameters
        ----------
        x0 : (13n,) array
            Start state asked for.
        W : (6n,) or (k, 6n) array
            Wrenches asked for (N, N m).
        U : (n_in,) or (k, n_in) array
            Commands asked for (PWM us, supply V).
        k, check_every, offset : int
            Steps, residual check period and the run's step count at the chunk's start.
        tol : float
            Projection tolerance.
        """
        c = self.next
        if c >= len(self.lens) or self.lens[c] != k or self.starts[c] != offset:
            return False
        if check_every != self.check_every or not (tol == self.tol or (tol != tol and self.tol != self.tol)):
            return False
        start = self.x0 if c == 0 else self.X[offset - 1]
        if W.ndim != 1 or U.ndim != self.U.ndim or not _same(x0, start) or not _same(W, self.W):
            return False
        if U.ndim == 1:
            return _same(U, self.U)
        return U.shape[0] >= k and _same(U[:k], self.U[offset : offset + k])


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two float arrays hold the same values bit for bit (and the same shape)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def step_group(
    runners: Sequence[StepRunner],
    x0s: Sequence[np.ndarray],
    Ws: Sequence[np.ndarray],
    Us: Sequence[np.ndarray],
    lens: tuple[int, ...],
    *,
    check_every: int,
    tol: float,
) -> bool:
    """Step a group of runs of one morphology kind in one compiled call and hand each runner its plan.

    Parameters
    ----------
    runners : sequence of StepRunner
        One per run, all with the same compiled library loaded (the same morphology kind) and ``chunk_max``
        at least the longest chunk.
    x0s : sequence of (13n,) arrays
        Each run's state at the start, ``[p_n (m), q (scalar first), v_b (m/s), w_b (rad/s)]`` per module.
    Ws : sequence of (6n,) arrays
        Each run's body wrenches held over the run, N and N m.
    Us : sequence of arrays
        Each run's commands: all (n_in,) held rows, or all (n_steps + 1, n_in) rows of every step boundary
        (PWM us, then supply voltages V).
    lens : tuple of int
        The chunks of the runs (:func:`chunk_lengths`); the runs start at step 0.
    check_every : int
        Residual check period in steps (0: none).
    tol : float
        Projection tolerance (m, ~rad).

    Returns
    -------
    bool
        Whether the group was stepped (False, nothing done, when the runners do not share a loaded library,
        their chunks are too long, the commands differ in shape or the group is over :data:`GROUP_BYTES_MAX`).
    """
    if not runners:
        return False
    first = runners[0]
    lib = first.library
    st = first.stepper
    n_steps, nx, ne = int(sum(lens)), 13 * st.n_modules, 3 * st.n_modules
    shapes = {np.shape(u) for u in Us}
    n_in = st.n_voltages + sum(st.n_thrusters)
    if (
        lib is None
        or any(r.library is not lib or r.stepper.kind != st.kind or not st.kind for r in runners)
        or max(lens) > min(r.chunk_max for r in runners)
        or len(shapes) != 1
        or next(iter(shapes)) not in ((n_in,), (n_steps + 1, n_in))
        or len(runners) * run_bytes(n_steps, st.n_modules) > GROUP_BYTES_MAX
    ):
        return False
    n, n_chunks = len(runners), len(lens)
    held = len(next(iter(shapes))) == 1
    X0 = np.ascontiguousarray(np.stack(x0s), dtype=float)
    W = np.ascontiguousarray(np.stack(Ws), dtype=float)
    U = np.ascontiguousarray(np.stack(Us), dtype=float) if n_in else np.zeros((n, 1))
    P = np.ascontiguousarray(np.stack([r._bufs["P"] for r in runners]), dtype=float)
    X = np.empty((n, n_steps, nx))
    E = np.zeros((n, n_steps, ne)) if st.energy else np.zeros(1)
    info = np.zeros((n, n_chunks, 6))
    dones = np.zeros((n, n_chunks), dtype=np.int64)
    lens_c = np.array(lens, dtype=np.int64)
    u_sample = U[0].size if n_in else 0
    u_stride = 0 if held or not n_in else n_in
    lib.advance_batch(
        n, n_chunks, ptr(lens_c), ptr(X0), ptr(W), W.shape[1], ptr(U), u_sample, u_stride, check_every, tol,
        ptr(P), P.shape[1], ptr(X), ptr(info), ptr(E), ptr(dones),
    )  # fmt: skip
    starts = tuple(int(s) for s in np.concatenate([[0], np.cumsum(lens_c)[:-1]]))
    for i, r in enumerate(runners):
        r.preload(
            PreStepped(
                lens=lens, starts=starts, x0=X0[i], W=W[i], U=U[i] if n_in else np.asarray(Us[i], dtype=float),
                check_every=check_every, tol=tol, X=X[i], E=E[i] if st.energy else None, info=info[i],
                dones=dones[i],
            )
        )  # fmt: skip
    return True
