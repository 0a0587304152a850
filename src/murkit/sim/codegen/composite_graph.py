"""The RK4 step of the composite rigid bodies as CasADi graphs (issue 17.2; :mod:`murkit.multibody.composite`).

Each welded component is integrated as one rigid body of 13 states. Its acceleration is
``nu_dot_c = sum_i G_i nu_dot_u,i`` over its modules, each module's unconstrained acceleration evaluated at its
own state ``x_i`` reconstructed from the component's (``p_c + R_c t_i``, ``q_c (x) q_i``, ``Ad_i nu_c``). One
*contribution* function per module kind (the kind function of :mod:`murkit.sim.codegen.graph` behind the
reconstruction, the module's constant pose, adjoint and ``G_i`` as inputs) is mapped over the modules of that
kind in the component with the sum taken by the map itself, so the generated code does not grow with the number
of modules. After the step the module states are rebuilt from the components'. The ``G_i`` (they follow from the
mass matrices) and each module's kind parameters are inputs, slices of the step's parameter vector
(:mod:`murkit.sim.codegen.parameters`); the poses and adjoints, which follow from the weld geometry, are
constants.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.dynamics.fossen import pose_rate
from murkit.multibody.composite import RigidComponents, module_state_on, module_states
from murkit.sim.integrators import ButcherTableau, renormalise_quaternions, runge_kutta


def contribution_function(kind: Any, n_thr: int, energy: bool, voltage: bool = False) -> Any:
    """``(z (13), w (6), [u (n_thr), [v (1)]], p, t (3), q (4), Ad (6x6), G (6x6)) -> (G nu_dot_u (6)[, power])``.

    Parameters
    ----------
    kind : casadi.Function
        The module kind's ``(x, w[, u[, v]], p) -> (xdot_free, thrusts[, power])`` (``p``: the module's
        lifted terms; ``u`` its thruster commands, or its PWMs in the stage-wise form).
    n_thr : int
        Length of the kind's command input ``u`` (0: none).
    energy : bool
        Whether ``kind`` has the power output (passed on).
    voltage : bool
        Whether ``kind`` takes the module's supply voltage (V) after ``u`` (a voltage-dependent thrust map).
    """
    z, w = ca.SX.sym("z", 13), ca.SX.sym("w", 6)
    t, q, Ad, G = ca.SX.sym("t", 3), ca.SX.sym("q", 4), ca.SX.sym("Ad", 6, 6), ca.SX.sym("G", 6, 6)
    u = [ca.SX.sym("u", n_thr)] if n_thr else []
    if n_thr and voltage:
        u.append(ca.SX.sym("v", 1))
    p = ca.SX.sym("p", kind.numel_in(kind.n_in() - 1))
    res = kind(module_state_on(CASADI, z, t, q, Ad), w, *u, p)
    outs = [G @ res[0][7:13]] + ([res[2]] if energy else [])
    return ca.Function("contribution", [z, w, *u, p, t, q, Ad, G], outs, {"cse": True})


def composite_groups(
    comps: RigidComponents, kinds: dict[bytes, list[int]]
) -> list[tuple[int, bytes, list[int]]]:
    """``(component, kind, modules)`` for every kind present in every component, in component order.

    Parameters
    ----------
    comps : RigidComponents
    kinds : dict
        Module indices of each kind.
    """
    out = []
    for c in range(comps.n_components):
        members = set(comps.members(c))
        for key, idx in kinds.items():
            mods = [i for i in idx if i in members]
            if mods:
                out.append((c, key, mods))
    return out


def composite_step(
    comps: RigidComponents,
    kinds: dict[bytes, list[int]],
    kind_fns: dict[bytes, Any],
    n_thr: tuple[int, ...],
    inputs: tuple[Any, Any, Any, Any, Any],
    options: tuple[float, float, bool, bool, ButcherTableau],
    expand_limit: int = 0,
    v_col: dict[int, int] | None = None,
    params: tuple[list[Any], list[Any]] = ([], []),
) -> list[Any]:
    """One Runge–Kutta step of the component states from the module states ``X`` (13n): ``[X_next[, work (3n)]]``.

    Parameters
    ----------
    comps : RigidComponents
    kinds : dict
        Module indices of each kind (key of :func:`murkit.sim.codegen.graph._kind_key`).
    kind_fns : dict
        The kind functions of :func:`murkit.sim.codegen.kinds.kind_function`.
    n_thr : tuple of int
        Entries of each module's block of the command input (state order): its thruster commands, once per
        step (decision 026), or its PWMs.
    inputs : (X (13n), wrench (6n), commands (sum n_thr), P, commands' value)
        MX symbols of the step; the stage derivative, a function of the command symbol, is called with the
        value (the commands evaluated once for the step) at every stage.
    options : (dt (s), gamma (1/s), renormalise, energy, tableau)
    expand_limit : int
        The stage derivative is expanded into one flat SX function (fastest) when its estimated size, the
        contribution functions' instructions times their modules, is at most this (0: never).
    v_col : dict, optional
        For each module with a voltage-dependent thrust map, the entry of the commands that holds its supply
        voltage (V) (only in the stage-wise form: the thruster commands include the voltage's effect).
    params : (kind blocks, G blocks)
        Each module's kind parameters (MX slices of ``P``) and the (6, 6) ``G_i`` of the groups' modules in
        :func:`composite_groups` order, then of each component's members (slices of ``P`` or constants).
    """
    X, W, U, P, U_value = inputs
    Pk, Gs = params
    dt, gamma, renormalise, energy, tableau = options
    n, nc = len(n_thr), comps.n_components
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    v_col = v_col or {}
    contrib = {
        key: contribution_function(kind_fns[key], n_thr[idx[0]], energy, idx[0] in v_col)
        for key, idx in kinds.items()
    }
    groups = composite_groups(comps, kinds)
    n_grouped = sum(len(mods) for _, _, mods in groups)
    G_groups, G_members = Gs[:n_grouped], Gs[n_grouped:]
    g_start = np.cumsum([0] + [len(mods) for _, _, mods in groups]).astype(int)

    def zdot(z: Any) -> Any:
        acc: list[Any] = [ca.MX.zeros(6)] * nc
        powers: dict[int, Any] = {}
        for g, (c, key, mods) in enumerate(groups):
            m, k = len(mods), n_thr[mods[0]]
            args = [z[13 * c : 13 * c + 13], ca.horzcat(*[W[6 * i : 6 * i + 6] for i in mods])]
            if k:
                args.append(ca.horzcat(*[U[int(u_off[i]) : int(u_off[i]) + k] for i in mods]))
            volt = bool(k) and mods[0] in v_col
            if volt:
                args.append(ca.horzcat(*[U[v_col[i]] for i in mods]))
            args.append(ca.horzcat(*[Pk[i] for i in mods]))
            consts = [comps.t[mods].T, comps.q[mods].T, np.hstack(list(comps.Ad[mods]))]
            args += [ca.DM(a) for a in consts]
            args.append(ca.horzcat(*G_groups[g_start[g] : g_start[g + 1]]))
            reduce_in = [True, False] + ([False] if k else []) + ([False] if volt else []) + [False] * 5
            fn = contrib[key].map(m, reduce_in, [True] + ([False] if energy else []), {})
            res = fn.call(args)  # a list of outputs, also for one output
            acc[c] = acc[c] + res[0]
            if energy:
                for j, i in enumerate(mods):
                    powers[i] = res[1][:, j]
        rates = [
            ca.vertcat(
                pose_rate(CASADI, z[13 * c + 3 : 13 * c + 7], z[13 * c + 7 : 13 * c + 13], gamma), acc[c]
            )
            for c in range(nc)
        ]
        return ca.vertcat(*rates, *[powers[i] for i in range(n)]) if energy else ca.vertcat(*rates)

    Zs = ca.MX.sym("Z", 13 * nc + (3 * n if energy else 0))
    zdot_fn = ca.Function("composite_zdot", [Zs, W, U, P], [zdot(Zs)])
    if sum(contrib[key].n_instructions() * len(mods) for _, key, mods in groups) <= expand_limit:
        zdot_fn = zdot_fn.expand()
    Z0 = ca.vertcat(*_component_states(comps, X, G_members))
    Z = ca.vertcat(Z0, ca.MX.zeros(3 * n)) if energy else Z0
    Z_next = runge_kutta(lambda _t, zz: zdot_fn(zz, W, U_value, P), 0.0, Z, dt, tableau)
    Zc = Z_next[: 13 * nc]
    if renormalise:
        Zc = renormalise_quaternions(CASADI, Zc, nc)
    X_next = module_states(CASADI, comps, [Zc[13 * c : 13 * c + 13] for c in range(nc)])
    return [X_next, Z_next[13 * nc :]] if energy else [X_next]


def _component_states(comps: RigidComponents, X: Any, G: list[Any]) -> list[Any]:
    """Component states from module states: each root's pose and ``nu_c = sum_i G_i nu_i``.

    :func:`murkit.multibody.composite.component_states` with the ``G_i`` given (parameters of the step).

    Parameters
    ----------
    comps : RigidComponents
    X : (13n, 1) MX module states
    G : list of (6, 6) blocks
        ``G_i`` of each component's members, component after component.
    """
    n = len(comps.component)
    nu = ca.reshape(ca.reshape(X, 13, n)[7:13, :], 6 * n, 1)
    out, j = [], 0
    for c, r in enumerate(comps.roots):
        idx = comps.members(c)
        rows = [6 * i + k for i in idx for k in range(6)]
        nu_c = ca.horzcat(*G[j : j + len(idx)]) @ nu[rows]
        j += len(idx)
        out.append(ca.vertcat(X[13 * r : 13 * r + 7], nu_c))
    return out
