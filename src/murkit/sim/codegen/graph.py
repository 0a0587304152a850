"""The RK4 step of a morphology as CasADi graphs (spec 02): kinds, stage derivative, welds, outputs.

Built from the same physics functions as the NumPy reference (``ops = CASADI``): per-module Fossen kinetics,
the thruster chain with inflow, and the Udwadia–Kalaba projection of the constant body-form welds (spec 02,
"The same weld in body-frame velocities"), computed by the spanning-tree elimination of
:mod:`murkit.multibody.sparse` in O(number of modules) (the dense projection ``P`` only where a loop is
inconsistent). The weld residuals and the drift projection are those of :mod:`murkit.multibody.welds`, the
step the one RK4 of :mod:`murkit.sim.integrators`. Quaternions are renormalised inside the step, as the
reference does after each step.

With the composite method (:attr:`MorphologySystem.components <murkit.sim.system.MorphologySystem.components>`)
the RK4 step integrates one rigid body per welded component (:mod:`murkit.multibody.composite`): the module
states are reconstructed at every stage, their unconstrained accelerations combined into the component's, and
the module states rebuilt after the step.

Modules with identical parameters and thrusters share one *kind* function (SX, constants baked in) evaluated
with ``map`` over its modules; the stage derivative and the RK4 step are MX functions calling them
(:mod:`murkit.sim.codegen.kinds`). The PWM-only part of the thruster chain (the ESC map with its ``pow``) is
evaluated once per step on the held commands, outside the integrator stages, and enters every stage as an
input (decision 026); ``build_stepper(..., per_step=False)`` builds the stage-wise form before it. Small
morphologies are expanded to one flat SX function (fastest); large ones keep the calls so the generated C
stays small and compiles in seconds.

CasADi's conversion callbacks can swallow an exception raised by a signal handler, so :func:`build_stepper`
runs inside :func:`murkit.interrupt.polled_interrupts` (phase ``graphs``) and raises a SIGINT/SIGTERM at a
:func:`~murkit.interrupt.checkpoint` after each step of the build (issue 15, item 8).
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.dynamics.fossen import HydroTerms
from murkit.interrupt import checkpoint, phase, polled_interrupts
from murkit.kinematics.rotations import euler_from_quat
from murkit.multibody.composite import RigidComponents
from murkit.multibody.sparse import eliminate
from murkit.multibody.weld_set import project_poses, tree_solver
from murkit.multibody.welds import quick_residual as weld_quick_residual
from murkit.multibody.welds import residuals as weld_residuals
from murkit.propulsion.supply import voltage_dependent
from murkit.sim.codegen.composite_graph import composite_groups, composite_step
from murkit.sim.codegen.kinds import kind_function, step_commands
from murkit.sim.codegen.parameters import (
    TEMPLATES,
    Lift,
    kind_key,
    lift_terms,
    lifted,
    morphology_kind,
    parameter_values,
)
from murkit.sim.integrators import RK4, ButcherTableau, renormalise_quaternions, runge_kutta
from murkit.sim.system import MorphologySystem

#: Expand the step into one flat SX function when its estimated size is below this many instructions
#: (flat code runs fastest; beyond this gcc's compile time of the flat function grows past a few seconds).
EXPAND_LIMIT = 12_000


def casadi_terms(t: HydroTerms) -> HydroTerms:
    """The hydrodynamic terms of one module as CasADi constants (for graphs of the same physics)."""
    return HydroTerms(
        M=ca.DM(t.M),
        M_inv=ca.DM(t.M_inv),
        D_L=ca.DM(t.D_L),
        D_Q=ca.DM(t.D_Q),
        r_b=ca.DM(t.r_b),
        W=float(t.W),
        B=float(t.B),
        v_c_n=ca.DM(t.v_c_n),
        water=t.water,
    )


def _const(a: np.ndarray) -> Any:
    """A constant block for symbolic products, without its structural zeros."""
    return ca.sparsify(ca.DM(np.asarray(a, dtype=float)))


@dataclass(frozen=True, eq=False)
class CompiledStepper:
    """CasADi functions of one morphology kind, with the parameter values of one morphology.

    The functions take the module parameters (and what follows from them: mass matrices, the matrices of the
    spanning-tree elimination and of the composite bodies) as their last input ``P``
    (:mod:`murkit.sim.codegen.parameters`), so one set of functions and one compiled library serve every
    morphology of the same kind; :attr:`params` holds this morphology's values.

    Attributes
    ----------
    step_p : casadi.Function
        ``(X (13n), wrench (6n), pwm (n_in), P (n_p)) -> X_next (13n)``: one RK4 step of ``dt`` with held
        commands, quaternions renormalised when ``renormalise``.
    outputs : casadi.Function
        ``(X, wrench, pwm, P) -> (thrusts (n_thr), f_c (6n), euler (3n), residuals (4))`` at a state: thrusts,
        constraint wrenches, roll-pitch-yaw of each module and the weld residuals of
        :meth:`MorphologySystem.residuals`.
    residual : casadi.Function
        ``X -> [max |c1|_inf (m), max |R_A C_AB - R_B|]`` over all connections (zeros without connections), the
        measure of :meth:`MorphologySystem.quick_residual` (the projection test).
    residual_report : casadi.Function
        ``X -> (4,)``: the residuals of :meth:`MorphologySystem.residuals` (position m, angle rad, rates).
    project : casadi.Function or None
        ``(X, P) -> X'``: drift projection of poses and velocities onto the welds, None where the dense
        fallback applies (then the caller projects).
    dt : float
    n_thrusters : tuple of int
    n_modules : int
    expanded : bool
        Whether ``step_p`` is one flat SX function.
    build_time : float
        Seconds spent building the graphs (or reading the parameters of a kind already built).
    code_size : int
        Instructions of the scalar code that C generation emits (for the compile-time estimate).
    energy : bool
        Whether ``step_p`` has the second output ``(3n,)``: the work of the thrusters, of the external wrenches
        and the dissipated energy of each module over the step, J (:mod:`murkit.sim.energy`).
    n_voltages : int
        Supply voltages (V) that follow the PWM in the command input ``pwm``, one per module with a
        voltage-dependent thrust map, in module order (:attr:`murkit.sim.inputs.HeldInputs.v_modules`).
    params : (n_p,) array
        This morphology's parameter vector ``P`` (empty for baked graphs).
    kind : str
        Hash of the morphology kind (:func:`murkit.sim.codegen.parameters.morphology_kind`); ``""`` for graphs
        with the parameters baked in.
    """

    step_p: Any
    outputs: Any
    residual: Any
    residual_report: Any
    project: Any
    dt: float
    n_thrusters: tuple[int, ...]
    n_modules: int = 0
    expanded: bool = True
    build_time: float = 0.0
    code_size: int = 0
    energy: bool = False
    n_voltages: int = 0
    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    kind: str = ""

    @property
    def step(self) -> Callable[[Any, Any, Any], Any]:
        """``(X, wrench, pwm) -> X_next[, work]``: :attr:`step_p` with this morphology's parameters."""
        fn, P = self.step_p, self.params
        return lambda X, W, U: fn(X, W, U, P)


