"""The welded assembly's model in 12 rigid-body coordinates, built symbolically and linearised about hover.

The composite model is not re-derived: it is the simulator's own physics evaluated on the CasADi backend
(spec 01 per-module Fossen kinetics, :func:`murkit.dynamics.fossen.nu_dot_unconstrained`, and the constant
Udwadia–Kalaba projection ``P`` of the body-form welds, :attr:`murkit.sim.system.MorphologySystem.P_body`,
spec 02), restricted to the motions the welds allow. With the assembly frame of :mod:`murkit.assembly.frame`:

* state ``z = [p_a (3, {n}), Theta_a = (phi, theta, psi) (3), nu_a = (v_a, omega_a) (6, {a})]``;
* input ``tau_a`` (6): the wrench about the combined CoM in {a}, applied as the module wrenches
  ``w = G^{+T} tau_a`` (so ``G^T w = tau_a``);
* module states ``q_i = q_a (x) q_rel,i``, ``nu_i = G_i nu_a``; ``nu_dot_u = [M_i^{-1} f_i]``,
  ``nu_dot_c = P nu_dot_u``, ``nu_dot_a = G^+ nu_dot_c``;
* kinematics ``p_dot = R(Theta) v_a``, ``Theta_dot = T_Theta(phi, theta) omega_a`` (spec 01).

Linearised about a hover equilibrium (``nu = 0``, level or as level as the actuation allows; position and yaw
are free), ``A = df/dz``, ``B = df/dtau`` by CasADi's exact Jacobians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from murkit.assembly.frame import AssemblyFrame
from murkit.backend import CASADI
from murkit.dynamics.fossen import nu_dot_unconstrained
from murkit.kinematics.rotations import R_from_euler, T_euler, quat_from_zyx, quat_mult
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.sim.codegen.graph import casadi_terms
from murkit.sim.system import MorphologySystem

STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")
"""The 12 assembly coordinates: position (m, {n}), Euler angles (rad), body twist (m/s, rad/s, {a})."""

#: Hover equilibrium: Newton iterations stop when the accelerations are below this (m/s^2, rad/s^2).
EQUILIBRIUM_TOL = 1e-11
#: Relative cost of tilting (rad) against thrust (N) in the equilibrium's minimum-norm steps: level wins.
TILT_SCALE = 1e-3


def component_system(morphology: Morphology, frame: AssemblyFrame, env: Environment) -> MorphologySystem:
    """The constrained system of one component (its modules and the connections among them)."""
    names = set(frame.names)
    sub = Morphology(
        modules=tuple(morphology.module(n) for n in frame.names),
        connections=tuple(c for c in morphology.connections if c.a in names and c.b in names),
    )
    return MorphologySystem(morphology=sub, env=env)


def composite_rhs(system: MorphologySystem, frame: AssemblyFrame) -> Any:
    """CasADi function ``f(z (12), tau_a (6)) -> z_dot (12)`` of the welded component (module docstring).

    Parameters
    ----------
    system : MorphologySystem
        The component's system (:func:`component_system`), modules in ``frame.names`` order.
    frame : AssemblyFrame
        Offsets, rotations and the twist map of the component.

    Returns
    -------
    casadi.Function
        ``assembly_rhs(z, tau) -> z_dot``.
    """
    z = ca.SX.sym("z", 12)
    tau = ca.SX.sym("tau", 6)
    phi, theta, psi = z[3], z[4], z[5]
    q_a = quat_from_zyx(CASADI, phi, theta, psi)
    nu_a = z[6:12]
    w = ca.DM(frame.G_pinv.T) @ tau
    terms = [casadi_terms(t) for t in system.terms]
    parts = []
    for i in range(frame.k):
        q_i = quat_mult(CASADI, q_a, ca.DM(frame.q_rel[i]))
        nu_i = ca.DM(frame.G[6 * i : 6 * i + 6, :]) @ nu_a
        parts.append(nu_dot_unconstrained(CASADI, q_i, nu_i, w[6 * i : 6 * i + 6], terms[i]))
    a_u = ca.vertcat(*parts)
    a_c = ca.DM(system.P_body) @ a_u if system.morphology.connections else a_u
    nu_dot_a = ca.DM(frame.G_pinv) @ a_c
    R_a = R_from_euler(CASADI, phi, theta, psi)
    z_dot = ca.vertcat(R_a @ nu_a[0:3], T_euler(CASADI, phi, theta) @ nu_a[3:6], nu_dot_a)
    return ca.Function("assembly_rhs", [z, tau], [z_dot], ["z", "tau"], ["z_dot"])


def hover_equilibrium(f: Any, basis: np.ndarray, *, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Hover state and wrench: ``nu = 0``, accelerations zero, wrench within the attainable directions.

    Unknowns roll, pitch and the coordinates ``c`` of ``tau = basis @ c``; Newton steps of minimum norm with
    tilt weighted ``1 / TILT_SCALE`` against thrust, so a fully actuated assembly hovers level and an
    under-actuated one tilts only as far as its unattainable restoring components require.

    Parameters
    ----------
    f : casadi.Function
        :func:`composite_rhs`.
    basis : (6, r) array
        Attainable wrench directions.
    yaw : float
        Heading of the equilibrium, rad.

    Returns
    -------
    z_eq : (12,) array
    tau_eq : (6,) array, N and N m
    """
    r = basis.shape[1]
    y = ca.SX.sym("y", 2 + r)
    zs = ca.vertcat(0, 0, 0, y[0], y[1], yaw, ca.SX.zeros(6))
    acc = f(zs, ca.DM(basis) @ y[2:])[6:12]
    F = ca.Function("F", [y], [acc, ca.jacobian(acc, y)])
    D = np.diag([TILT_SCALE, TILT_SCALE] + [1.0] * r)
    yv = np.zeros(2 + r)
    for _ in range(50):
        res, J = (np.asarray(v) for v in F(yv))
        res = res.reshape(-1)
        if np.max(np.abs(res)) < EQUILIBRIUM_TOL:
            break
        yv = yv + D @ np.linalg.lstsq(J @ D, -res, rcond=None)[0]
    z_eq = np.zeros(12)
    z_eq[3], z_eq[4], z_eq[5] = yv[0], yv[1], yaw
    return z_eq, basis @ yv[2:]


