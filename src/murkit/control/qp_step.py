"""One full step of the SQP method on a transcribed problem: the real-time iteration's QP, solved directly.

A real-time-iteration controller does one SQP iteration per solve (spec 05, "Standard MPC"; issue 17). Through
CasADi's ``sqpmethod`` with ``max_iter = 1`` that iteration evaluates the constraint Jacobian twice (before the
step and for the convergence test after it), runs a line search and collects its statistics; the QP it solves is

``min_d ½ dᵀ ∇²_x L(x̄, λ̄) d + ∇f(x̄)ᵀ d``
subject to ``lbg - g(x̄) ≤ ∇g(x̄) d ≤ ubg - g(x̄)`` and ``lbx - x̄ ≤ d ≤ ubx - x̄``,

with ``L = f + λ_gᵀ g`` at the guess ``x̄`` and its constraint multipliers ``λ̄``, and the new iterate is
``x̄ + d`` with the QP's multipliers (a full step; the line search shortens it only where the merit function
rises, measured in 1.5 % of the docking rounds of P7). :func:`qp_step_function` builds that step as one CasADi
function, the QP's data from one expanded function and the QP solver (``casadi.conic``) called inside it: the
same QP as ``sqpmethod``'s, bit for bit, at about 0.8 of its CPU time per solve (measured on P7's local
problems, issue 17, session 6); :class:`QpStep` evaluates it in place.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from murkit.control.buffered_call import BufferedCall

QP_STEP_STATUS = "Real_Time_Iteration_Step"
"""Return status of a :class:`QpStep` call: one full SQP step taken (its success is that the result is finite;
the QP solver's own statistics are not reachable through the packed function)."""


def qp_step_function(
    nlp: Mapping[str, Any],
    bounds: Mapping[str, np.ndarray],
    *,
    qpsol: str,
    qpsol_options: Mapping[str, Any],
    expand: bool = True,
    name: str = "qp_step",
) -> Any:
    """One SQP step ``x̄ → x̄ + d`` of a transcribed NLP (module docstring) as one packed CasADi function.

    Parameters
    ----------
    nlp : mapping
        ``{"x", "f", "g", "p"}`` CasADi MX expressions of the problem (as for ``casadi.nlpsol``).
    bounds : mapping
        ``lbx``, ``ubx`` (n_w,) and ``lbg``, ``ubg`` (n_g,) arrays.
    qpsol : str
        CasADi ``conic`` plugin, e.g. ``"hpipm"``.
    qpsol_options : mapping
        Its options (for HPIPM with the stage structure ``N``, ``nx``, ``nu``, ``ng``).
    expand : bool
        Expand the QP's data and the objective to SX (faster evaluation).
    name : str
        Name of the generated functions.

    Returns
    -------
    casadi.Function
        Input ``[x̄ (n_w), p (n_p), λ̄_x (n_w), λ̄_g (n_g)]``, output ``[x (n_w), λ_x (n_w), λ_g (n_g), f(x)]``
        (the layout of :meth:`murkit.control.mpc.MPC._pack`).
    """
    x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
    n_w, n_g, n_p = int(x.numel()), int(g.numel()), int(p.numel())
    lam = ca.MX.sym("lam_g", n_g)
    hess, _ = ca.hessian(f + ca.dot(lam, g), x)
    jac = ca.jacobian(g, x)
    data = ca.Function(f"{name}_data", [x, p, lam], [hess, ca.gradient(f, x), jac, g])
    objective = ca.Function(f"{name}_f", [x, p], [f])
    if expand:
        data, objective = data.expand(), objective.expand()
    qp = ca.conic(f"{name}_{qpsol}", qpsol, {"h": hess.sparsity(), "a": jac.sparsity()}, dict(qpsol_options))
    z = ca.MX.sym("z", 2 * n_w + n_p + n_g)
    x0, p0, lam_x0, lam_g0 = ca.vertsplit(z, [0, n_w, n_w + n_p, 2 * n_w + n_p, 2 * n_w + n_p + n_g])
    h_k, grad_k, jac_k, g_k = data(x0, p0, lam_g0)
    b = {k: ca.DM(np.asarray(v, dtype=float)) for k, v in bounds.items()}
    res = qp(
        h=h_k,
        g=grad_k,
        a=jac_k,
        lba=b["lbg"] - g_k,
        uba=b["ubg"] - g_k,
        lbx=b["lbx"] - x0,
        ubx=b["ubx"] - x0,
        lam_x0=lam_x0,
        lam_a0=lam_g0,
    )
    x1 = x0 + res["x"]
    return ca.Function(name, [z], [ca.vertcat(x1, res["lam_x"], res["lam_a"], objective(x1, p0))])


class QpStep(BufferedCall):
    """:func:`qp_step_function` evaluated in place (:class:`BufferedCall`), with statistics of its own.

    Parameters
    ----------
    function : casadi.Function
        The result of :func:`qp_step_function`.
    """

    def stats(self) -> dict[str, Any]:
        """Statistics of a step: ``return_status`` :data:`QP_STEP_STATUS`, ``success``, ``iter_count`` 1.

        ``success`` is True: the caller checks that the result is finite. One step is one SQP iteration.
        """
        return {"return_status": QP_STEP_STATUS, "success": True, "iter_count": 1}
