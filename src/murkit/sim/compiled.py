"""Compiled fast path: the RK4 step of a morphology as CasADi functions, optionally compiled to C (spec 02).

Built from the same physics functions as the NumPy reference (``ops = CASADI``): per-module Fossen kinetics,
the thruster chain with inflow, and the Udwadia–Kalaba projection of the constant body-form welds (spec 02,
"The same weld in body-frame velocities"), computed by the spanning-tree elimination of
:mod:`murkit.multibody.sparse` in O(number of modules) (the dense projection ``P`` only where a loop is
inconsistent). Quaternions are renormalised inside the step, as the reference does after each step.

Structure. Modules with identical parameters and thrusters share one *kind* function (SX, constants baked
in) evaluated with ``map`` over its modules; the stage derivative and the RK4 step are MX functions calling
them. Small morphologies are expanded to one flat SX function (fastest); large ones keep the calls so the
generated C stays small and compiles in seconds.

Execution (:class:`StepRunner`). ``advance`` integrates up to ``k`` steps per call with per-step command
rows, checks the weld residuals every ``check_every`` steps and stops early when they exceed a tolerance (so
the caller projects exactly where the reference would), and stops at a non-finite state. It runs either in
CasADi's virtual machine through zero-copy buffers, or in C: the step, outputs and residual functions are
generated with ``casadi.CodeGenerator``, a small C loop is appended, the file is compiled with the system C
compiler into a cache folder keyed by the hash of the generated source (so each morphology compiles once per
machine) and called through ``ctypes``. A test asserts that every path gives the NumPy reference's trajectory.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import pickle
import shutil
import subprocess
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.backend import NUMPY as NUMPY_OPS
from murkit.dynamics.fossen import HydroTerms, damping_force, nu_dot_unconstrained, pose_rate
from murkit.errors import SolverError
from murkit.kinematics.rotations import R_from_quat, euler_from_quat, quat_conj, quat_mult, skew
from murkit.multibody.sparse import SparseFallback, eliminate, tree_elimination
from murkit.propulsion.geometry import thruster_thrusts, wrench_from_thrusts
from murkit.sim.system import MorphologySystem

CODEGEN_MODES = ("auto", "always", "never")

#: Expand the step into one flat SX function when its estimated size is below this many instructions
#: (flat code runs fastest; beyond this gcc's compile time of the flat function grows past a few seconds).
EXPAND_LIMIT = 12_000

#: ``codegen="auto"`` compiles once the time spent stepping in CasADi's virtual machine exceeds the expected
#: compile time (the ski-rental rule: short runs never pay the compiler, long runs pay at most about twice the
#: best choice), estimated as this many seconds per instruction of the generated code, and at least
#: ``AUTO_COMPILE_MIN_S`` (gcc -O1 measured at 0.7 s for 7,000 and 7 s for 71,000 instructions on a shared 2-core machine).
COMPILE_S_PER_INSTRUCTION = 1.0e-4
AUTO_COMPILE_MIN_S = 0.5

#: C compiler flags: -O1 gives the same speed as -O2/-O3 on this straight-line code at a fraction of the
#: compile time; no fast-math (results must stay equal to the NumPy reference).
CFLAGS = ("-O1", "-fPIC", "-shared", "-fno-math-errno")

#: Libraries kept in the cache folder; beyond this the least recently modified are removed (a parameter sweep
#: compiles one library per distinct morphology).
CACHE_MAX_LIBRARIES = 256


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


def _const(a: np.ndarray) -> Any:
    """A constant block for symbolic products, without its structural zeros."""
    return ca.sparsify(ca.DM(np.asarray(a, dtype=float)))


@dataclass(frozen=True)
class CompiledStepper:
    """CasADi functions of one morphology (rebuilt when connections change).

    Attributes
    ----------
    step : casadi.Function
        ``(X (13n), wrench (6n), pwm (n_thr)) -> X_next (13n)``: one RK4 step of ``dt`` with held commands,
        quaternions renormalised when ``renormalise``.
    outputs : casadi.Function
        ``(X, wrench, pwm) -> (thrusts (n_thr), f_c (6n), euler (3n), residuals (4))`` at a state: thrusts,
        constraint wrenches, roll-pitch-yaw of each module and the weld residuals of
        :meth:`MorphologySystem.residuals`.
    residual : casadi.Function
        ``X -> [max |c1|_inf (m), max |R_A C_AB - R_B|]`` over all connections (zeros without connections), the
        measure of :meth:`MorphologySystem.quick_residual` (the projection test).
    residual_report : casadi.Function
        ``X -> (4,)``: the residuals of :meth:`MorphologySystem.residuals` (position m, angle rad, rates).
    project : casadi.Function or None
        ``X -> X'``: drift projection of poses and velocities onto the welds, None where the dense fallback
        applies (then the caller projects).
    dt : float
    n_thrusters : tuple of int
    n_modules : int
    expanded : bool
        Whether ``step`` is one flat SX function.
    build_time : float
        Seconds spent building the graphs.
    code_size : int
        Instructions of the scalar code that C generation emits (for the compile-time estimate).
    energy : bool
        Whether ``step`` has the second output ``(3n,)``: the work of the thrusters, of the external wrenches
        and the dissipated energy of each module over the step, J (:mod:`murkit.sim.energy`).
    """

    step: Any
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


def _kind_key(system: MorphologySystem, i: int) -> bytes:
    t = system.terms[i]
    parts = [np.asarray(a, dtype=float).tobytes() for a in (t.M, t.M_inv, t.D_L, t.D_Q, t.r_b, t.W, t.B)]
    return b"|".join(parts) + pickle.dumps(system.morphology.modules[i].thrusters)


def _kind_function(system: MorphologySystem, i: int, energy: bool = False) -> Any:
    """``(x (13), w (6)[, u (n_thr)]) -> (xdot_free (13) = [pose_dot; nu_dot_u], thrusts[, power (3)])``.

    With ``energy`` the third output holds the powers of :mod:`murkit.sim.energy` (W): thrusters
    ``tau_thr . nu``, external ``w . nu`` and damping ``nu_r . D(nu_r) nu_r``.
    """
    mod = system.morphology.modules[i]
    terms = _casadi_terms(system.terms[i])
    x = ca.SX.sym("x", 13)
    w = ca.SX.sym("w", 6)
    q, nu = x[3:7], x[7:13]
    tau = w
    ins = [x, w]
    thrusts: Any = ca.SX(0, 1)
    R = R_from_quat(CASADI, q)
    v_c_b = R.T @ ca.DM(system.env.current_n)
    p_thr: Any = ca.SX(0.0)
    if mod.thrusters:
        u = ca.SX.sym("u", len(mod.thrusters))
        ins.append(u)
        thrusts = thruster_thrusts(CASADI, u, nu, v_c_b, mod.thrusters, system.env.rho)
        tau_thr = wrench_from_thrusts(CASADI, thrusts, mod.thrusters)
        tau = tau + tau_thr
        p_thr = ca.dot(tau_thr, nu)
    a_u = nu_dot_unconstrained(CASADI, q, nu, tau, terms)
    pose_dot = pose_rate(CASADI, q, nu, system.gamma)
    outs = [ca.vertcat(pose_dot, a_u), thrusts]
    if energy:
        nu_r = nu - ca.vertcat(v_c_b, ca.DM.zeros(3))
        p_damp = ca.dot(nu_r, damping_force(CASADI, terms.D_L, terms.D_Q, nu_r))
        outs.append(ca.vertcat(p_thr, ca.dot(w, nu), p_damp))
    return ca.Function(f"kind{i}", ins, outs, {"cse": True})


def _projection_function(system: MorphologySystem) -> Any:
    """``a_u (6n) -> a_c (6n)``: the body-form Udwadia–Kalaba projection (tree elimination, else dense P)."""
    n = system.n
    a_u = ca.SX.sym("a_u", 6 * n)
    if not system.morphology.connections:
        a_c: Any = a_u
    elif system.tree is not None:
        blocks = [a_u[6 * i : 6 * i + 6] for i in range(n)]
        a_c = ca.vertcat(*eliminate(system.tree, blocks, mat=_const))
    else:
        a_c = _const(system.P_body) @ a_u
    return ca.Function("uk_projection", [a_u], [a_c], {"cse": True})


def _weld_errors(system: MorphologySystem, X: Any) -> list[tuple[int, int, Any, Any, Any]]:
    """Weld errors per connection: ``(a, b, c1 in {n}, R_A C_AB - R_B, e_B)``.

    ``e_B`` is the vector part of ``q_B* (x) q_A (x) q_rel`` (sign of its scalar part), half the attitude
    error's rotation vector in {b}.
    """
    out = []
    for c in system.morphology.connections:
        ia, ib = system.morphology.index(c.a), system.morphology.index(c.b)
        xa, xb = X[13 * ia : 13 * ia + 13], X[13 * ib : 13 * ib + 13]
        Ra, Rb = R_from_quat(CASADI, xa[3:7]), R_from_quat(CASADI, xb[3:7])
        c1 = xa[0:3] + Ra @ ca.DM(c.r_a) - xb[0:3] - Rb @ ca.DM(c.r_b)
        q_err = quat_mult(CASADI, quat_mult(CASADI, quat_conj(CASADI, xb[3:7]), xa[3:7]), ca.DM(c.q_rel))
        out.append((ia, ib, c1, Ra @ ca.DM(c.C_ab) - Rb, ca.sign(q_err[0]) * q_err[1:4]))
    return out


def _residual_function(system: MorphologySystem) -> Any:
    """``X -> [max |c1|_inf (m), max |R_A C_AB - R_B|]``: the measure of ``quick_residual`` (projection test)."""
    X = ca.SX.sym("X", 13 * system.n)
    pos: list[Any] = [ca.SX(0.0)]
    att: list[Any] = [ca.SX(0.0)]
    for _, _, c1, dR, _ in _weld_errors(system, X):
        pos.append(ca.mmax(ca.fabs(c1)))
        att.append(ca.mmax(ca.fabs(ca.vec(dR))))
    return ca.Function(
        "weld_residual",
        [X],
        [ca.vertcat(ca.mmax(ca.vertcat(*pos)), ca.mmax(ca.vertcat(*att)))],
        {"cse": True},
    )


def _report_residuals(system: MorphologySystem, X: Any) -> Any:
    """Residuals as :meth:`MorphologySystem.residuals`, over all connections (zeros without connections).

    ``[max |c1| (m), max angle (rad), max |c1_dot| (m/s), max angle rate (rad/s)]``.
    """
    cols: list[list[Any]] = [[ca.SX(0.0)] for _ in range(4)]
    for c, (ia, ib, c1, _, _) in zip(system.morphology.connections, _weld_errors(system, X), strict=True):
        xa, xb = X[13 * ia : 13 * ia + 13], X[13 * ib : 13 * ib + 13]
        Ra, Rb = R_from_quat(CASADI, xa[3:7]), R_from_quat(CASADI, xb[3:7])
        q_err = quat_mult(CASADI, quat_mult(CASADI, xa[3:7], ca.DM(c.q_rel)), quat_conj(CASADI, xb[3:7]))
        va, wa, vb, wb = xa[7:10], xa[10:13], xb[7:10], xb[10:13]
        rate = Ra @ (va + ca.cross(wa, ca.DM(c.r_a))) - Rb @ (vb + ca.cross(wb, ca.DM(c.r_b)))
        cols[0].append(ca.norm_2(c1))
        cols[1].append(2.0 * ca.atan2(ca.norm_2(q_err[1:4]), ca.fabs(q_err[0])))
        cols[2].append(ca.norm_2(rate))
        cols[3].append(ca.norm_2(Ra @ wa - Rb @ wb))
    return ca.vertcat(*[ca.mmax(ca.vertcat(*col)) for col in cols])


def _report_function(system: MorphologySystem) -> Any:
    """``X -> (euler (3n): roll, pitch, yaw of each module, residuals (4))`` of a recorded sample."""
    X = ca.SX.sym("X", 13 * system.n)
    eul = ca.vertcat(*[euler_from_quat(CASADI, X[13 * i + 3 : 13 * i + 7]) for i in range(system.n)])
    return ca.Function("report", [X], [eul, _report_residuals(system, X)], {"cse": True})


def _residual_report_function(system: MorphologySystem) -> Any:
    """``X -> residuals (4)`` of :meth:`MorphologySystem.residuals` (reported before a projection)."""
    X = ca.SX.sym("X", 13 * system.n)
    return ca.Function("weld_report", [X], [_report_residuals(system, X)], {"cse": True})


def _project_function(system: MorphologySystem) -> Any | None:
    """``X -> X'``: the post-step projection of poses and velocities onto the welds (spec 02, "Drift").

    One Newton step of the mass-weighted minimal correction of :meth:`MorphologySystem.project_positions`
    with the residuals expressed in the frame of each connection's module B, where the Jacobian of a body
    perturbation ``p <- p + R dv``, ``R <- R exp(S(dw))`` is constant: ``[C^T, -C^T S(r_A), -I, S(r_B)]`` and
    ``[0, C^T, 0, -I]`` (C = C_AB). The reference's NED rows are these rows premultiplied by ``R_B``, so both
    give the same minimal-norm step up to second order in the (~1e-12) residual; one step reaches round-off.
    The step is solved by the spanning-tree elimination, followed by the velocity projection. None when the
    connections need the dense fallback.
    """
    if system.tree is None or not system.morphology.connections:
        return None
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    rows = []
    for c in system.morphology.connections:
        Ct = c.C_ab.T
        top_a = np.hstack([Ct, -Ct @ skew(NUMPY_OPS, c.r_a)])
        top_b = np.hstack([-I3, skew(NUMPY_OPS, c.r_b)])
        rows.append((np.vstack([top_a, np.hstack([Z3, Ct])]), np.vstack([top_b, np.hstack([Z3, -I3])])))
    try:
        te = tree_elimination(system.forest, [t.M for t in system.terms], rows)
    except SparseFallback:
        return None
    n = system.n
    X = ca.SX.sym("X", 13 * n)
    b = []
    for _, ib, c1, _, e_half in _weld_errors(system, X):
        Rb = R_from_quat(CASADI, X[13 * ib + 3 : 13 * ib + 7])
        b.append(-ca.vertcat(Rb.T @ c1, 2.0 * e_half))
    delta = eliminate(te, [ca.SX.zeros(6)] * n, b, mat=_const)
    parts = []
    for i in range(n):
        x = X[13 * i : 13 * i + 13]
        q = x[3:7]
        p = x[0:3] + R_from_quat(CASADI, q) @ delta[i][0:3]
        q_new = quat_mult(CASADI, q, ca.vertcat(1.0, 0.5 * delta[i][3:6]))
        parts.append((p, q_new / ca.norm_2(q_new)))
    nu = eliminate(system.tree, [X[13 * i + 7 : 13 * i + 13] for i in range(n)], mat=_const)
    X_new = ca.vertcat(*[ca.vertcat(parts[i][0], parts[i][1], nu[i]) for i in range(n)])
    return ca.Function("weld_project", [X], [X_new], {"cse": True})


def build_stepper(
    system: MorphologySystem, dt: float, *, renormalise: bool = True, energy: bool = False
) -> CompiledStepper:
    """Build the RK4 step of a morphology with body-form (constant) welds.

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
    """
    start = time.perf_counter()
    mods = system.morphology.modules
    n = len(mods)
    n_thr = tuple(len(m.thrusters) for m in mods)
    u_off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
    kinds: dict[bytes, list[int]] = {}
    for i in range(n):
        kinds.setdefault(_kind_key(system, i), []).append(i)
    kind_fns = {key: _kind_function(system, idx[0], energy) for key, idx in kinds.items()}
    proj = _projection_function(system)

    X = ca.MX.sym("X", 13 * n)
    W = ca.MX.sym("wrench", 6 * n)
    U = ca.MX.sym("pwm", int(u_off[-1]))

    def stage(Xs: Any) -> tuple[Any, Any, Any, Any]:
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

    xdot0, _, _, power0 = stage(X)
    xdot_fn = ca.Function("xdot", [X, W, U], [xdot0, power0] if energy else [xdot0])

    def rates(Xs: Any) -> tuple[Any, Any]:
        out = xdot_fn(Xs, W, U)
        return (out[0], out[1]) if energy else (out, None)

    k1, p1 = rates(X)
    k2, p2 = rates(X + 0.5 * dt * k1)
    k3, p3 = rates(X + 0.5 * dt * k2)
    k4, p4 = rates(X + dt * k3)
    X_next = X + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    if renormalise:
        Xn = ca.reshape(X_next, 13, n)
        q = Xn[3:7, :]
        norm = ca.sqrt(ca.sum1(q * q))
        X_next = ca.reshape(ca.vertcat(Xn[0:3, :], q / ca.repmat(norm, 4, 1), Xn[7:13, :]), 13 * n, 1)
    step_outs = [X_next]
    if energy:
        step_outs.append((dt / 6.0) * (p1 + 2 * p2 + 2 * p3 + p4))
    step = ca.Function("rk4_step", [X, W, U], step_outs)
    _, thrusts, da, _ = stage(X)
    M_blocks = [ca.DM(t.M) for t in system.terms]
    f_c = ca.vertcat(*[M_blocks[i] @ da[6 * i : 6 * i + 6] for i in range(n)])
    eul, res = _report_function(system)(X)
    outputs = ca.Function("outputs", [X, W, U], [thrusts, f_c, eul, res])
    estimate = 4 * (
        sum(kind_fns[key].n_instructions() * len(idx) for key, idx in kinds.items()) + proj.n_instructions()
    )
    expanded = estimate <= EXPAND_LIMIT
    residual, report, project = (
        _residual_function(system),
        _residual_report_function(system),
        _project_function(system),
    )
    extra = sum(f.n_instructions() for f in (residual, report, project) if f is not None)
    if expanded:
        step = step.expand()
        outputs = outputs.expand()
        code_size = step.n_instructions() + outputs.n_instructions() + extra
    else:
        code_size = sum(f.n_instructions() for f in kind_fns.values()) + 2 * proj.n_instructions() + 2 * extra
    return CompiledStepper(
        step=step,
        outputs=outputs,
        residual=residual,
        residual_report=report,
        project=project,
        dt=dt,
        n_thrusters=n_thr,
        n_modules=n,
        expanded=expanded,
        build_time=time.perf_counter() - start,
        code_size=code_size,
        energy=energy,
    )


# --- C code generation ------------------------------------------------------------------------------------

_DRIVER = r"""
/* murkit: k RK4 steps per call with per-step command rows; after every check_every-th step the weld residual
   is evaluated and, above tol, the state is projected (or, without a projection, the loop stops there);
   the loop also stops at a non-finite state. info: [max position and angle residual before projections,
   non-finite flag, projections done, last quick residual (2)]. With the energy output, Es receives the work
   increments of each step (MK_NE per step). */