def _baked_kind_key(system: MorphologySystem, i: int) -> bytes:
    """Kind of module ``i`` when the parameters are baked: its values, thrusters and water model."""
    t = system.terms[i]
    parts = [np.asarray(a, dtype=float).tobytes() for a in (t.M, t.M_inv, t.D_L, t.D_Q, t.r_b, t.W, t.B)]
    water = pickle.dumps(t.water) if t.water is not None else b""
    return b"|".join(parts) + pickle.dumps(system.morphology.modules[i].thrusters) + water


def _projection_function(system: MorphologySystem, mode: str) -> tuple[Any, Lift]:
    """``(a_u (6n), p) -> a_c (6n)``: the body-form Udwadia–Kalaba projection (tree elimination, else dense P).

    With composite bodies, the composite solve in module coordinates, ``a_c,i = Ad_i nu_dot_c`` with
    ``nu_dot_c = sum_i G_i a_u,i``. The constants are lifted in the order of
    :func:`murkit.sim.codegen.parameters.lift_projection`.
    """
    n = system.n
    lift = Lift(mode)
    a_u = ca.SX.sym("a_u", 6 * n)
    comps = system.components
    if comps is not None:
        a_c = _composite_projection(comps, a_u, lift)
    elif not system.morphology.connections:
        a_c = a_u
    elif system.tree is not None:
        blocks = [a_u[6 * i : 6 * i + 6] for i in range(n)]
        a_c = ca.vertcat(*eliminate(system.tree, blocks, mat=lift))
    else:
        a_c = lift(system.P_body) @ a_u
    return ca.Function("uk_projection", [a_u, lift.vector()], [a_c], {"cse": True}), lift


