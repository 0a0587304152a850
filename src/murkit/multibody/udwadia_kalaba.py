"""Udwadia–Kalaba constrained accelerations in quasi-velocities (spec 02).

``nu_dot_c = nu_dot_u + W (Phi W)^+ (b - Phi nu_dot_u)`` with ``W = M^{-1/2}``: the pseudo-inverse path, valid for
redundant rows. For full-row-rank ``Phi`` the Cholesky path gives the same result,
``nu_dot_c = nu_dot_u + M^{-1} Phi^T (Phi M^{-1} Phi^T)^{-1} (b - Phi nu_dot_u)``. Constraint forces
``f_c = M (nu_dot_c - nu_dot_u)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from murkit.errors import SolverError

UK_METHODS = ("cholesky", "pinv")

#: Relative singular-value cut-off of the pseudo-inverse (rows of a ring are exactly dependent).
PINV_RCOND = 1e-10


def inverse_sqrt_spd(M: np.ndarray) -> np.ndarray:
    """Symmetric inverse square root ``M^{-1/2}`` of an SPD matrix (eigendecomposition).

    The weighting ``W = M^{-1/2}`` of the pseudo-inverse path (spec 02, "Why Udwadia–Kalaba in
    quasi-velocities").

    Parameters
    ----------
    M : (k, k) array
        Symmetric positive definite matrix (a module's or the stacked block-diagonal mass matrix).

    Returns
    -------
    (k, k) array
        Symmetric ``M^{-1/2}`` with ``M^{-1/2} M M^{-1/2} = I``.
    """
    w, V = np.linalg.eigh(M)
    return np.asarray((V / np.sqrt(w)) @ V.T)


@dataclass(frozen=True, slots=True)
class ConstrainedAcceleration:
    """Result of one Udwadia–Kalaba solve: constrained accelerations and the constraint forces (stacked).

    Attributes
    ----------
    nu_dot : (6n,) array
        Constrained accelerations ``nu_dot_c``, module after module ``[v_dot, w_dot]`` in each module's {b},
        m/s^2 and rad/s^2.
    f_c : (6n,) array
        Constraint wrenches ``f_c = M (nu_dot_c - nu_dot_u)``, module after module ``[force, torque]`` in each
        module's {b}, N and N m (spec 02).
    """

    nu_dot: np.ndarray
    f_c: np.ndarray


def solve_pinv(
    nu_dot_u: np.ndarray, M: np.ndarray, M_inv_sqrt: np.ndarray, Phi: np.ndarray, b: np.ndarray
) -> ConstrainedAcceleration:
    """Pseudo-inverse path (any rank).

    Parameters
    ----------
    nu_dot_u : (6n,) unconstrained accelerations
    M : (6n, 6n) block-diagonal mass matrix
    M_inv_sqrt : (6n, 6n) ``M^{-1/2}``
    Phi : (m, 6n) constraint rows
    b : (m,) right-hand side
    """
    A = Phi @ M_inv_sqrt
    corr = M_inv_sqrt @ (np.linalg.pinv(A, rcond=PINV_RCOND) @ (b - Phi @ nu_dot_u))
    return ConstrainedAcceleration(nu_dot=nu_dot_u + corr, f_c=M @ corr)


def solve_cholesky(
    nu_dot_u: np.ndarray, M_inv: np.ndarray, Phi: np.ndarray, b: np.ndarray
) -> ConstrainedAcceleration:
    """Cholesky path (full row rank only); raises :class:`SolverError` if ``Phi M^-1 Phi^T`` is singular.

    Spec 02, "Why Udwadia–Kalaba in quasi-velocities":
    ``nu_dot_c = nu_dot_u + M^{-1} Phi^T (Phi M^{-1} Phi^T)^{-1} (b - Phi nu_dot_u)``, ``f_c = Phi^T lambda``.

    Parameters
    ----------
    nu_dot_u : (6n,) array
        Stacked unconstrained accelerations ``[v_dot, w_dot]`` of the n modules (each in its {b}).
    M_inv : (6n, 6n) array
        Inverse of the block-diagonal mass matrix ``M = blockdiag(M_1, ..., M_n)``.
    Phi : (m, 6n) array
        Constraint rows ``Phi nu_dot = b``; full row rank.
    b : (m,) array
        Right-hand side.

    Returns
    -------
    ConstrainedAcceleration

    Raises
    ------
    SolverError
        When ``Phi M^-1 Phi^T`` is not positive definite (redundant rows, e.g. a loop).
    """
    MinvPt = M_inv @ Phi.T
    K = Phi @ MinvPt
    try:
        factor = scipy.linalg.cho_factor(K, lower=True, check_finite=False)
    except np.linalg.LinAlgError as err:
        raise SolverError(
            "Phi M^-1 Phi^T is not positive definite (redundant constraints, e.g. a loop): use the pseudo-inverse"
        ) from err
    lam = scipy.linalg.cho_solve(factor, b - Phi @ nu_dot_u, check_finite=False)
    return ConstrainedAcceleration(nu_dot=nu_dot_u + MinvPt @ lam, f_c=Phi.T @ lam)


def velocity_projection(nu: np.ndarray, M_inv: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    """Impulsive, momentum-conserving projection onto ``Phi nu = 0`` (spec 02, docking).

    ``Delta nu = -M^{-1} Phi^T (Phi M^{-1} Phi^T)^+ Phi nu`` (spec 02, "Simulator loop"); returns
    ``nu + Delta nu``.

    Parameters
    ----------
    nu : (6n,) array
        Stacked body velocities ``[v, w]`` of the n modules (each in its {b}), m/s and rad/s.
    M_inv : (6n, 6n) array
        Inverse of the block-diagonal mass matrix.
    Phi : (m, 6n) array
        Velocity constraint rows (any rank: the pseudo-inverse handles redundant rows).

    Returns
    -------
    (6n,) array
        The projected velocities, with ``Phi nu = 0``.
    """
    MinvPt = M_inv @ Phi.T
    K = Phi @ MinvPt
    return np.asarray(nu - MinvPt @ (np.linalg.pinv(K, rcond=PINV_RCOND, hermitian=True) @ (Phi @ nu)))


def projection_matrix(M_inv: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    """Constant UK projection ``P = I - M^{-1} Phi^T (Phi M^{-1} Phi^T)^+ Phi`` for ``b = 0`` (body form).

    ``nu_dot_c = P nu_dot_u`` (spec 02, "The same weld in body-frame velocities").

    Parameters
    ----------
    M_inv : (6n, 6n) array
        Inverse of the block-diagonal mass matrix.
    Phi : (m, 6n) array
        Constant constraint rows (any rank).

    Returns
    -------
    (6n, 6n) array
        ``P``.
    """
    MinvPt = M_inv @ Phi.T
    K = Phi @ MinvPt
    n = M_inv.shape[0]
    return np.asarray(np.eye(n) - MinvPt @ np.linalg.pinv(K, rcond=PINV_RCOND, hermitian=True) @ Phi)


def is_full_row_rank(Phi: np.ndarray) -> bool:
    """Whether the constraint rows are linearly independent (numerically).

    Parameters
    ----------
    Phi : (m, k) array
        Constraint rows.

    Returns
    -------
    bool
        True when ``m <= k`` and the smallest singular value exceeds :data:`PINV_RCOND` times the largest
        (True for ``m = 0``).
    """
    if Phi.shape[0] == 0:
        return True
    s = np.linalg.svd(Phi, compute_uv=False)
    return bool(s.min() > PINV_RCOND * s.max()) and Phi.shape[0] <= Phi.shape[1]
