"""The NumPy reference engine: one RK4 (or adaptive) step at a time in NumPy (spec 02, "Simulator loop").

:class:`NumpyKernel` is the :class:`~murkit.sim.stepping.StepKernel` of the straightforward reference: the
constrained equations of :class:`~murkit.sim.system.MorphologySystem` integrated by the one RK4 of
:mod:`murkit.sim.integrators` (or the adaptive reference), quaternions renormalised after each step. It does
not project inside the loop: the loop stops where a projection is due and the simulation projects
(:meth:`MorphologySystem.project_positions`). With energy accounting the powers of
:func:`murkit.sim.energy.module_powers` are integrated as extra states of the same step. With the composite
method (:attr:`MorphologySystem.components <murkit.sim.system.MorphologySystem.components>`) the step integrates
one 13-state rigid body per welded component and reconstructs the module states after it
(:mod:`murkit.multibody.composite`); forces are still evaluated per module at its own state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from murkit.backend import NUMPY
from murkit.dynamics.fossen import pose_rate
from murkit.kinematics.rotations import euler_from_quat
from murkit.multibody.composite import (
    RigidComponents,
    component_states,
    component_velocities,
    module_states,
)
from murkit.propulsion.supply import voltage_dependent
from murkit.sim.energy import module_powers
from murkit.sim.integrators import integrate_adaptive, renormalise_quaternions, rk4_step
from murkit.sim.system import MorphologySystem, applied_wrenches

Commands = Callable[[float], dict[int, np.ndarray]]
"""``commands(t)``: the PWM per module index (us) held at time ``t`` (s)."""
Voltages = Callable[[float], dict[int, float]]
"""``voltages(t)``: the supply voltage per module index (V) held over the step starting at ``t`` (s)."""


class NumpyKernel:
    """The reference step of one chunk (see the module docstring).

    Parameters
    ----------
    system : MorphologySystem
    wrench : (n, 6) array
        External body wrenches held over the chunk, N and N m.
    commands : callable
        ``commands(t)`` -> PWM per module index, us.
    t0 : float
        Time at the start of the chunk, s.
    dt : float
        Step, s.
    integrator : ``"rk4"`` or ``"adaptive"``
    rtol, atol : float
        Tolerances of the adaptive integrator.
    renormalise, energy : bool
    voltages : callable or None
        ``voltages(t)`` -> supply voltage per module index, V (None: the maps' nominal voltages).
    """

    def __init__(
        self,
        system: MorphologySystem,
        wrench: np.ndarray,
        commands: Commands,
        *,
        t0: float,
        dt: float,
        integrator: str = "rk4",
        rtol: float = 1e-9,
        atol: float = 1e-11,
        renormalise: bool = True,
        energy: bool = False,
        voltages: Voltages | None = None,
    ) -> None:
        self.system, self.W, self.commands = system, wrench.copy(), commands
        self.voltages = voltages
        self.t0, self.dt = t0, dt
        self.integrator, self.rtol, self.atol = integrator, rtol, atol
        self.renormalise, self.energy = renormalise, energy

    def _rhs(
        self, cmds: dict[int, np.ndarray], volts: dict[int, float] | None
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        n = self.system.n
        nx = 13 * n

        def rhs(_t: float, z: np.ndarray) -> np.ndarray:
            X = z[:nx].reshape(n, 13)
            tau, _ = applied_wrenches(self.system, X, self.W, cmds, volts)
            Xdot, _ = self.system.rhs(X, tau)
            if not self.energy:
                return Xdot.reshape(-1)
            P = module_powers(self.system, X, tau - self.W, self.W)
            return np.concatenate([Xdot.reshape(-1), P.reshape(-1)])

        return rhs

    def _composite_rhs(
        self, comps: RigidComponents, cmds: dict[int, np.ndarray], volts: dict[int, float] | None
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        """``z -> z_dot`` of the component states (n_c, 13) flattened, with the module powers appended."""
        nc = comps.n_components
        gamma = self.system.gamma

        def rhs(_t: float, z: np.ndarray) -> np.ndarray:
            Z = z[: 13 * nc].reshape(nc, 13)
            X = module_states(NUMPY, comps, Z)
            tau, _ = applied_wrenches(self.system, X, self.W, cmds, volts)
            a_u = self.system.unconstrained(X, tau).reshape(-1, 6)
            Zdot = np.empty_like(Z)
            for c in range(nc):
                Zdot[c, 0:7] = pose_rate(NUMPY, Z[c, 3:7], Z[c, 7:13], gamma)
            Zdot[:, 7:13] = component_velocities(NUMPY, comps, a_u)
            if not self.energy:
                return Zdot.reshape(-1)
            P = module_powers(self.system, X, tau - self.W, self.W)
            return np.concatenate([Zdot.reshape(-1), P.reshape(-1)])

        return rhs

    def step(self, j: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The state after step ``j`` of the chunk from ``x`` (13n,) and the work increments (3n,) or None.

        Parameters
        ----------
        j : int
            Index of the step in the chunk (0 for the first): the step starts at ``t0 + j dt``, s, where
            ``commands`` is evaluated and held over the step (the wrench is held over the whole chunk).
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]`` at the start of the step.

        Returns
        -------
        x_next : (13n,) array
            The state after the step (quaternions renormalised with ``renormalise``; possibly non-finite).
        work : (3n,) array or None
            The step's work increments per module (thrusters, external, dissipated; J) with energy
            accounting, else None.
        """
        n, dt = self.system.n, self.dt
        t = self.t0 + j * dt
        comps = self.system.components
        volts = None if self.voltages is None else self.voltages(t)
        if comps is None:
            rhs, nb, y = self._rhs(self.commands(t), volts), n, np.array(x)
        else:
            rhs, nb = self._composite_rhs(comps, self.commands(t), volts), comps.n_components
            y = component_states(NUMPY, comps, x.reshape(n, 13)).reshape(-1)
        z = np.concatenate([y, np.zeros(3 * n)]) if self.energy else y
        if self.integrator == "rk4":
            z_next = rk4_step(rhs, t, z, dt)
        else:
            zs, _ = integrate_adaptive(rhs, t, z, np.array([t + dt]), rtol=self.rtol, atol=self.atol)
            z_next = zs[-1]
        y_next = np.array(z_next[: 13 * nb])
        if self.renormalise and np.all(np.isfinite(y_next)):
            y_next = renormalise_quaternions(NUMPY, y_next, nb)
        if comps is not None:
            y_next = module_states(NUMPY, comps, y_next.reshape(nb, 13)).reshape(-1)
        return y_next, (z_next[13 * nb :] if self.energy else None)

    def quick_residual(self, x: np.ndarray) -> tuple[float, float]:
        """:meth:`MorphologySystem.quick_residual` of a flat state.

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
        return self.system.quick_residual(x.reshape(self.system.n, 13))

    def report_residual(self, x: np.ndarray) -> tuple[float, float]:
        """Worst position (m) and angle (rad) residual of a flat state.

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
        r = self.system.residuals_batch(x.reshape(1, self.system.n, 13))[0]
        return float(r[0]), float(r[1])

    def project(self, x: np.ndarray) -> np.ndarray | None:
        """None: the simulation projects after the loop stops.

        Parameters
        ----------
        x : (13n,) array
            Flat morphology state: entries ``13 i : 13 i + 13`` are module i's ``[p_n (m), q (scalar first,
            body->NED), v_b (m/s), w_b (rad/s)]``, whose quick residual exceeded the tolerance.

        Returns
        -------
        None
            Always: the reference does not project inside the loop (the simulation projects with
            :meth:`MorphologySystem.project_positions`).
        """
        return None


def numpy_outputs(
    system: MorphologySystem, X: np.ndarray, W: np.ndarray, U: np.ndarray, mask: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Thrusts, constraint wrenches, Euler angles and residuals at m sample states (the reference's outputs).

    Parameters
    ----------
    system : MorphologySystem
    X : (m, 13n) states
    W : (m, 6n) wrenches held at each sample, N and N m
    U : (m, n_thr) PWM at each sample, us, optionally followed by the supply voltage (V) of each module with a
        voltage-dependent map (:attr:`murkit.sim.inputs.HeldInputs.v_modules`, in module order)
    mask : (m, n) bool
        Modules whose PWM is commanded at each sample.

    Returns
    -------
    thrusts : (m, n_thr) N
    f_c : (m, 6n) constraint wrenches in each {b}
    euler : (m, 3n) roll, pitch, yaw of each module, rad
    residuals : (m, 4) weld residuals (position m, angle rad, their rates)
    """
    n, m = system.n, X.shape[0]
    n_thr = [len(mod.thrusters) for mod in system.morphology.modules]
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    TH = np.zeros((m, int(u_off[-1])))
    FC = np.zeros((m, 6 * n))
    v_mods = [i for i, mod in enumerate(system.morphology.modules) if voltage_dependent(mod.thrusters)]
    v_cols = {i: int(u_off[-1]) + k for k, i in enumerate(v_mods)} if U.shape[1] > u_off[-1] else {}
    for j in range(m):
        cmds = {i: U[j, u_off[i] : u_off[i + 1]] for i in range(n) if mask[j, i] and n_thr[i]}
        volts = {i: float(U[j, c]) for i, c in v_cols.items()}
        Xj = X[j].reshape(n, 13)
        tau, thrusts = applied_wrenches(system, Xj, W[j].reshape(n, 6), cmds, volts)
        _, acc = system.rhs(Xj, tau)
        FC[j] = acc.f_c
        for i, th in thrusts.items():
            TH[j, u_off[i] : u_off[i + 1]] = th
    Xm = X.reshape(m, n, 13)
    eul = np.asarray(euler_from_quat(NUMPY, Xm[..., 3:7])).reshape(m, 3 * n)
    return TH, FC, eul, system.residuals_batch(Xm)