def _composite_projection(comps: RigidComponents, a_u: Any, lift: Lift) -> Any:
    """``a_c,i = Ad_i sum_j G_j a_u,j`` over each component (:func:`murkit.multibody.composite.component_velocities`)."""
    nu_c = []
    for c in range(comps.n_components):
        idx = comps.members(c)
        rows = [6 * i + k for i in idx for k in range(6)]
        nu_c.append(ca.horzcat(*[lift(comps.G[i]) for i in idx]) @ a_u[rows])
    return ca.vertcat(*[_const(comps.Ad[i]) @ nu_c[int(c)] for i, c in enumerate(comps.component)])


def _max(parts: list[Any]) -> Any:
    """Largest of a list of CasADi scalars (0 for an empty list)."""
    return ca.mmax(ca.vertcat(ca.SX(0.0), *parts))


def _residual_function(system: MorphologySystem) -> Any:
    """``X -> [max |c1|_inf (m), max |R_A C_AB - R_B|]``: :func:`murkit.multibody.welds.quick_residual`."""
    X = ca.SX.sym("X", 13 * system.n)
    pos, att = [], []
    for c, xa, xb in system.welds.pairs(CASADI, X):
        c1, dR = weld_quick_residual(CASADI, c, xa, xb)
        pos.append(ca.mmax(ca.fabs(c1)))
        att.append(ca.mmax(ca.fabs(ca.vec(dR))))
    return ca.Function("weld_residual", [X], [ca.vertcat(_max(pos), _max(att))], {"cse": True})


def _report_residuals(system: MorphologySystem, X: Any) -> Any:
    """The largest of each of :func:`murkit.multibody.welds.residuals` over all connections (4,)."""
    cols: list[list[Any]] = [[], [], [], []]
    for c, xa, xb in system.welds.pairs(CASADI, X):
        for col, value in zip(cols, weld_residuals(CASADI, c, xa, xb), strict=True):
            col.append(value)
    return ca.vertcat(*[_max(col) for col in cols])


def _report_function(system: MorphologySystem) -> Any:
    """``X -> (euler (3n): roll, pitch, yaw of each module, residuals (4))`` of a recorded sample."""
    X = ca.SX.sym("X", 13 * system.n)
    eul = ca.vertcat(*[euler_from_quat(CASADI, X[13 * i + 3 : 13 * i + 7]) for i in range(system.n)])
    return ca.Function("report", [X], [eul, _report_residuals(system, X)], {"cse": True})


def _residual_report_function(system: MorphologySystem) -> Any:
    """``X -> residuals (4)`` of :meth:`MorphologySystem.residuals` (reported before a projection)."""
    X = ca.SX.sym("X", 13 * system.n)
    return ca.Function("weld_report", [X], [_report_residuals(system, X)], {"cse": True})


def _mass_function(system: MorphologySystem, mode: str) -> tuple[Any, Lift]:
    """``(da (6n), p) -> f_c = M_i da_i (6n)``: the constraint wrenches from the acceleration change."""
    lift = Lift(mode)
    da = ca.SX.sym("da", 6 * system.n)
    f_c = ca.vertcat(*[lift(t.M) @ da[6 * i : 6 * i + 6] for i, t in enumerate(system.terms)])
    return ca.Function("constraint_wrenches", [da, lift.vector()], [f_c], {"cse": True}), lift


