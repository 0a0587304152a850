"""Compiled fast path: one CasADi function per morphology for a whole RK4 step (body-form welds).

Built from the same physics functions as the NumPy reference (``ops = CASADI``): per-module Fossen kinetics,
the thruster chain with inflow, and the constant Udwadia–Kalaba projection ``P`` of the body-form welds
(spec 02, "The same weld in body-frame velocities"). Commands (external wrench, PWM) are held over the step.
``k`` steps at once are available through ``mapaccum`` (integrate between controller updates in compiled
code). A test asserts this path gives the NumPy reference's trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.dynamics.fossen import HydroTerms, nu_dot_unconstrained, pose_rate
from murkit.kinematics.rotations import R_from_quat
from murkit.propulsion.geometry import thruster_thrusts, wrench_from_thrusts
from murkit.sim.system import MorphologySystem


def _casadi_terms(t: HydroTerms) -> HydroTerms:
    return HydroTerms(
        M=ca.DM(t.M),
        M_inv=ca.DM(t.M_inv),
        D_L=ca.DM(t.D_L),
        D_Q=ca.DM(t.D_Q),
        r_b=ca.DM(t.r_b),
        W=float(t.W),
        B=float(t.B),
        v_c_n=ca.DM(t.v_c_n),
    )


@dataclass(frozen=True)
class CompiledStepper:
    """CasADi functions of one morphology (rebuilt when connections change).

    Attributes
    ----------
    step : casadi.Function
        ``(X (13n), wrench (6n), pwm (n_thr)) -> X_next (13n)``: one RK4 step of ``dt``.
    outputs : casadi.Function
        ``(X, wrench, pwm) -> (thrusts (n_thr), f_c (6n))`` at a state.
    dt : float
    n_thrusters : tuple of int
    """

    step: Any
    outputs: Any
    dt: float
    n_thrusters: tuple[int, ...]

    def multi_step(self, k: int) -> Any:
        """``(X, wrench, pwm) -> X after k steps`` (CasADi ``mapaccum``, commands held)."""
        acc = self.step.mapaccum("step_acc", k, [0], [0])
        X = ca.MX.sym("X", self.step.size1_in(0))
        w = ca.MX.sym("w", self.step.size1_in(1))
        u = ca.MX.sym("u", self.step.size1_in(2))
        out = acc(X, ca.repmat(w, 1, k), ca.repmat(u, 1, k))
        return ca.Function(f"step{k}", [X, w, u], [out[:, -1]])


def build_stepper(system: MorphologySystem, dt: float) -> CompiledStepper:
    """Build the compiled RK4 step of a morphology with body-form (constant) welds."""
    mods = system.morphology.modules
    n = len(mods)
    n_thr = tuple(len(m.thrusters) for m in mods)
    X = ca.SX.sym("X", 13 * n)
    wrench = ca.SX.sym("wrench", 6 * n)
    pwm = ca.SX.sym("pwm", sum(n_thr))
    terms = [_casadi_terms(t) for t in system.terms]
    P = ca.DM(system.P_body)
    M = ca.DM(system.M)
    v_c_n = ca.DM(system.env.current_n)

    def dynamics(Xs: Any) -> tuple[Any, Any, Any]:
        nu_dot_u = []
        pose_dots = []
        thrusts = []
        j0 = 0
        for i, mod in enumerate(mods):
            x = Xs[13 * i : 13 * i + 13]
            q, nu = x[3:7], x[7:13]
            tau = wrench[6 * i : 6 * i + 6]
            if n_thr[i]:
                R = R_from_quat(CASADI, q)
                v_c_b = R.T @ v_c_n
                th = thruster_thrusts(
                    CASADI, pwm[j0 : j0 + n_thr[i]], nu, v_c_b, mod.thrusters, system.env.rho
                )
                tau = tau + wrench_from_thrusts(CASADI, th, mod.thrusters)
                thrusts.append(th)
                j0 += n_thr[i]
            nu_dot_u.append(nu_dot_unconstrained(CASADI, q, nu, tau, terms[i]))
            pose_dots.append(pose_rate(CASADI, q, nu, system.gamma))
        a_u: Any = ca.vertcat(*nu_dot_u)
        a_c: Any = P @ a_u if system.morphology.connections else a_u
        xdot = ca.vertcat(*[ca.vertcat(pose_dots[i], a_c[6 * i : 6 * i + 6]) for i in range(n)])
        f_c = M @ (a_c - a_u)
        return xdot, (ca.vertcat(*thrusts) if thrusts else ca.SX(0, 1)), f_c

    f = ca.Function("xdot", [X, wrench, pwm], [dynamics(X)[0]])
    k1 = f(X, wrench, pwm)
    k2 = f(X + 0.5 * dt * k1, wrench, pwm)
    k3 = f(X + 0.5 * dt * k2, wrench, pwm)
    k4 = f(X + dt * k3, wrench, pwm)
    X_next = X + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("rk4_step", [X, wrench, pwm], [X_next])
    _, thrusts, f_c = dynamics(X)
    outputs = ca.Function("outputs", [X, wrench, pwm], [thrusts, f_c])
    return CompiledStepper(step=step, outputs=outputs, dt=dt, n_thrusters=n_thr)


def pack_commands(
    stepper: CompiledStepper, wrench: np.ndarray, cmds: dict[int, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Flatten held commands for the compiled functions (neutral 1500 us where a module has no command)."""
    parts = []
    for i, k in enumerate(stepper.n_thrusters):
        if k:
            parts.append(cmds.get(i, np.full(k, 1500.0)))
    pwm = np.concatenate(parts) if parts else np.zeros(0)
    return wrench.reshape(-1), pwm
