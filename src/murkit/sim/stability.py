"""Will a fixed RK4 step stay stable on a module? (issue 15, item 5).

A module's equations of motion linearised at rest, ``x_dot ≈ J (x - x0)``, have modes ``λ`` from its
``M⁻¹ D`` (damping: real, negative) and its restoring stiffness (roll and pitch: oscillatory). One RK4 step
multiplies a mode by ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`` with ``z = λ dt``; where ``|R(z)| > 1`` round-off
in that mode grows geometrically and the run runs away (measured on 499f2c6: a strongly damped
``test-module`` at ``dt: 1.0`` ended at 3.2e7 m "completed"). :func:`max_stable_dt` is the largest step with
``|R(λ dt)| ≤ 1`` for every damped or oscillatory mode (on the negative real axis ``dt ≤ 2.785 / |λ|``).
Quadratic damping vanishes at rest and is not counted; modes that grow by themselves (``Re λ > 0``, physics
not numerics) are left out.
"""

from __future__ import annotations

import numpy as np

from murkit.backend import NUMPY
from murkit.dynamics.fossen import module_rhs, terms_from_params
from murkit.params.vehicle import Environment, ModuleParams

#: Finite-difference step of the Jacobian (state units: m, quaternion, m/s, rad/s).
JACOBIAN_STEP = 1e-6
#: Modes slower than this (1/s) are taken as zero (the quaternion's norm direction, free translation).
NEGLIGIBLE_RATE = 1e-6
#: Bisection steps on the stability boundary along each mode's ray (relative precision 2**-60).
BISECTION_STEPS = 60


def rk4_amplification(z: complex | np.ndarray) -> np.ndarray:
    """``|R(z)|`` of the classical RK4 step for ``z = λ dt`` (scalar or array).

    Parameters
    ----------
    z : complex or array of complex
        A mode's eigenvalue times the step, dimensionless.
    """
    z = np.asarray(z, dtype=complex)
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def rest_modes(params: ModuleParams, env: Environment) -> np.ndarray:
    """Eigenvalues (1/s) of one free module's equations of motion linearised at rest, level, no input.

    Parameters
    ----------
    params : ModuleParams
    env : Environment
        Gravity, density (buoyancy and restoring moments) and current.

    Returns
    -------
    (13,) complex array
        The modes of the 13-state ``[p, q, v, omega]`` (one is the quaternion's norm direction, ~0).
    """
    terms = terms_from_params(params, env)
    x0 = np.zeros(13)
    x0[3] = 1.0
    tau = np.zeros(6)
    f0 = np.asarray(module_rhs(NUMPY, x0, tau, terms), dtype=float).ravel()
    J = np.zeros((13, 13))
    for i in range(13):
        x = x0.copy()
        x[i] += JACOBIAN_STEP
        J[:, i] = (np.asarray(module_rhs(NUMPY, x, tau, terms), dtype=float).ravel() - f0) / JACOBIAN_STEP
    return np.asarray(np.linalg.eigvals(J))


def max_stable_dt(modes: np.ndarray) -> float:
    """Largest RK4 step (s) that amplifies none of the damped or oscillatory modes (inf when there are none).

    Parameters
    ----------
    modes : array of complex
        Eigenvalues, 1/s (:func:`rest_modes`).
    """
    best = np.inf
    for lam in np.asarray(modes, dtype=complex):
        if abs(lam) < NEGLIGIBLE_RATE or lam.real > NEGLIGIBLE_RATE:
            continue
        lo, hi = 0.0, 3.0 / abs(lam)  # RK4's stability region lies within |z| < 2.9
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            if rk4_amplification(lam * mid) <= 1.0 + 1e-12:
                lo = mid
            else:
                hi = mid
        best = min(best, lo)
    return float(best)