def _project_function(system: MorphologySystem, mode: str) -> tuple[Any | None, Lift]:
    """``(X, p) -> X'``: one step of :func:`murkit.multibody.welds.project_poses`, then the velocity projection.

    The same step as :meth:`MorphologySystem.project_positions` (spec 02, "Drift"), by the spanning-tree
    elimination; None when the connections need the dense fallback (the caller projects then) and for the
    composite rigid bodies (never projected). Constants lifted as in
    :func:`murkit.sim.codegen.parameters.lift_drift`.
    """
    lift = Lift(mode)
    tree = system.projection_tree
    if tree is None or system.tree is None or system.components is not None:
        return None, lift  # (composite rigid bodies are rebuilt on the welds every step: nothing to project)
    n = system.n
    X = ca.SX.sym("X", 13 * n)
    blocks = [X[13 * i : 13 * i + 13] for i in range(n)]
    poses = project_poses(CASADI, system.welds, blocks, tree_solver(tree, n, mat=lift))
    nu = eliminate(system.tree, [b[7:13] for b in blocks], mat=lift)
    X_new = ca.vertcat(*[ca.vertcat(p, q, v) for (p, q), v in zip(poses, nu, strict=True)])
    return ca.Function("weld_project", [X, lift.vector()], [X_new], {"cse": True}), lift


def _stage(
    Xs: Any,
    inputs: tuple[Any, Any, list[Any]],
    kinds: dict[bytes, list[int]],
    kind_fns: dict[bytes, Any],
    proj: Callable[[Any], Any],
    n_thr: tuple[int, ...],
    energy: bool,
    v_col: dict[int, int],
) -> tuple[Any, Any, Any, Any]:
    """Stage derivative of the morphology: ``(xdot (13n), thrusts, a_c - a_u (6n), powers (3n or 0))``.

    Each kind function is mapped over its modules (their parameter blocks side by side); the unconstrained
    accelerations are projected onto the welds by ``proj`` (the body-form Udwadia–Kalaba projection).
    ``inputs`` holds the wrenches (6n), the packed commands (``n_thr[i]`` entries per module: its thruster
    commands, or its PWMs, with the voltages at ``v_col``) and each module's parameter block.
    """
    W, U, Pk = inputs
    n = len(n_thr)
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    Xm = ca.reshape(Xs, 13, n)
    Wm = ca.reshape(W, 6, n)
    outs, pows, ths, order = [], [], {}, []
    for key, idx in kinds.items():
        fn = kind_fns[key]
        sel = idx if len(idx) < n else slice(None)
        args = [Xm[:, sel], Wm[:, sel]]
        k = n_thr[idx[0]]
        if k:
            rows = np.concatenate([np.arange(u_off[i], u_off[i] + k) for i in idx]).tolist()
            args.append(ca.reshape(U[rows], k, len(idx)))
            if idx[0] in v_col:
                args.append(ca.reshape(U[[v_col[i] for i in idx]], 1, len(idx)))
        args.append(ca.horzcat(*[Pk[i] for i in idx]))
        res = fn.map(len(idx), "serial")(*args) if len(idx) > 1 else fn(*args)
        y, th = res[0], res[1]
        outs.append(y)
        if energy:
            pows.append(res[2])
        order.extend(idx)
        for j, i in enumerate(idx):
            if k:
                ths[i] = th[:, j]
    Y = ca.horzcat(*outs)
    perm = [order.index(i) for i in range(n)]
    if order != list(range(n)):
        Y = Y[:, perm]
    power: Any = ca.MX(0, 1)
    if energy:
        P = ca.horzcat(*pows)
        if order != list(range(n)):
            P = P[:, perm]
        power = ca.reshape(P, 3 * n, 1)
    a_u = ca.reshape(Y[7:13, :], 6 * n, 1)
    a_c = proj(a_u)
    xdot = ca.reshape(ca.vertcat(Y[0:7, :], ca.reshape(a_c, 6, n)), 13 * n, 1)
    thrusts = ca.vertcat(*[ths[i] for i in range(n) if n_thr[i]]) if u_off[-1] else ca.MX(0, 1)
    return xdot, thrusts, a_c - a_u, power


