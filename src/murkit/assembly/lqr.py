"""LQR with integral action on the linearised assembly (station keeping and waypoint tracking).

Plant: the hover linearisation ``dz_dot = A dz + B tau`` of :mod:`murkit.assembly.linearise`, with the wrench
restricted to the attainable directions, ``tau = tau_eq + U c`` (``U``: basis of the range of the assembly's
configuration matrix, ``c``: its coordinates). Integral states ``xi_dot = C_I dz`` on those of
``x, y, z, yaw, roll, pitch`` (in this order of preference) that the actuation can hold at zero error in
steady state: a channel is added while ``[[A, B U], [C_I, 0]]`` keeps full row rank (the condition for the
augmented system to stay stabilisable at s = 0; e.g. a standard BlueROV2 cannot integrate pitch, whose
steady value is tied to the surge force). The augmented plant is discretised with a zero-order hold at the
controller period (exact, through the matrix exponential) and the gain is the discrete LQR
``K = (R + B_d^T P B_d)^{-1} B_d^T P A_d`` from the discrete algebraic Riccati equation.

Weights by Bryson's rule: ``Q = diag(1 / e_max^2)`` per state (position, attitude, velocity, rate, and
``e_max T_i`` for the integrals), ``R = diag(1 / (effort u_max)^2)`` with ``u_max`` the largest attainable
magnitude along each basis direction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from murkit.assembly.allocation import AssemblyLayout, max_along
from murkit.assembly.config import Gains as Gains  # re-exported (callers, tests)
from murkit.assembly.linearise import LinearModel
from murkit.errors import ScenarioError

#: Integral channels in order of preference: x, y, z, yaw, roll, pitch (indices into the 12-state).
INTEGRAL_CANDIDATES = (0, 1, 2, 5, 3, 4)
#: Relative tolerance of the rank tests (exact structural zeros meet round-off).
RANK_TOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class LqrDesign:
    """A discrete LQR with integral action for one assembly.

    Attributes
    ----------
    K : (r, 12 + n_i) array
        Gain on ``[dz, xi]``; the wrench coordinates are ``c = -K [dz, xi]``.
    channels : tuple of int
        State indices (into the 12-state) that have an integrator, in ``xi`` order.
    basis : (6, r) array
        Wrench directions of the inputs ``c`` (N, N m per unit).
    u_max : (r,) array
        Largest attainable magnitude along each direction (the smaller of the two signs).
    A_aug, B_aug : continuous augmented plant (with integrators), input ``c``
    Ad, Bd : its zero-order-hold discretisation at ``period``
    Q, R, P : weights and the Riccati solution
    period : float
        Controller period, s.
    eigenvalues : array
        Discrete closed-loop eigenvalues ``eig(Ad - Bd K)`` (inside the unit circle when stable).
    """

    K: np.ndarray
    channels: tuple[int, ...]
    basis: np.ndarray
    u_max: np.ndarray
    A_aug: np.ndarray
    B_aug: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    period: float
    eigenvalues: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """Largest closed-loop eigenvalue modulus (< 1: stable)."""
        return float(np.max(np.abs(self.eigenvalues)))

    @property
    def n_integral(self) -> int:
        """Number of integral states."""
        return len(self.channels)


def select_integral_channels(
    A: np.ndarray, Bu: np.ndarray, candidates: Sequence[int] = INTEGRAL_CANDIDATES
) -> tuple[int, ...]:
    """Integral channels the actuation can hold at zero steady-state error (module docstring rank test)."""
    n, r = Bu.shape
    chosen: list[int] = []
    for c in candidates:
        trial = [*chosen, c]
        C = np.zeros((len(trial), n))
        for k, idx in enumerate(trial):
            C[k, idx] = 1.0
        top = np.hstack([A, Bu])
        bottom = np.hstack([C, np.zeros((len(trial), r))])
        M = np.vstack([top, bottom])
        sv = np.linalg.svd(M, compute_uv=False)
        if int(np.sum(sv > RANK_TOL * sv[0])) == n + len(trial):
            chosen.append(c)
    return tuple(chosen)


def zoh(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(e^{A T}, int_0^T e^{A s} ds B)`` by one matrix exponential."""
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    E = scipy.linalg.expm(big * period)
    return E[:n, :n], E[:n, n:]


def basis_capacity(layout: AssemblyLayout, basis: np.ndarray) -> np.ndarray:
    """Largest attainable magnitude along each basis direction, the smaller of the two signs (LP)."""
    caps = []
    for col in basis.T:
        up = max_along(layout.B, layout.lo, layout.hi, col)
        down = max_along(layout.B, layout.lo, layout.hi, -col)
        caps.append(min(up, down))
    return np.array(caps)


def design_lqr(
    model: LinearModel,
    basis: np.ndarray,
    u_max: np.ndarray,
    *,
    gains: Gains | None = None,
    period: float = 0.05,
) -> LqrDesign:
    """Discrete LQR with integral action (module docstring).

    Parameters
    ----------
    model : LinearModel
        Hover linearisation of the assembly.
    basis : (6, r) array
        Attainable wrench directions.
    u_max : (r,) array
        Attainable magnitude along each direction (:func:`basis_capacity`), N or N m.
    gains : Gains, optional
        Bryson scales (defaults when None).
    period : float
        Controller period, s.

    Raises
    ------
    ScenarioError
        When the assembly cannot be stabilised (no positive capacity, or the Riccati equation has no
        stabilising solution).
    """
    g = gains or Gains()
    if basis.shape[1] == 0 or np.any(u_max <= 0.0):
        raise ScenarioError("the assembly has an actuated direction with no thrust capacity")
    Bu = model.B @ basis
    channels = select_integral_channels(model.A, Bu)
    n, r, ni = 12, basis.shape[1], len(channels)
    A_aug = np.zeros((n + ni, n + ni))
    A_aug[:n, :n] = model.A
    for k, idx in enumerate(channels):
        A_aug[n + k, idx] = 1.0
    B_aug = np.vstack([Bu, np.zeros((ni, r))])
    Ad, Bd = zoh(A_aug, B_aug, period)
    scales = np.array([g.position] * 3 + [g.attitude] * 3 + [g.velocity] * 3 + [g.rate] * 3)
    q = 1.0 / scales**2
    qi = 1.0 / (scales[list(channels)] * g.integral_time) ** 2
    Q = np.diag(np.concatenate([q, qi]))
    R = np.diag(1.0 / (g.effort * u_max) ** 2)
    try:
        P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ScenarioError(f"the assembly cannot be stabilised by its thrusters ({err})") from None
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    eig = np.linalg.eigvals(Ad - Bd @ K)
    return LqrDesign(
        K=K,
        channels=channels,
        basis=basis,
        u_max=u_max,
        A_aug=A_aug,
        B_aug=B_aug,
        Ad=Ad,
        Bd=Bd,
        Q=Q,
        R=R,
        P=P,
        period=period,
        eigenvalues=eig,
    )
