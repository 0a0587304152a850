"""The "k steps, check, project or stop" loop, written once in Python (its C twin is the compiled driver).

Both Python engines run it: the NumPy reference (:class:`murkit.sim.numpy_engine.NumpyKernel`) and the compiled
step in CasADi's virtual machine (:class:`murkit.sim.codegen.runner.StepRunner`); compiled C runs
``murkit_advance`` of :mod:`murkit.sim.codegen.driver`, the same loop. After every ``check_every``-th step the
weld residual is measured; above the tolerance the state is projected onto the welds, or, where the kernel
cannot project, the loop stops there and the caller projects (spec 02, "Drift"). The loop also stops at the
first non-finite state.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

#: Entries of the ``info`` array filled by :func:`advance_steps` (and the C driver).
INFO_FIELDS = (
    "worst position residual before a projection (m)",
    "worst angle residual before a projection (rad)",
    "non-finite flag",
    "projections done",
    "last quick position residual (m)",
    "last quick attitude residual",
)


class StepKernel(Protocol):
    """One engine's step, residual measures and projection, as :func:`advance_steps` uses them."""

    def step(self, j: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The state after step ``j`` of the chunk from ``x`` (13n,), and the work increments (3n,) or None.

        Parameters
        ----------
        j : int
            Index of the step in the chunk (0 for the first): the step starts ``j dt`` after the chunk, and
            takes row j of the wrenches and PWM where they are given per step.
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]`` at the start of the step.

        Returns
        -------
        x_next : (13n,) array
            The state after the step.
        work : (3n,) array or None
            The step's work increments per module (thrusters, external, dissipated; J) with energy
            accounting, else None.
        """

    def quick_residual(self, x: np.ndarray) -> tuple[float, float]:
        """The projection test: largest position residual (m) and attitude residual of a state.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]``.

        Returns
        -------
        tuple of 2 floats
            Largest position residual of the welds (m, infinity norm) and largest entry of ``R_A C - R_B``
            (dimensionless, ~rad), compared with the projection tolerance.
        """

    def report_residual(self, x: np.ndarray) -> tuple[float, float]:
        """The reported worst position (m) and angle (rad) residual of a state.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]``.

        Returns
        -------
        tuple of 2 floats
            Worst position residual (m) and angle residual (rad) over the welds (entries 0 and 1 of the
            ``info`` of :func:`~murkit.sim.stepping.advance_steps`, measured before a projection).
        """

    def project(self, x: np.ndarray) -> np.ndarray | None:
        """The state projected onto the welds, or None where the caller projects.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]``, whose quick residual exceeded the tolerance.

        Returns
        -------
        (13n,) array or None
            The state with poses and velocities projected onto the welds; None where this kernel cannot
            project (:func:`advance_steps` then stops after this step for the caller to project).
        """


def advance_steps(
    kernel: StepKernel,
    x0: np.ndarray,
    k: int,
    out: np.ndarray,
    energy_out: np.ndarray | None,
    info: np.ndarray,
    *,
    check_every: int = 0,
    check_offset: int = 0,
    tol: float = np.inf,
) -> int:
    """Integrate up to ``k`` steps from ``x0``, checking and projecting the welds (module docstring).

    Parameters
    ----------
    kernel : StepKernel
    x0 : (13n,) state at the start
    k : int
        Most steps.
    out : (>= k, 13n) array
        Receives the state after each step (projected where a projection was done).
    energy_out : (>= k, 3n) array or None
        Receives the work increments of each step (thrusters, external, dissipated per module, J).
    info : (6,) array
        Filled as :data:`INFO_FIELDS`.
    check_every, check_offset : int
        Measure after step ``j`` when ``(check_offset + j + 1) % check_every == 0`` (0: never).
    tol : float
        Projection threshold on the quick residual.

    Returns
    -------
    int
        Steps done (< k when stopped at a non-finite state or for a projection by the caller).
    """
    info[:] = 0.0
    x = x0
    for j in range(k):
        xn, e = kernel.step(j, x)
        if not np.all(np.isfinite(xn)):
            out[j] = xn
            info[2] = 1.0
            return j + 1
        if e is not None and energy_out is not None:
            energy_out[j] = e
        if check_every > 0 and (check_offset + j + 1) % check_every == 0:
            info[4], info[5] = kernel.quick_residual(xn)
            if info[4] > tol or info[5] > tol:
                pos, ang = kernel.report_residual(xn)
                info[0], info[1] = max(info[0], pos), max(info[1], ang)
                projected = kernel.project(xn)
                if projected is None:
                    out[j] = xn
                    return j + 1
                xn = projected
                info[3] += 1.0
        out[j] = xn
        x = out[j]
    return k