def _module_step(
    stage: Any,
    ins: tuple[Any, Any, Any, Any, Any],
    n: int,
    method: tuple[float, ButcherTableau],
    renormalise: bool,
    energy: bool,
) -> list[Any]:
    """One Runge–Kutta step of the module states ``X`` (13n), projected stage accelerations: ``[X_next[, work]]``.

    ``ins`` is ``(X, W, C, P, C_value)``: the stage derivative is a function of the command symbol ``C``,
    called with ``C_value`` (the commands evaluated once for the step) at every stage; ``method`` the step
    (s) and the tableau.
    """
    X, W, C, P, C_value = ins
    dt, tableau = method
    xdot0, _, _, power0 = stage(X)
    xdot_fn = ca.Function("xdot", [X, W, C, P], [ca.vertcat(xdot0, power0) if energy else xdot0])
    # one Runge-Kutta step (murkit.sim.integrators) on [X; work]: the powers integrated with the same weights
    Z = ca.vertcat(X, ca.MX.zeros(3 * n)) if energy else X
    Z_next = runge_kutta(lambda _t, z: xdot_fn(z[: 13 * n], W, C_value, P), 0.0, Z, dt, tableau)
    X_next = Z_next[: 13 * n]
    if renormalise:
        X_next = renormalise_quaternions(CASADI, X_next, n)
    return [X_next, Z_next[13 * n :]] if energy else [X_next]


def _groups_of(system: MorphologySystem) -> list[tuple[int, list[int]]]:
    """The composite step's (component, modules) groups of a system (empty without composite bodies)."""
    comps = system.components
    if comps is None:
        return []
    kinds: dict[bytes, list[int]] = {}
    for i in range(system.n):
        kinds.setdefault(kind_key(system, i), []).append(i)
    return [(c, mods) for c, _, mods in composite_groups(comps, kinds)]


def build_stepper(
    system: MorphologySystem,
    dt: float,
    *,
    renormalise: bool = True,
    energy: bool = False,
    baked: bool | None = None,
    tableau: ButcherTableau = RK4,
    per_step: bool = True,
) -> CompiledStepper:
    """The RK4 step of a morphology with body-form (constant) welds, its parameters baked in or an input.

    With the parameters as an input the graphs of a morphology kind are built once per process and kept
    (:data:`murkit.sim.codegen.parameters.TEMPLATES`); a morphology of a kind already built costs only the
    reading of its parameter vector, and its C source (hence its library) is the kind's.

    Parameters
    ----------
    system : MorphologySystem
    dt : float
        Step, s.
    renormalise : bool
        Renormalise the quaternions at the end of the step (as :class:`~murkit.sim.Simulation` does).
    energy : bool
        Also integrate the powers of :mod:`murkit.sim.energy` over the step with the RK4 weights (a second
        output of ``step``: the work of the thrusters, of the external wrenches and the dissipated energy of
        each module during the step, (3n,) J).
    baked : bool or None
        Bake the parameters into the graphs as constants (one library per parameter set; such graphs are not
        kept) or make them an input; None (the default): an input inside
        :func:`murkit.sim.codegen.parameters.parameters_as_inputs` (sweeps), else baked (the module docstring
        of :mod:`murkit.sim.codegen.parameters` says why).
    tableau : ButcherTableau
        The explicit Runge–Kutta method of the step (:mod:`murkit.sim.integrators`; the simulator's compiled
        engine uses the default, RK4).
    per_step : bool
        Evaluate the PWM-only part of the thruster chain once per step, outside the stages (the default,
        decision 026); False builds the stage-wise form of the code before it (the tests' reference).
    """
    start = time.perf_counter()
    if baked is None:
        baked = not lifted()
    flags = (renormalise, energy, per_step, tableau)
    if baked:
        with polled_interrupts(), phase("graphs"):
            stepper = _build(system, dt, flags, "baked", np.zeros(0))
        return replace(stepper, build_time=time.perf_counter() - start)
    values, patterns = parameter_values(system, _groups_of)
    kind = morphology_kind(system, dt, flags, patterns)
    template = TEMPLATES.get(kind)
    if template is None:
        with polled_interrupts(), phase("graphs"):
            template = replace(_build(system, dt, flags, "symbolic", values), kind=kind)
        TEMPLATES.put(kind, template)
    return replace(template, params=values, build_time=time.perf_counter() - start)