@dataclass(frozen=True, kw_only=True)
class LinearModel:
    """The assembly linearised about hover: ``dz_dot = A dz + B dtau`` (continuous time).

    Attributes
    ----------
    A : (12, 12) array
    B : (12, 6) array
        Input: wrench about the combined CoM in {a}, N and N m.
    z_eq : (12,) array
        Hover state (position 0, yaw as requested).
    tau_eq : (6,) array
        Hover wrench (balances weight and buoyancy), N and N m.
    M : (6, 6) array
        Composite mass matrix at the combined CoM (rigid body plus added mass), ``inv(B[6:12])``.
    f : casadi.Function
        The nonlinear composite right-hand side it came from.
    frame : AssemblyFrame
    """

    A: np.ndarray
    B: np.ndarray
    z_eq: np.ndarray
    tau_eq: np.ndarray
    M: np.ndarray
    f: Any
    frame: AssemblyFrame


def linearise_hover(
    morphology: Morphology, frame: AssemblyFrame, env: Environment, basis: np.ndarray
) -> LinearModel:
    """Build the composite model of a component and linearise it about hover (module docstring).

    Parameters
    ----------
    morphology : Morphology
        Whole morphology (the component's modules and welds are taken from it).
    frame : AssemblyFrame
        The component's frame.
    env : Environment
        Water and gravity of the model (pass still water: the controller does not know the current).
    basis : (6, r) array
        Attainable wrench directions (from :func:`murkit.assembly.allocation.actuation_report`).
    """
    system = component_system(morphology, frame, env)
    f = composite_rhs(system, frame)
    z_eq, tau_eq = hover_equilibrium(f, basis)
    zs, ts = ca.SX.sym("z", 12), ca.SX.sym("t", 6)
    out = f(zs, ts)
    jac = ca.Function("assembly_jacobians", [zs, ts], [ca.jacobian(out, zs), ca.jacobian(out, ts)])
    A, B = (np.asarray(v, dtype=float) for v in jac(z_eq, tau_eq))
    return LinearModel(A=A, B=B, z_eq=z_eq, tau_eq=tau_eq, M=np.linalg.inv(B[6:12, :]), f=f, frame=frame)
