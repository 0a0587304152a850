"""The functions of a module kind in the compiled step: its stage derivative and its per-step commands.

A *kind* is a set of modules with identical parameters (or parameter patterns, :mod:`.parameters`) and
thrusters; :func:`kind_function` is its stage derivative (SX, mapped over its modules by the step of
:mod:`murkit.sim.codegen.graph`). The thruster chain is split where the state enters it (decision 026): the
PWM-only part, :func:`murkit.propulsion.geometry.thruster_commands` (the ESC map with its ``pow``, the
propeller's inflow-free factors, the whole thrust of the inflow-free maps), is :func:`command_function`,
evaluated once per step on the held PWMs and supply voltages by :func:`step_commands`; the kind function takes
its result and evaluates only the inflow-dependent rest at each integrator stage. The PWM is one row per step
(:meth:`murkit.sim.codegen.runner.StepRunner.advance`), so nothing changes inside a step.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.dynamics.fossen import damping_force, nu_dot_unconstrained, pose_rate
from murkit.kinematics.rotations import R_from_quat
from murkit.propulsion.geometry import (
    commands_size,
    thruster_commands,
    thruster_thrusts,
    thrusts_from_commands,
    wrench_from_thrusts,
)
from murkit.propulsion.supply import voltage_dependent
from murkit.sim.codegen.parameters import Lift, lift_terms
from murkit.sim.system import MorphologySystem


def kind_function(
    system: MorphologySystem, i: int, energy: bool = False, mode: str = "symbolic", per_step: bool = True
) -> Any:
    """``(x (13), w (6)[, c (n_c)], p) -> (xdot_free (13) = [pose_dot; nu_dot_u], thrusts[, power])``.

    ``c`` is the module's thruster commands of :func:`murkit.propulsion.geometry.thruster_commands` (the
    PWM-only part of the thrust, evaluated once per step by :func:`command_function`); ``p`` the module's
    lifted terms (:func:`murkit.sim.codegen.parameters.lift_terms`; empty when ``mode`` is ``"baked"``).
    With ``per_step`` False the function takes ``u (n_thr)[, v (1)]`` instead of ``c`` (the PWMs and, for
    a voltage-dependent map, the supply voltage, V) and evaluates the whole thruster chain itself, at every
    stage: the form of the generated code before decision 026, kept as the reference of the tests.

    With ``energy`` the third output holds the powers of :mod:`murkit.sim.energy` (W): thrusters
    ``tau_thr . nu``, external ``w . nu`` and damping ``nu_r . D(nu_r) nu_r``.

    Parameters
    ----------
    system : MorphologySystem
    i : int
        The module whose kind it is (its terms, thrusters and water model).
    energy : bool
        Add the power output.
    mode : ``"symbolic"`` or ``"baked"``
        How the module's terms enter (:class:`murkit.sim.codegen.parameters.Lift`).
    per_step : bool
        Take the per-step thruster commands (True) or the PWMs (the stage-wise form).

    Returns
    -------
    casadi.Function
    """
    mod = system.morphology.modules[i]
    lift = Lift(mode)
    terms = lift_terms(system.terms[i], lift)
    x = ca.SX.sym("x", 13)
    w = ca.SX.sym("w", 6)
    q, nu = x[3:7], x[7:13]
    tau = w
    ins = [x, w]
    thrusts: Any = ca.SX(0, 1)
    R = R_from_quat(CASADI, q)
    v_c_b = R.T @ ca.DM(system.env.current_n)
    p_thr: Any = ca.SX(0.0)
    if mod.thrusters and per_step:
        c = ca.SX.sym("c", commands_size(mod.thrusters))
        ins.append(c)
        thrusts = thrusts_from_commands(CASADI, c, nu, v_c_b, mod.thrusters)
    elif mod.thrusters:
        u = ca.SX.sym("u", len(mod.thrusters))
        ins.append(u)
        volt = ca.SX.sym("v", 1) if voltage_dependent(mod.thrusters) else None
        if volt is not None:
            ins.append(volt)
        thrusts = thruster_thrusts(CASADI, u, nu, v_c_b, mod.thrusters, system.env.rho, volt)
    if mod.thrusters:
        tau_thr = wrench_from_thrusts(CASADI, thrusts, mod.thrusters)
        tau = tau + tau_thr
        p_thr = ca.dot(tau_thr, nu)
    a_u = nu_dot_unconstrained(CASADI, q, nu, tau, terms, x[0:3])
    pose_dot = pose_rate(CASADI, q, nu, system.gamma)
    outs = [ca.vertcat(pose_dot, a_u), thrusts]
    if energy:
        nu_r = nu - ca.vertcat(v_c_b, ca.DM.zeros(3))
        p_damp = ca.dot(nu_r, damping_force(CASADI, terms.D_L, terms.D_Q, nu_r))
        outs.append(ca.vertcat(p_thr, ca.dot(w, nu), p_damp))
    return ca.Function(f"kind{i}", [*ins, lift.vector()], outs, {"cse": True})


def command_function(system: MorphologySystem, i: int) -> Any:
    """``(u (n_thr)[, v (1)]) -> c (n_c)``: module ``i``'s :func:`~murkit.propulsion.geometry.thruster_commands`.

    The part of the thruster chain that depends on the held PWMs ``u`` (us) and supply voltage ``v`` (V)
    alone (the ESC map with its power law, the propeller's inflow-free factors; the whole thrust for the
    inflow-free maps): evaluated once per step, outside the integrator stages (decision 026).

    Parameters
    ----------
    system : MorphologySystem
    i : int
        A module with thrusters.

    Returns
    -------
    casadi.Function
    """
    mod = system.morphology.modules[i]
    u = ca.SX.sym("u", len(mod.thrusters))
    volt = [ca.SX.sym("v", 1)] if voltage_dependent(mod.thrusters) else []
    c = thruster_commands(CASADI, u, mod.thrusters, system.env.rho, volt[0] if volt else None)
    return ca.Function(f"command{i}", [u, *volt], [c], {"cse": True})


def step_commands(
    system: MorphologySystem, kinds: dict[bytes, list[int]], U: Any, v_col: dict[int, int]
) -> tuple[Any, tuple[int, ...], dict[bytes, Any]]:
    """The thruster commands of all modules from the packed command input ``U``, once (MX).

    Parameters
    ----------
    system : MorphologySystem
    kinds : dict
        Module indices of each kind.
    U : (n_thr total + n_voltages,) MX
        The step's command row: each module's PWMs (us) in module order, then the supply voltages (V).
    v_col : dict
        For each module with a voltage-dependent map, the entry of ``U`` that holds its voltage.

    Returns
    -------
    commands : (sum n_c,) MX
        Each module's :func:`command_function` block, in module order.
    sizes : tuple of int
        The length of each module's block (0 without thrusters).
    functions : dict
        The command function of each kind with thrusters.
    """
    mods = system.morphology.modules
    n_thr = [len(m.thrusters) for m in mods]
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    blocks: dict[int, Any] = {}
    fns = {}
    for key, idx in kinds.items():
        k = n_thr[idx[0]]
        if not k:
            continue
        fn = fns[key] = command_function(system, idx[0])
        rows = np.concatenate([np.arange(u_off[i], u_off[i] + k) for i in idx]).tolist()
        args = [ca.reshape(U[rows], k, len(idx))]
        if idx[0] in v_col:
            args.append(ca.reshape(U[[v_col[i] for i in idx]], 1, len(idx)))
        res = fn.map(len(idx), "serial")(*args) if len(idx) > 1 else fn(*args)
        for j, i in enumerate(idx):
            blocks[i] = res[:, j]
    C = ca.vertcat(*[blocks[i] for i in range(len(mods)) if n_thr[i]]) if blocks else ca.MX(0, 1)
    n_c = tuple(commands_size(m.thrusters) if m.thrusters else 0 for m in mods)
    return C, n_c, fns