def _layout(
    P: Any, lengths: list[int], sections: list[int], n_g: int
) -> tuple[list[Any], list[Any], list[Any]]:
    """Slices of ``P``: each module's kind block, the sections (masses, projection, drift), the ``G_i`` blocks."""
    off, blocks, parts = 0, [], []
    for L in lengths:
        blocks.append(P[off : off + L])
        off += L
    for L in sections:
        parts.append(P[off : off + L])
        off += L
    G = [ca.reshape(P[off + 36 * j : off + 36 * j + 36], 6, 6) for j in range(n_g)]
    return blocks, parts, G


def _check_layout(values: np.ndarray, lifts: list[Lift], offsets: list[int]) -> None:
    """The builder's lifted values equal :func:`parameter_values` at their offsets (the two stay in step)."""
    for lift, off in zip(lifts, offsets, strict=True):
        v = lift.concatenated()
        if not np.array_equal(values[off : off + v.size], v):
            raise RuntimeError("internal: the parameter layout of the graphs and of parameter_values differ")


def _module_kinds(system: MorphologySystem, mode: str) -> dict[bytes, list[int]]:
    """The module indices of each morphology kind (one kind function each), in module order."""
    key_of = _baked_kind_key if mode == "baked" else kind_key
    kinds: dict[bytes, list[int]] = {}
    for i in range(len(system.morphology.modules)):
        kinds.setdefault(key_of(system, i), []).append(i)
    return kinds


def _check_values(
    system: MorphologySystem,
    kinds: dict[bytes, list[int]],
    values: np.ndarray,
    lengths: list[int],
    lifts: list[Lift],
) -> None:
    """Check the parameter vector against the layout the graphs were built for (:func:`_check_layout`)."""
    n = len(lengths)
    offs = np.cumsum([0, *lengths, *(lift.size for lift in lifts)]).tolist()
    reps = [Lift("numeric") for _ in kinds]
    for lift, idx in zip(reps, kinds.values(), strict=True):
        lift_terms(system.terms[idx[0]], lift)
    _check_layout(
        values, [*reps, *lifts], [offs[idx[0]] for idx in kinds.values()] + offs[n : n + len(lifts)]
    )