#include <stdlib.h>
#include <math.h>
#define MK_NX {nx}
#define MK_NTH {nth}
#define MK_NFC {nfc}
#define MK_NEUL {neul}
#define MK_SZ_ARG {sz_arg}
#define MK_SZ_RES {sz_res}
#define MK_SZ_IW {sz_iw}
#define MK_SZ_W {sz_w}
#define MK_HAS_PROJECT {has_project}
#define MK_HAS_ENERGY {has_energy}
#define MK_NE {ne}
CASADI_SYMBOL_EXPORT long long murkit_advance(const casadi_real* x0, const casadi_real* W, long long w_stride,
    const casadi_real* U, long long u_stride, long long k, long long check_every, long long check_offset,
    casadi_real tol, casadi_real* Xs, casadi_real* info, casadi_real* Es) {{
  const casadi_real* arg[MK_SZ_ARG + 1];
  casadi_real* res[MK_SZ_RES + 1];
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (MK_SZ_IW + 1));
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * (MK_SZ_W + 1));
  casadi_real* tmp = (casadi_real*) malloc(sizeof(casadi_real) * (MK_NX + 1));
  casadi_real r[4];
  long long j, i, done = k;
  for (i = 0; i < 6; ++i) info[i] = 0.0;
  for (j = 0; j < k; ++j) {{
    casadi_real* xj = Xs + j * MK_NX;
    arg[0] = j ? Xs + (j - 1) * MK_NX : x0;
    arg[1] = W + j * w_stride;
    arg[2] = U + j * u_stride;
    res[0] = xj;
#if MK_HAS_ENERGY
    res[1] = Es + j * MK_NE;
#endif
    if (rk4_step(arg, res, iw, w, 0)) {{ done = -1; break; }}
    for (i = 0; i < MK_NX; ++i) {{
      if (!isfinite(xj[i])) {{ info[2] = 1.0; break; }}
    }}
    if (info[2] != 0.0) {{ done = j + 1; break; }}
    if (check_every > 0 && (check_offset + j + 1) % check_every == 0) {{
      arg[0] = xj;
      res[0] = r;
      weld_residual(arg, res, iw, w, 0);
      info[4] = r[0]; info[5] = r[1];
      if (r[0] > tol || r[1] > tol) {{
        res[0] = r;
        weld_report(arg, res, iw, w, 0);
        if (r[0] > info[0]) info[0] = r[0];
        if (r[1] > info[1]) info[1] = r[1];
#if MK_HAS_PROJECT
        for (i = 0; i < MK_NX; ++i) tmp[i] = xj[i];
        arg[0] = tmp;
        res[0] = xj;
        weld_project(arg, res, iw, w, 0);
        info[3] += 1.0;
#else
        done = j + 1;
        break;
#endif
      }}
    }}
  }}
  free(iw); free(w); free(tmp);
  return done;
}}
CASADI_SYMBOL_EXPORT int murkit_outputs(const casadi_real* X, const casadi_real* W, long long w_stride,
    const casadi_real* U, long long u_stride, long long m, casadi_real* TH, casadi_real* FC, casadi_real* EUL,
    casadi_real* RES) {{
  const casadi_real* arg[MK_SZ_ARG + 1];
  casadi_real* res[MK_SZ_RES + 1];
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (MK_SZ_IW + 1));
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * (MK_SZ_W + 1));
  long long j; int flag = 0;
  for (j = 0; j < m && !flag; ++j) {{
    arg[0] = X + j * MK_NX; arg[1] = W + j * w_stride; arg[2] = U + j * u_stride;
    res[0] = MK_NTH ? TH + j * MK_NTH : 0;
    res[1] = FC + j * MK_NFC;
    res[2] = EUL + j * MK_NEUL;
    res[3] = RES + j * 4;
    flag = outputs(arg, res, iw, w, 0);
  }}
  free(iw); free(w);
  return flag;
}}
"""


def cache_dir() -> Path:
    """Folder of compiled morphologies: ``$MURKIT_CACHE_DIR``, else ``~/.cache/murkit/codegen``."""
    env = os.environ.get("MURKIT_CACHE_DIR")
    path = Path(env) if env else Path.home() / ".cache" / "murkit" / "codegen"
    try:
        path.mkdir(parents=True, exist_ok=True)
        if os.access(path, os.W_OK):
            return path
    except OSError:
        pass
    fallback = Path(tempfile.gettempdir()) / f"murkit-codegen-{os.getuid()}"
    fallback.mkdir(parents=True, exist_ok=True)
    return fallback


def find_compiler() -> str | None:
    """The C compiler (``$CC``, else gcc, cc or clang on the PATH), or None."""
    for cand in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cand and shutil.which(cand):
            return cand
    return None


def generate_source(stepper: CompiledStepper) -> str:
    """C source of the step, outputs and residual functions plus the k-step driver loop.

    Parameters
    ----------
    stepper : CompiledStepper
        Its ``step``, ``outputs``, ``residual``, ``residual_report`` and (when not None) ``project`` functions
        are generated with ``casadi.CodeGenerator``; the driver exports ``murkit_advance`` and
        ``murkit_outputs``.

    Returns
    -------
    str
        The C source (compile with :func:`compile_library`).
    """
    fns = [stepper.step, stepper.outputs, stepper.residual, stepper.residual_report]
    if stepper.project is not None:
        fns.append(stepper.project)
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            cg = ca.CodeGenerator("murkit_step.c", {"with_header": False})
            for fn in fns:
                cg.add(fn)
            cg.generate()
            src = Path(tmp, "murkit_step.c").read_text()
        finally:
            os.chdir(cwd)
    sizes = {
        "nx": 13 * stepper.n_modules,
        "nth": sum(stepper.n_thrusters),
        "nfc": 6 * stepper.n_modules,
        "neul": 3 * stepper.n_modules,
        "sz_arg": max(f.sz_arg() for f in fns),
        "sz_res": max(f.sz_res() for f in fns),
        "sz_iw": max(f.sz_iw() for f in fns),
        "sz_w": max(f.sz_w() for f in fns),
        "has_project": int(stepper.project is not None),
        "has_energy": int(stepper.energy),
        "ne": 3 * stepper.n_modules,
    }
    return src + _DRIVER.format(**sizes)


def compile_library(source: str, compiler: str) -> tuple[Path, float]:
    """Compile (or find in the cache) a shared library; returns its path and the seconds spent compiling.

    The library lives in :func:`cache_dir` under a name keyed by the hash of the source, the compiler, its
    version and :data:`CFLAGS`; older libraries beyond :data:`CACHE_MAX_LIBRARIES` are removed.

    Parameters
    ----------
    source : str
        C source (:func:`generate_source`).
    compiler : str
        C compiler command (:func:`find_compiler`), called with :data:`CFLAGS` and ``-lm``.

    Returns
    -------
    path : Path
        The shared library.
    seconds : float
        Wall time spent compiling, s (0 on a cache hit).

    Raises
    ------
    subprocess.CalledProcessError
        When the compiler fails.
    subprocess.TimeoutExpired
        When compiling takes more than 900 s.
    """
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False).stdout
    key = hashlib.sha256("\n".join([source, compiler, version, *CFLAGS]).encode()).hexdigest()[:24]
    folder = cache_dir()
    lib = folder / f"murkit_{key}.so"
    if lib.exists():
        return lib, 0.0
    start = time.perf_counter()
    fd, tmp_name = tempfile.mkstemp(suffix=".c", dir=folder)
    with os.fdopen(fd, "w") as fh:
        fh.write(source)
    tmp_lib = Path(tmp_name).with_suffix(".so")
    try:
        subprocess.run(
            [compiler, *CFLAGS, tmp_name, "-o", str(tmp_lib), "-lm"],
            check=True,
            capture_output=True,
            text=True,
            timeout=900,
        )
        os.replace(tmp_lib, lib)
    finally:
        Path(tmp_name).unlink(missing_ok=True)
        tmp_lib.unlink(missing_ok=True)
    _prune(folder, keep=lib)
    return lib, time.perf_counter() - start


def _prune(folder: Path, keep: Path) -> None:
    """Remove the oldest cached libraries beyond ``CACHE_MAX_LIBRARIES``."""
    libs = sorted(folder.glob("murkit_*.so"), key=lambda p: p.stat().st_mtime if p.exists() else 0.0)
    for old in libs[: max(0, len(libs) - CACHE_MAX_LIBRARIES)]:
        if old != keep:
            old.unlink(missing_ok=True)


_P = ctypes.c_void_p
_I = ctypes.c_longlong


class _CLibrary:
    """The compiled step of one morphology, called through ctypes."""

    def __init__(self, path: Path) -> None:
        self.lib = ctypes.CDLL(str(path))
        self.advance = self.lib.murkit_advance
        self.advance.restype = _I
        self.advance.argtypes = [_P, _P, _I, _P, _I, _I, _I, _I, ctypes.c_double, _P, _P, _P]
        self.outputs = self.lib.murkit_outputs
        self.outputs.restype = ctypes.c_int
        self.outputs.argtypes = [_P, _P, _I, _P, _I, _I, _P, _P, _P, _P]


def _ptr(a: np.ndarray) -> int:
    return int(a.ctypes.data)


@dataclass
class StepRunner:
    """Runs a :class:`CompiledStepper`: k steps per call, in CasADi's virtual machine or compiled C.

    Attributes
    ----------
    stepper : CompiledStepper
    codegen : ``"auto"``, ``"always"`` or ``"never"``
    mode : ``"vm"`` or ``"c"``
    compile_time : float
        Seconds spent generating and compiling C (0 on a cache hit).
    vm_time : float
        Seconds spent stepping in the virtual machine.
    chunk_max : int
        Most steps per :meth:`advance` call.
    projections : int
        Drift projections done inside :meth:`advance` so far.
    out : (chunk_max, 13n) array
        States after each step of the last :meth:`advance` call.
    energy_out : (chunk_max, 3n) array
        With an energy stepper: the work increments of each step of the last :meth:`advance` call (thrusters,
        external, dissipated per module, J); zeros otherwise.
    """

    stepper: CompiledStepper
    codegen: str = "auto"
    chunk_max: int = 256
    mode: str = "vm"
    compile_time: float = 0.0
    vm_time: float = 0.0
    projections: int = 0
    _lib: _CLibrary | None = field(default=None, repr=False)
    _bufs: dict[str, Any] = field(default_factory=dict, repr=False)
    _p: dict[str, int] = field(default_factory=dict, repr=False)
    _failed: bool = False
    out: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    energy_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    def __post_init__(self) -> None:
        if self.codegen not in CODEGEN_MODES:
            raise ValueError(f"codegen must be one of {CODEGEN_MODES}")
        st = self.stepper
        n, n_u = st.n_modules, sum(st.n_thrusters)
        chunk_max = self.chunk_max
        b = self._bufs
        b["x"], b["w"], b["u"], b["xn"] = (
            np.zeros(13 * n),
            np.zeros(6 * n),
            np.zeros(max(1, n_u)),
            np.zeros(13 * n),
        )
        b["r"], b["info"] = np.zeros(4), np.zeros(6)
        b["X0"], b["W"], b["U"] = (
            np.zeros(13 * n),
            np.zeros((chunk_max, 6 * n)),
            np.zeros((chunk_max, max(1, n_u))),
        )
        self.out = np.zeros((chunk_max, 13 * n))
        self.energy_out = np.zeros((chunk_max, 3 * n))
        b["e"] = np.zeros(3 * n)
        self._p = {key: _ptr(b[key]) for key in ("X0", "W", "U", "info")} | {
            "out": _ptr(self.out),
            "energy": _ptr(self.energy_out),
        }
        b["th"], b["fc"], b["eul"], b["res4"] = (
            np.zeros(max(1, n_u)),
            np.zeros(6 * n),
            np.zeros(3 * n),
            np.zeros(4),
        )
        keep = []

        def bind(fn: Any, args: list[Any], results: list[Any], name: str) -> None:
            buf, trigger = fn.buffer()
            for j, arr in enumerate(args):
                buf.set_arg(j, memoryview(arr))
            for j, arr in enumerate(results):
                buf.set_res(j, memoryview(arr))
            keep.append(buf)
            b[name] = trigger

        cmd = [b["x"], b["w"], b["u"][:n_u]]
        bind(st.step, cmd, [b["xn"], b["e"]] if st.energy else [b["xn"]], "step")
        bind(st.residual, [b["xn"]], [b["r"]], "resid")
        bind(st.outputs, cmd, [b["th"][:n_u], b["fc"], b["eul"], b["res4"]], "out")
        bind(st.residual_report, [b["xn"]], [b["res4"]], "report")
        if st.project is not None:
            bind(st.project, [b["x"]], [b["xn"]], "project")
        b["keep"] = keep
        if self.codegen == "always":
            self.compile()

    @property
    def expected_compile_time(self) -> float:
        """Estimated seconds to generate and compile C for this morphology (the ``"auto"`` threshold)."""
        return max(AUTO_COMPILE_MIN_S, COMPILE_S_PER_INSTRUCTION * self.stepper.code_size)

    def compile(self) -> bool:
        """Generate and compile C (or load it from the cache); False (and a warning) when impossible."""
        if self._lib is not None:
            return True
        if self._failed:
            return False
        compiler = find_compiler()
        if compiler is None:
            self._failed = True
            warnings.warn(
                "no C compiler found: the simulator stays in CasADi's virtual machine", stacklevel=2
            )
            return False
        start = time.perf_counter()
        try:
            path, _ = compile_library(generate_source(self.stepper), compiler)
            self._lib = _CLibrary(path)
        except (OSError, subprocess.SubprocessError) as err:
            self._failed = True
            warnings.warn(f"C compilation failed ({err}); staying in the virtual machine", stacklevel=2)
            return False
        self.compile_time = time.perf_counter() - start
        self.mode = "c"
        return True

    def advance(
        self,
        x0: np.ndarray,
        W: np.ndarray,
        U: np.ndarray,
        k: int,
        *,
        check_every: int = 0,
        check_offset: int = 0,
        tol: float = np.inf,
    ) -> tuple[int, np.ndarray]:
        """Integrate up to ``k`` (<= ``chunk_max``) steps from ``x0``, checking and projecting the welds.

        The state after each step is written to the rows of :attr:`out` (projected where a projection was done).

        Parameters
        ----------
        x0 : (13n,) state
        W : (6n,) held wrenches or (k, 6n) one row per step
        U : (n_thr,) held PWM or (k, n_thr) one row per step, us
        k : int
        check_every, check_offset : int
            Evaluate the weld residual after step ``j`` when ``(check_offset + j + 1) % check_every == 0``
            (0: never); above ``tol`` project the state (without a projection function, stop there instead).
        tol : float

        Returns
        -------
        steps : int
            Steps done (< k when stopped for a projection by the caller or at a non-finite state).
        info : (6,) array
            Worst position (m) and angle (rad) residual before a projection, non-finite flag, projections done,
            last quick residual (position, attitude).
        """
        if k > self.chunk_max:
            raise ValueError(f"at most {self.chunk_max} steps per call")
        if self._lib is None and self.codegen == "auto" and self.vm_time > self.expected_compile_time:
            self.compile()
        b = self._bufs
        info = b["info"]
        out = self.out
        if self._lib is not None:
            p = self._p
            b["X0"][:] = x0
            if W.ndim == 1:
                b["W"][0] = W
            else:
                b["W"][:k] = W[:k]
            n_u = U.shape[-1]
            if n_u:
                if U.ndim == 1:
                    b["U"][0] = U
                else:
                    b["U"][:k] = U[:k]
            ws = 0 if W.ndim == 1 else W.shape[1]
            us = 0 if U.ndim == 1 else b["U"].shape[1]
            done = self._lib.advance(
                p["X0"], p["W"], ws, p["U"], us, k, check_every, check_offset, tol, p["out"], p["info"],
                p["energy"],
            )  # fmt: skip
            if done < 0:
                raise SolverError(
                    "the compiled RK4 step reported a failure (CasADi function returned an error)"
                )
            self.projections += int(info[3])
            return int(done), info
        w_stride = 0 if W.ndim == 1 else W.shape[1]
        u_stride = 0 if U.ndim == 1 else U.shape[1]
        start = time.perf_counter()
        x, w, u, xn, r = b["x"], b["w"], b["u"], b["xn"], b["r"]
        n_u = U.shape[-1] if U.ndim else 0
        x[:] = x0
        info[:] = 0.0
        if w_stride == 0:
            w[:] = W
        if u_stride == 0 and n_u:
            u[:n_u] = U
        done = k
        st = self.stepper
        step, resid, project = b["step"], b["resid"], b.get("project")
        for j in range(k):
            if w_stride:
                w[:] = W[j]
            if u_stride:
                u[:n_u] = U[j]
            step()
            if not np.all(np.isfinite(xn)):
                out[j] = xn
                info[2] = 1.0
                done = j + 1
                break
            if st.energy:
                self.energy_out[j] = b["e"]
            if check_every > 0 and (check_offset + j + 1) % check_every == 0:
                resid()
                info[4:6] = r[0:2]
                if r[0] > tol or r[1] > tol:
                    b["report"]()
                    info[0], info[1] = max(info[0], b["res4"][0]), max(info[1], b["res4"][1])
                    if project is None:
                        out[j] = xn
                        done = j + 1
                        break
                    x[:] = xn
                    project()
                    info[3] += 1.0
            out[j] = xn
            x[:] = xn
        self.vm_time += time.perf_counter() - start
        self.projections += int(info[3])
        return done, info

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Weld residuals of one state (4,): position m, angle rad and their rates (``residual_report``).

        Parameters
        ----------
        x : (13n,) state
        """
        b = self._bufs
        b["xn"][:] = x
        b["report"]()
        return np.array(b["res4"])

    def outputs(self, X: np.ndarray, W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, ...]:
        """Recorded quantities at m sample states.

        Parameters
        ----------
        X : (m, 13n) states
        W : (m, 6n) wrenches held at each sample
        U : (m, n_thr) PWM at each sample, us

        Returns
        -------
        thrusts : (m, n_thr) N
        f_c : (m, 6n) constraint wrenches in {b}
        euler : (m, 3n) roll, pitch, yaw of each module, rad
        residuals : (m, 4) weld residuals (position m, angle rad, their rates)
        """
        m = X.shape[0]
        n = self.stepper.n_modules
        n_u = sum(self.stepper.n_thrusters)
        TH, FC = np.zeros((m, n_u)), np.zeros((m, 6 * n))
        EUL, RES = np.zeros((m, 3 * n)), np.zeros((m, 4))
        if m == 0:
            return TH, FC, EUL, RES
        b = self._bufs
        if self._lib is not None:
            Xc, Wc = np.ascontiguousarray(X), np.ascontiguousarray(W)
            Uc = np.ascontiguousarray(U) if n_u else b["u"]
            flag = self._lib.outputs(
                _ptr(Xc), _ptr(Wc), Wc.shape[1], _ptr(Uc), n_u, m, _ptr(TH) if n_u else _ptr(b["th"]), _ptr(FC),
                _ptr(EUL), _ptr(RES),
            )  # fmt: skip
            if flag:
                raise SolverError(
                    "the compiled outputs reported a failure (CasADi function returned an error)"
                )
            return TH, FC, EUL, RES
        start = time.perf_counter()
        for j in range(m):
            b["x"][:] = X[j]
            b["w"][:] = W[j]
            if n_u:
                b["u"][:n_u] = U[j]
            b["out"]()
            TH[j] = b["th"][:n_u]
            FC[j] = b["fc"]
            EUL[j] = b["eul"]
            RES[j] = b["res4"]
        self.vm_time += time.perf_counter() - start
        return TH, FC, EUL, RES
