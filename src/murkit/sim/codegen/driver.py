"""C source of a compiled morphology: CasADi's generated functions plus the k-step driver loop (spec 02).

The driver ``murkit_advance`` is the C twin of :func:`murkit.sim.stepping.advance_steps` (the one Python loop):
k RK4 steps with per-step command rows, the weld residual check every ``check_every``-th step, the projection
above the tolerance (or a stop without one), a stop at a non-finite state. ``murkit_outputs`` evaluates the
recorded quantities of m samples. ``murkit_advance_batch`` steps a group of samples of one morphology kind
(each with its own state, commands and parameter vector) through the same chunks as one ``murkit_advance`` call
per chunk and sample would, in one call (the sweep's groups, :mod:`murkit.sim.codegen.batch`). All take the
parameter vector ``P`` of the morphology (:mod:`murkit.sim.codegen.parameters`), so the source, and the
library, depend only on the morphology kind.
The source is written into an explicit folder (no change of the process's working directory).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from murkit.sim.codegen.graph import CompiledStepper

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
static long long mk_advance(const casadi_real* x0, const casadi_real* W, long long w_stride,
    const casadi_real* U, long long u_stride, long long k, long long check_every, long long check_offset,
    casadi_real tol, casadi_real* Xs, casadi_real* info, casadi_real* Es, const casadi_real* P,
    casadi_int* iw, casadi_real* w, casadi_real* tmp) {{
  const casadi_real* arg[MK_SZ_ARG + 1];
  casadi_real* res[MK_SZ_RES + 1];
  casadi_real r[4];
  long long j, i, done = k;
  for (i = 0; i < 6; ++i) info[i] = 0.0;
  for (j = 0; j < k; ++j) {{
    casadi_real* xj = Xs + j * MK_NX;
    arg[0] = j ? Xs + (j - 1) * MK_NX : x0;
    arg[1] = W + j * w_stride;
    arg[2] = U + j * u_stride;
    arg[3] = P;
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
        arg[1] = P;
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
  return done;
}}
CASADI_SYMBOL_EXPORT long long murkit_advance(const casadi_real* x0, const casadi_real* W, long long w_stride,
    const casadi_real* U, long long u_stride, long long k, long long check_every, long long check_offset,
    casadi_real tol, casadi_real* Xs, casadi_real* info, casadi_real* Es, const casadi_real* P) {{
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (MK_SZ_IW + 1));
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * (MK_SZ_W + 1));
  casadi_real* tmp = (casadi_real*) malloc(sizeof(casadi_real) * (MK_NX + 1));
  long long done = mk_advance(x0, W, w_stride, U, u_stride, k, check_every, check_offset, tol, Xs, info, Es, P,
                              iw, w, tmp);
  free(iw); free(w); free(tmp);
  return done;
}}
/* murkit: a group of n samples of one morphology kind, each stepped through the same chunks as n calls of
   murkit_advance would step it (chunk c: lens[c] steps from the state after chunk c - 1, the residual phase
   kept across chunks). Sample s reads X0 + s MK_NX, W + s w_sample (held over its run), its command rows
   U + s u_sample (row j of the run at u_stride) and P + s p_stride, and writes its states to
   Xs + s n_steps MK_NX (n_steps = sum of lens), the work increments to Es + s n_steps MK_NE, the info of each
   chunk to info + (s n_chunks + c) 6 and the steps each chunk did to dones[s n_chunks + c]. A sample stops at
   its first chunk that does fewer steps than asked (a non-finite state, a projection left to the caller, a
   failure: -1); its later chunks get done = 0. Returns 0. */
CASADI_SYMBOL_EXPORT long long murkit_advance_batch(long long n, long long n_chunks, const long long* lens,
    const casadi_real* X0, const casadi_real* W, long long w_sample, const casadi_real* U, long long u_sample,
    long long u_stride, long long check_every, casadi_real tol, const casadi_real* P, long long p_stride,
    casadi_real* Xs, casadi_real* info, casadi_real* Es, long long* dones) {{
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (MK_SZ_IW + 1));
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * (MK_SZ_W + 1));
  casadi_real* tmp = (casadi_real*) malloc(sizeof(casadi_real) * (MK_NX + 1));
  long long s, c, n_steps = 0;
  for (c = 0; c < n_chunks; ++c) n_steps += lens[c];
  for (s = 0; s < n; ++s) {{
    casadi_real* xs = Xs + s * n_steps * MK_NX;
    casadi_real* es = Es + (MK_HAS_ENERGY ? s * n_steps * MK_NE : 0);
    const casadi_real* x0 = X0 + s * MK_NX;
    long long offset = 0, stopped = 0;
    for (c = 0; c < n_chunks; ++c) {{
      long long done = 0;
      if (!stopped) {{
        done = mk_advance(offset ? xs + (offset - 1) * MK_NX : x0, W + s * w_sample, 0,
                          U + s * u_sample + offset * u_stride, u_stride, lens[c], check_every, offset, tol,
                          xs + offset * MK_NX, info + (s * n_chunks + c) * 6, es + offset * MK_NE,
                          P + s * p_stride, iw, w, tmp);
        stopped = done != lens[c];
        offset += lens[c];
      }}
      dones[s * n_chunks + c] = done;
    }}
  }}
  free(iw); free(w); free(tmp);
  return 0;
}}
CASADI_SYMBOL_EXPORT int murkit_outputs(const casadi_real* X, const casadi_real* W, long long w_stride,
    const casadi_real* U, long long u_stride, long long m, casadi_real* TH, casadi_real* FC, casadi_real* EUL,
    casadi_real* RES, const casadi_real* P) {{
  const casadi_real* arg[MK_SZ_ARG + 1];
  casadi_real* res[MK_SZ_RES + 1];
  casadi_int* iw = (casadi_int*) malloc(sizeof(casadi_int) * (MK_SZ_IW + 1));
  casadi_real* w = (casadi_real*) malloc(sizeof(casadi_real) * (MK_SZ_W + 1));
  long long j; int flag = 0;
  for (j = 0; j < m && !flag; ++j) {{
    arg[0] = X + j * MK_NX; arg[1] = W + j * w_stride; arg[2] = U + j * u_stride; arg[3] = P;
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


def generate_source(stepper: CompiledStepper) -> str:
    """C source of the step, outputs and residual functions plus the k-step driver loop.

    Parameters
    ----------
    stepper : CompiledStepper
        Its ``step_p``, ``outputs``, ``residual``, ``residual_report`` and (when not None) ``project`` functions
        are generated with ``casadi.CodeGenerator``; the driver exports ``murkit_advance``,
        ``murkit_advance_batch`` and ``murkit_outputs``.

    Returns
    -------
    str
        The C source (compile with :func:`murkit.sim.codegen.cache.compile_library`).
    """
    fns = [stepper.step_p, stepper.outputs, stepper.residual, stepper.residual_report]
    if stepper.project is not None:
        fns.append(stepper.project)
    with tempfile.TemporaryDirectory(prefix="murkit-src-") as tmp:
        cg = ca.CodeGenerator("murkit_step.c", {"with_header": False})
        for fn in fns:
            cg.add(fn)
        cg.generate(str(Path(tmp)) + "/")
        src = Path(tmp, "murkit_step.c").read_text()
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