def _build(
    system: MorphologySystem,
    dt: float,
    flags: tuple[bool, bool, bool, ButcherTableau],
    mode: str,
    values: np.ndarray,
) -> CompiledStepper:
    """The graphs of :func:`build_stepper`, a signal checkpoint after each step of the build.

    ``flags``: ``(renormalise, energy, per_step, tableau)`` of :func:`build_stepper`.
    """
    renormalise, energy, per_step, tableau = flags
    mods = system.morphology.modules
    n = len(mods)
    n_thr = tuple(len(m.thrusters) for m in mods)
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    kinds = _module_kinds(system, mode)
    kind_fns = {}
    for key, idx in kinds.items():
        kind_fns[key] = kind_function(system, idx[0], energy, mode, per_step)
        checkpoint()
    comps = system.components
    proj, proj_lift = _projection_function(system, mode)
    fc, fc_lift = _mass_function(system, mode)
    project, drift_lift = _project_function(system, mode)
    checkpoint()
    groups = composite_groups(comps, kinds) if comps is not None else []
    n_g = (sum(len(m) for _, _, m in groups) + n) if comps is not None and mode != "baked" else 0
    kind_of = {i: key for key, idx in kinds.items() for i in idx}
    lengths = [kind_fns[kind_of[i]].numel_in(kind_fns[kind_of[i]].n_in() - 1) for i in range(n)]
    sections = [fc_lift.size, proj_lift.size, drift_lift.size]
    P = ca.MX.sym("params", sum(lengths) + sum(sections) + 36 * n_g)
    Pk, (P_fc, P_proj, P_drift), G = _layout(P, lengths, sections, n_g)
    if mode != "baked":
        _check_values(system, kinds, values, lengths, [fc_lift, proj_lift, drift_lift])

    v_mods = [i for i in range(n) if voltage_dependent(mods[i].thrusters)]
    v_col = {i: int(u_off[-1]) + k for k, i in enumerate(v_mods)}
    X = ca.MX.sym("X", 13 * n)
    W = ca.MX.sym("wrench", 6 * n)
    U = ca.MX.sym("pwm", int(u_off[-1]) + len(v_mods))
    cmd_fns: dict[bytes, Any] = {}
    C_value, C, n_in, v_in = U, U, n_thr, v_col  # the stage-wise form: the stages take the PWMs
    if per_step:  # the thruster commands once per step (decision 026); the stages take them as an input
        C_value, n_in, cmd_fns = step_commands(system, kinds, U, v_col)
        C, v_in = ca.MX.sym("commands", C_value.numel()), {}

    def stage(Xs: Any) -> tuple[Any, Any, Any, Any]:
        return _stage(Xs, (W, C, Pk), kinds, kind_fns, lambda a: proj(a, P_proj), n_in, energy, v_in)

    if comps is None:
        step_outs = _module_step(stage, (X, W, C, P, C_value), n, (dt, tableau), renormalise, energy)
    else:
        opts = (dt, system.gamma, renormalise, energy, tableau)
        Gs = (
            G
            if mode != "baked"
            else [ca.DM(comps.G[i]) for _, _, m in groups for i in m]
            + [ca.DM(comps.G[i]) for c in range(comps.n_components) for i in comps.members(c)]
        )
        step_outs = composite_step(
            comps, kinds, kind_fns, n_in, (X, W, C, P, C_value), opts, EXPAND_LIMIT, v_in, (Pk, Gs)
        )
    checkpoint()
    step = ca.Function("rk4_step", [X, W, U, P], step_outs)  # (the C name the driver calls, any tableau)
    checkpoint()
    _, thrusts, da, _ = stage(X)
    eul, res = _report_function(system)(X)
    at_commands = ca.Function("stage_outputs", [X, W, C, P], [thrusts, fc(da, P_fc), eul, res])
    outputs = ca.Function("outputs", [X, W, U, P], at_commands.call([X, W, C_value, P]))
    checkpoint()
    step, outputs, (residual, report, project), expanded, code_size = _expand_functions(
        system, (step, outputs), (kinds, kind_fns, cmd_fns, tableau.stages), proj, (project, X, P, P_drift)
    )
    return CompiledStepper(
        step_p=step,
        outputs=outputs,
        residual=residual,
        residual_report=report,
        project=project,
        dt=dt,
        n_thrusters=n_thr,
        n_modules=n,
        expanded=expanded,
        code_size=code_size,
        energy=energy,
        n_voltages=len(v_mods),
    )


def _expand_functions(
    system: MorphologySystem,
    step_outputs: tuple[Any, Any],
    functions: tuple[dict[bytes, list[int]], dict[bytes, Any], dict[bytes, Any], int],
    proj: Any,
    drift: tuple[Any, Any, Any, Any],
) -> tuple[Any, Any, tuple[Any, Any, Any], bool, int]:
    """The step and output functions, expanded to scalar form where they are small enough.

    ``functions`` holds the module indices of each kind, the kind functions, the per-step command functions
    and the number of stages. Also builds the residual functions and the drift projection; returns them with
    whether the functions were expanded and the code size in CasADi instructions (the compile policy's input).
    """
    step, outputs = step_outputs
    project, X, P, P_drift = drift
    kinds, kind_fns, cmd_fns, stages = functions
    per_step = sum(cmd_fns[key].n_instructions() * len(idx) for key, idx in kinds.items() if key in cmd_fns)
    estimate = per_step + stages * (
        sum(kind_fns[key].n_instructions() * len(idx) for key, idx in kinds.items()) + proj.n_instructions()
    )
    expanded = estimate <= EXPAND_LIMIT
    residual, report = _residual_function(system), _residual_report_function(system)
    if project is not None:
        project = ca.Function("weld_project", [X, P], [project(X, P_drift)])
        project = project.expand()
    checkpoint()
    extra = sum(f.n_instructions() for f in (residual, report, project) if f is not None)
    if expanded:
        step = step.expand()
        checkpoint()
        outputs = outputs.expand()
        checkpoint()
        code_size = step.n_instructions() + outputs.n_instructions() + extra
    else:
        code_size = sum(f.n_instructions() for f in (*kind_fns.values(), *cmd_fns.values()))
        code_size += 2 * proj.n_instructions() + 2 * extra
    return step, outputs, (residual, report, project), expanded, code_size
