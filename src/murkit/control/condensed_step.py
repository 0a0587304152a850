"""One Gauss–Newton SQP step of a transcribed problem, condensed over the inputs and solved by an active-set QP.

The real-time iteration's QP (:mod:`murkit.control.qp_step`) takes the exact Hessian of the Lagrangian, which
for the docking problem condenses to an indefinite matrix (issue 17, session 6). With the Gauss–Newton
Hessian instead, the constant ``diag(h_x)`` on every state and ``diag(h_u)`` on every input (the second
derivatives of the cost's least-squares part; the multiplier-weighted curvature of the dynamics and the
constraints dropped), the step's QP is convex, and eliminating the states through the linearised dynamics

``Δx_0 = x_init - x̄_0``, ``Δx_{k+1} = A_k Δx_k + B_k Δu_k - c_k`` (``c_k = x̄_{k+1} - F(x̄_k, ū_k)``)

gives ``Δx = S ΔU + s`` and the dense QP in the N nu inputs

``min ½ ΔUᵀ (Sᵀ H_x S + H_u) ΔU + (Sᵀ (∇_x f + H_x s) + ∇_u f)ᵀ ΔU``
subject to ``lbx - ū ≤ ΔU ≤ ubx - ū`` and ``lbg - h(x̄_k) ≤ C_k (S_k ΔU + s_k) ≤ ubg - h(x̄_k)``,

positive definite where ``h_u > 0``. DAQP (a dual active-set method for dense QPs) solves it; the new iterate is
``x̄ + Δ`` (a full step; DAQP starts from the previous step's active set), with DAQP's multipliers of the input bounds and the path constraints; the dynamics'
multipliers are carried over unchanged (a Gauss–Newton step does not use them; they warm-start a later exact
solve). Measured on P7's local problems (issue 17, session 7, decision 027).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from murkit.control.buffered_call import BufferedCall

CONDENSED_STEP_STATUS = "Gauss_Newton_Condensed_Step"
"""Return status of a successful :class:`CondensedStep` call."""

INF_BOUND = 1e30
"""Magnitude that stands for an infinite bound in the dense QP (DAQP takes finite numbers)."""


class CondensedStep:
    """One Gauss–Newton step of a multiple-shooting problem, condensed and solved by DAQP (module docstring).

    The interface of :class:`~murkit.control.buffered_call.BufferedCall` (``fill``, ``call``, ``stats``), with
    the argument ``[x̄ (n_w), p (n_p), λ̄_x (n_w), λ̄_g (n_g)]`` and the result ``[x, λ_x, λ_g, f(x)]`` of
    :func:`murkit.control.qp_step.qp_step_function`.

    Parameters
    ----------
    nlp : mapping
        ``{"x", "f", "g", "p"}`` CasADi MX expressions of the transcribed problem; ``p`` starts with the
        initial state (nx).
    bounds : mapping
        ``lbx``, ``ubx`` (n_w,) and ``lbg``, ``ubg`` (n_g,).
    x_idx, u_idx : sequences of (nx,) and (nu,) index arrays
        Each stage's states (k = 0 … N) and inputs (k = 0 … N-1) in the decision vector.
    g_dyn : sequence of (nx,) index arrays
        Rows of ``x_{k+1} - F(x_k, u_k)``, k = 0 … N-1.
    g_path : sequence of index arrays
        Rows of the constraints on ``x_k``, k = 1 … N (the same number per stage).
    hess_x, hess_u : (nx,), (nu,) arrays
        The Gauss–Newton Hessian's diagonal on every state and input (``h_u > 0``).
    name : str
        Name of the generated function.
    """

    def __init__(
        self,
        nlp: Mapping[str, Any],
        bounds: Mapping[str, np.ndarray],
        *,
        x_idx: Sequence[np.ndarray],
        u_idx: Sequence[np.ndarray],
        g_dyn: Sequence[np.ndarray],
        g_path: Sequence[np.ndarray],
        hess_x: np.ndarray,
        hess_u: np.ndarray,
        name: str = "condensed_step",
    ) -> None:
        import daqp  # imported where it is used: commands that never build a docking round do not load it

        self._solve_qp = daqp.solve
        x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        self.N, self.nx, self.nu = len(u_idx), int(np.size(x_idx[0])), int(np.size(u_idx[0]))
        N, nx, nu = self.N, self.nx, self.nu
        self._xi, self._ui = np.array(x_idx), np.array(u_idx)
        self._n_w, self._n_p, self._n_g = int(x.numel()), int(p.numel()), int(g.numel())
        rows = [np.asarray(r, dtype=int) for r in g_path]
        self.n_path = int(rows[0].size) if rows else 0
        if any(r.size != self.n_path for r in rows) or len(rows) != N:
            raise ValueError("g_path needs the same number of rows on each of the N stages k = 1 … N")
        self._rows = np.concatenate(rows) if self.n_path else np.zeros(0, dtype=int)
        jac = ca.jacobian(g, x)
        parts: list[Any] = []
        for k in range(N):
            d, xk, uk = list(map(int, g_dyn[k])), list(map(int, x_idx[k])), list(map(int, u_idx[k]))
            parts += [ca.vec(ca.densify(-jac[d, xk])), ca.vec(ca.densify(-jac[d, uk])), g[d]]
        parts.append(ca.gradient(f, x))
        for k in range(N):
            if self.n_path:
                r, xk = list(map(int, rows[k])), list(map(int, x_idx[k + 1]))
                parts += [ca.vec(ca.densify(jac[r, xk])), g[r]]
        data = ca.Function(f"{name}_data", [ca.vertcat(x, p)], [ca.vertcat(*parts)]).expand()
        self._data = BufferedCall(data)
        self._objective = BufferedCall(ca.Function(f"{name}_f", [ca.vertcat(x, p)], [f]).expand())
        self._layout = (nx * nx + nx * nu + nx, nx * self.n_path + self.n_path)
        self._hx = np.tile(np.asarray(hess_x, dtype=float), N + 1)
        self._hu = np.diag(np.tile(np.asarray(hess_u, dtype=float), N))
        lbx, ubx = np.asarray(bounds["lbx"], dtype=float), np.asarray(bounds["ubx"], dtype=float)
        self._u_lo = np.clip(lbx[self._ui].ravel(), -INF_BOUND, INF_BOUND)
        self._u_hi = np.clip(ubx[self._ui].ravel(), -INF_BOUND, INF_BOUND)
        self._g_lo = np.clip(np.asarray(bounds["lbg"], dtype=float)[self._rows], -INF_BOUND, INF_BOUND)
        self._g_hi = np.clip(np.asarray(bounds["ubg"], dtype=float)[self._rows], -INF_BOUND, INF_BOUND)
        self._z = np.zeros(2 * self._n_w + self._n_p + self._n_g)
        self._S = np.zeros((N + 1, nx, N * nu))
        self._s = np.zeros((N + 1, nx))
        self._status = CONDENSED_STEP_STATUS
        self._sense: np.ndarray | None = None

    def fill(self, *parts: np.ndarray) -> None:
        """Write the argument as the concatenation of ``parts`` (1-D, their sizes summing to the input's)."""
        i = 0
        for part in parts:
            self._z[i : i + part.size] = part
            i += part.size

    def _unpack(self, out: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per-stage ``A`` (N, nx, nx), ``B`` (N, nx, nu), ``c`` (N, nx), gradient (n_w), ``C`` and ``h``."""
        N, nx, nu, m = self.N, self.nx, self.nu, self.n_path
        dyn, path = self._layout
        d = out[: N * dyn].reshape(N, dyn)
        A = d[:, : nx * nx].reshape(N, nx, nx).transpose(0, 2, 1)  # column-major blocks
        B = d[:, nx * nx : nx * nx + nx * nu].reshape(N, nu, nx).transpose(0, 2, 1)
        c = d[:, nx * nx + nx * nu :]
        grad = out[N * dyn : N * dyn + self._n_w]
        q = out[N * dyn + self._n_w :].reshape(N, path)
        C = q[:, : nx * m].reshape(N, nx, m).transpose(0, 2, 1)  # (N, m, nx)
        return A, B, c, grad, C, q[:, nx * m :]

    def _condense(self, A: np.ndarray, B: np.ndarray, c: np.ndarray, x0_gap: np.ndarray) -> None:
        """Fill the sensitivities ``S`` (N+1, nx, N nu) and the offsets ``s`` (N+1, nx) of the states."""
        S, s, nu = self._S, self._s, self.nu
        S[0] = 0.0
        s[0] = x0_gap
        for k in range(self.N):
            S[k + 1, :, : k * nu] = A[k] @ S[k, :, : k * nu]
            S[k + 1, :, k * nu : (k + 1) * nu] = B[k]
            S[k + 1, :, (k + 1) * nu :] = 0.0
            s[k + 1] = A[k] @ s[k] - c[k]

    def call(self) -> np.ndarray:
        """Take the step from the current argument; the result ``[x, λ_x, λ_g, f(x)]`` (NaN where it failed)."""
        n_w, n_p, nx = self._n_w, self._n_p, self.nx
        w0, par = self._z[:n_w], self._z[n_w : n_w + n_p]
        lam_g0 = self._z[2 * n_w + n_p :]
        xi, ui = self._xi, self._ui
        self._data.fill(w0, par)
        A, B, c, grad, C, h = self._unpack(self._data.call())
        self._condense(A, B, c, par[:nx] - w0[xi[0]])
        S, s = self._S, self._s
        Sf, sf = S.reshape(-1, S.shape[2]), s.reshape(-1)
        active = self._hx > 0.0
        Sa = Sf[active]
        H = Sa.T @ (self._hx[active, None] * Sa) + self._hu
        q = Sf.T @ (grad[xi].reshape(-1) + self._hx * sf) + grad[ui].reshape(-1)
        u0 = w0[ui].reshape(-1)
        lo, hi = self._u_lo - u0, self._u_hi - u0
        if self.n_path:
            G = np.matmul(C, S[1:]).reshape(-1, S.shape[2])
            off = np.einsum("kmi,ki->km", C, s[1:]).reshape(-1) + h.reshape(-1)
            lo = np.concatenate([lo, self._g_lo - off])
            hi = np.concatenate([hi, self._g_hi - off])
        else:
            G = np.zeros((0, S.shape[2]))
        if self._sense is None or self._sense.size != hi.size:
            du, _, flag, info = self._solve_qp(H, q, G, hi, lo)
        else:  # the previous step's active set as the start (DAQP's sense: 1 active at the upper, 3 the lower)
            du, _, flag, info = self._solve_qp(H, q, G, hi, lo, self._sense)
        out = np.full(2 * n_w + self._n_g + 1, np.nan)
        if flag != 1:
            self._status, self._sense = f"DAQP exit flag {flag}", None
            return out
        self._status = CONDENSED_STEP_STATUS
        du = np.asarray(du, dtype=float)
        w = w0.copy()
        w[xi] += np.einsum("kia,a->ki", S, du) + s
        w[ui] += du.reshape(ui.shape)
        lam = np.asarray(info["lam"], dtype=float)
        self._sense = np.where(lam > 0.0, 1, np.where(lam < 0.0, 3, 0)).astype(np.int32)
        lam_x = np.zeros(n_w)
        lam_x[ui] = lam[: du.size].reshape(ui.shape)
        lam_g = lam_g0.copy()
        lam_g[self._rows] = lam[du.size :]
        self._objective.fill(w, par)
        out[:n_w], out[n_w : 2 * n_w], out[2 * n_w : -1] = w, lam_x, lam_g
        out[-1] = float(self._objective.call()[0])
        return out

    def stats(self) -> dict[str, Any]:
        """``return_status`` (:data:`CONDENSED_STEP_STATUS` or DAQP's exit flag), ``success``, ``iter_count`` 1."""
        return {"return_status": self._status, "success": True, "iter_count": 1}
