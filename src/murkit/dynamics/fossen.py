"""Fossen's robot-like model of one module, ``M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau`` (spec 01).

State of one module: ``x = [p_nb_n (3), q_nb (4), v_nb_b (3), omega_nb_b (3)]`` (13 entries; position in {n}, m;
unit quaternion body->NED, scalar first; linear and angular velocity in {b}, m/s and rad/s).

All functions take the backend ``ops`` first (:mod:`murkit.backend`); coefficient arrays may be NumPy constants or
CasADi symbols (for identification and MPC over parameters). Nothing here integrates, clamps or keeps state.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from murkit.backend import NUMPY, Array, Ops
from murkit.dynamics.immersion import HullWater, buoyancy_potential, immersed_moments
from murkit.errors import ParameterError
from murkit.kinematics.rotations import R_from_quat, quat_rate, skew
from murkit.params.vehicle import Environment, ModuleParams

STATE_SIZE = 13
"""Entries of one module's state ``[p (3), q (4), v (3), omega (3)]``."""


class HydroTerms(NamedTuple):
    """The coefficients the kinetics need, as arrays of one backend.

    Attributes
    ----------
    M : (6, 6) total mass matrix ``M_RB + M_A``
    M_inv : (6, 6) its inverse
    D_L : (6,) linear damping magnitudes
    D_Q : (6,) quadratic damping magnitudes
    r_b : (3,) centre of buoyancy in {b}, m
    W : scalar weight, N
    B : scalar buoyancy, N
    v_c_n : (3,) constant current in {n}, m/s
    water : HullWater or None
        The hull box and the water surface (:mod:`murkit.dynamics.immersion`): buoyancy follows the immersed
        part of the hull. None (the default): the hull is immersed wherever it is (spec 01's ``g(eta)``).
    """

    M: Array
    M_inv: Array
    D_L: Array
    D_Q: Array
    r_b: Array
    W: Array
    B: Array
    v_c_n: Array
    water: HullWater | None = None


def terms_from_params(params: ModuleParams, env: Environment, size: np.ndarray | None = None) -> HydroTerms:
    """NumPy :class:`HydroTerms` of a parameter set in an environment.

    Parameters
    ----------
    params : ModuleParams
        Mass, inertia, added mass, damping magnitudes, centre of buoyancy and volume of the module (spec 01,
        "Kinetics").
    env : Environment
        Gravity ``g`` (m/s^2) and water density ``rho`` (kg/m^3) for ``W = m g`` and ``B = rho g V``
        (``B = W`` when the parameters give no volume), the constant current ``current_n`` in {n}, m/s, and
        the water surface ``surface_z`` (m, or None).
    size : (3,) array, optional
        Hull box ``[length, width, height]`` of the module, m (:attr:`murkit.multibody.morphology.Module.size`).
        With it and a water surface in ``env``, buoyancy follows the immersed part of the box
        (:attr:`HydroTerms.water`); without either, the hull counts as immersed everywhere.

    Returns
    -------
    HydroTerms
        NumPy arrays; ``M_inv`` is the inverse of ``M = M_RB + M_A``.
    """
    water = None
    if env.surface_z is not None and size is not None:
        water = HullWater.of_size(size, env.surface_z)
    M = params.M
    return HydroTerms(
        M=M,
        M_inv=np.linalg.inv(M),
        D_L=np.asarray(params.linear_damping),
        D_Q=np.asarray(params.quadratic_damping),
        r_b=np.asarray(params.r_b),
        W=params.weight(env),
        B=params.buoyancy(env),
        v_c_n=np.asarray(env.current_n),
        water=water,
    )


def coriolis_matrix(ops: Ops, M: Array, nu: Array) -> Array:
    """Coriolis-centripetal matrix from the blocks of M (rigid body and added mass together, spec 01).

    ``C(nu) = [[0, -S(M11 v + M12 w)], [-S(M11 v + M12 w), -S(M21 v + M22 w)]]``; skew-symmetric, so
    ``nu^T C(nu) nu = 0``.

    Parameters
    ----------
    ops : backend
    M : (6, 6) mass matrix (only its blocks are used; need not be symmetric for the formula, but is)
    nu : (6,) body velocity ``[v, omega]``

    Returns
    -------
    (6, 6) matrix
    """
    v = nu[0:3]
    w = nu[3:6]
    a1 = M[0:3, 0:3] @ v + M[0:3, 3:6] @ w
    a2 = M[3:6, 0:3] @ v + M[3:6, 3:6] @ w
    S1 = skew(ops, a1)
    return ops.blocks([[ops.zeros(3, 3), -S1], [-S1, -skew(ops, a2)]])


def damping_force(ops: Ops, D_L: Array, D_Q: Array, nu_r: Array) -> Array:
    """Diagonal linear plus quadratic damping ``D(nu_r) nu_r = D_L nu_r + D_Q |nu_r| o nu_r`` (spec 01).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    D_L : (6,) array
        Linear damping magnitudes ``[X_u, Y_v, Z_w, K_p, M_q, N_r]`` (positive): kg/s for the translations,
        kg m^2/s (N m s/rad) for the rotations.
    D_Q : (6,) array
        Quadratic damping magnitudes ``[X_|u|u, ..., N_|r|r]`` (positive): kg/m for the translations, kg m^2
        (N m s^2/rad^2) for the rotations.
    nu_r : (6,) vector
        Velocity relative to the water ``[v_r, omega]`` in {b}, m/s and rad/s.

    Returns
    -------
    (6,) vector
        ``D(nu_r) nu_r`` in {b}, N and N m: it enters the left-hand side of the equation of motion, so the
        damping wrench acting on the body is ``-damping_force``.
    """
    return D_L * nu_r + D_Q * ops.fabs(nu_r) * nu_r


def restoring_force(ops: Ops, R_nb: Array, W: Array, B: Array, r_b: Array) -> Array:
    """Restoring vector ``g(eta) = -[R^T (f_g + f_b); r_b x (R^T f_b)]`` with ``r_g = 0`` (spec 01).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) rotation body -> NED
    W, B : weight and buoyancy, N
    r_b : (3,) centre of buoyancy in {b}, m

    Returns
    -------
    (6,) vector entering the left-hand side of the equation of motion.
    """
    f_g_n = ops.vec([0.0, 0.0, W])
    f_b_n = ops.vec([0.0, 0.0, -B])
    R_bn = ops.transpose(R_nb)
    f_b_b = R_bn @ f_b_n
    return -ops.vec([R_bn @ (f_g_n + f_b_n), ops.cross(r_b, f_b_b)])


def restoring_force_immersed(
    ops: Ops, R_nb: Array, p_n: Array, W: Array, B: Array, r_b: Array, water: HullWater
) -> Array:
    """Restoring vector of a hull that is immersed only in part: buoyancy ``F B`` at the immersed centroid.

    ``g(eta) = -[R^T (f_g + F f_b); S x (R^T f_b)]`` with the immersed fraction ``F`` and the first moment
    ``S = F r_B`` of the immersed part (:func:`murkit.dynamics.immersion.immersed_moments`); where every column of
    the hull is fully immersed it is :func:`restoring_force` itself (the same numbers, bit for bit).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) rotation body -> NED
    p_n : (3,) position of the body origin (CoM) in {n}, m
    W, B : weight and buoyancy of the fully immersed hull, N
    r_b : (3,) centre of buoyancy in {b}, m (the hull box's centre)
    water : HullWater
        Hull box and water surface.

    Returns
    -------
    (6,) vector entering the left-hand side of the equation of motion.
    """
    F, S, dry = immersed_moments(ops, R_nb, p_n, r_b, water)
    f_g_n = ops.vec([0.0, 0.0, W])
    f_b_n = ops.vec([0.0, 0.0, -B])
    R_bn = ops.transpose(R_nb)
    wet = -ops.vec([R_bn @ (f_g_n + F * f_b_n), ops.cross(S, R_bn @ f_b_n)])
    return ops.where(dry <= 0.0, restoring_force(ops, R_nb, W, B, r_b), wet)


def restoring(ops: Ops, R_nb: Array, p_n: Array | None, terms: HydroTerms) -> Array:
    """The restoring vector of a module's terms: immersed in part when they carry water, else spec 01's.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) rotation body -> NED
    p_n : (3,) position of the body origin in {n}, m; needed when ``terms.water`` is set
    terms : HydroTerms

    Returns
    -------
    (6,) vector entering the left-hand side of the equation of motion.

    Raises
    ------
    ParameterError
        When the terms carry a water surface and no position is given.
    """
    if terms.water is None:
        return restoring_force(ops, R_nb, terms.W, terms.B, terms.r_b)
    if p_n is None:
        raise ParameterError("buoyancy near a water surface needs the module's position", key="p_n")
    return restoring_force_immersed(ops, R_nb, p_n, terms.W, terms.B, terms.r_b, terms.water)


def current_in_body(ops: Ops, R_nb: Array, v_c_n: Array) -> Array:
    """Current velocity expressed in {b} (``R^T v_c``).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) matrix
        Rotation body {b} to NED {n} of the module.
    v_c_n : (3,) vector
        Current velocity in {n}, m/s.

    Returns
    -------
    (3,) vector
        The same current in {b}, m/s.
    """
    return ops.transpose(R_nb) @ v_c_n


def nu_dot_unconstrained(
    ops: Ops, q: Array, nu: Array, tau: Array, terms: HydroTerms, p_n: Array | None = None
) -> Array:
    """Unconstrained body acceleration of one module.

    Solves ``M nu_r_dot = tau - C(nu_r) nu_r - D(nu_r) nu_r - g(eta)`` with ``nu_r = nu - [R^T v_c; 0]`` the
    velocity relative to a constant, irrotational current (Fossen 2011, property 8.1; with no current
    ``nu_r = nu``), then ``nu_dot = nu_r_dot + [-omega x R^T v_c; 0]``.

    Spec 01, "Kinetics" (``M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau``), and spec 02, "Simulator loop"
    (step 1, the unconstrained acceleration of each module).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) unit quaternion
        Attitude, scalar first, body {b} to NED {n}.
    nu : (6,) vector
        Body velocity ``[v, omega]`` relative to {n}, in {b}, m/s and rad/s.
    tau : (6,) vector
        Applied body wrench (thrusters, external) ``[X, Y, Z, K, M, N]`` in {b}, N and N m.
    terms : HydroTerms
        Coefficients of the module (:func:`terms_from_params`), NumPy constants or CasADi symbols.
    p_n : (3,) vector, optional
        Position of the body origin in {n}, m; needed (and used only) when ``terms.water`` is set.

    Returns
    -------
    (6,) vector
        ``nu_dot = [v_dot, omega_dot]`` in {b}, m/s^2 and rad/s^2.
    """
    R = R_from_quat(ops, q)
    v_c_b = current_in_body(ops, R, terms.v_c_n)
    nu_r = nu - ops.vec([v_c_b, ops.zeros(3)])
    rhs = (
        tau
        - coriolis_matrix(ops, terms.M, nu_r) @ nu_r
        - damping_force(ops, terms.D_L, terms.D_Q, nu_r)
        - restoring(ops, R, p_n, terms)
    )
    nu_r_dot = terms.M_inv @ rhs
    w = nu[3:6]
    return nu_r_dot + ops.vec([-ops.cross(w, v_c_b), ops.zeros(3)])


def pose_rate(ops: Ops, q: Array, nu: Array, gamma: float = 0.0) -> Array:
    """``eta_dot = J_q(eta) nu`` (7,), with the optional unit-norm correction gain ``gamma`` (spec 01).

    Spec 01, "Kinematics": ``p_dot = R(q) v`` and ``q_dot = T_q(q) omega + (gamma / 2)(1 - q^T q) q``
    (:func:`murkit.kinematics.rotations.quat_rate`).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    q : (4,) quaternion
        Attitude, scalar first, body {b} to NED {n}.
    nu : (6,) vector
        Body velocity ``[v, omega]`` relative to {n}, in {b}, m/s and rad/s.
    gamma : float
        Unit-norm correction gain, 1/s, >= 0 (0: the plain kinematics).

    Returns
    -------
    (7,) vector
        ``[p_dot (3) in {n}, m/s; q_dot (4), 1/s]``.
    """
    R = R_from_quat(ops, q)
    return ops.vec([R @ nu[0:3], quat_rate(ops, q, nu[3:6], gamma)])


def module_rhs(ops: Ops, x: Array, tau: Array, terms: HydroTerms, gamma: float = 0.0) -> Array:
    """Full state derivative ``x_dot = [J_q nu; nu_dot]`` (13,) of one free module.

    Parameters
    ----------
    ops : backend
    x : (13,) state ``[p, q, v, omega]``
    tau : (6,) applied body wrench
    terms : HydroTerms
    gamma : quaternion unit-norm correction gain, 1/s
    """
    q = x[3:7]
    nu = x[7:13]
    return ops.vec([pose_rate(ops, q, nu, gamma), nu_dot_unconstrained(ops, q, nu, tau, terms, x[0:3])])


def kinetic_energy(M: np.ndarray, nu: np.ndarray) -> float:
    """Kinetic energy including added mass, ``1/2 nu^T M nu`` (J).

    Parameters
    ----------
    M : (6, 6) array
        Total mass matrix ``M_RB + M_A`` (kg, kg m, kg m^2 blocks).
    nu : (6,) array
        Body velocity ``[v, omega]`` in {b}, m/s and rad/s.

    Returns
    -------
    float
        Kinetic energy, J.
    """
    return 0.5 * float(nu @ M @ nu)


def restoring_energy(q: np.ndarray, p_n: np.ndarray, terms: HydroTerms) -> float:
    """Potential of gravity and buoyancy (J): ``-W z_CoM + B z_CoB`` with z down (NumPy).

    The potential whose negative gradient is the restoring force of spec 01, "Kinetics" (``f_g = [0, 0, W]``
    at the CoM, ``f_b = [0, 0, -B]`` at the CoB, in {n}); zero when both points are at ``z = 0``. With a
    water surface in the terms, the buoyancy part is that of the immersed hull
    (:func:`murkit.dynamics.immersion.buoyancy_potential`, equal to ``B z_CoB`` when fully immersed).

    Parameters
    ----------
    q : (4,) array
        Attitude quaternion, scalar first, body {b} to NED {n}.
    p_n : (3,) array
        Position of the CoM (the body origin) in {n}, m.
    terms : HydroTerms
        NumPy coefficients: weight ``W`` and buoyancy ``B`` (N), centre of buoyancy ``r_b`` in {b} (m).

    Returns
    -------
    float
        Potential energy, J.
    """
    R = R_from_quat(NUMPY, q)
    if terms.water is not None:
        u_b = buoyancy_potential(NUMPY, R, p_n, terms.r_b, terms.B, terms.water)
        return float(-terms.W * p_n[2] + u_b)
    z_cob = p_n[2] + (R @ terms.r_b)[2]
    return float(-terms.W * p_n[2] + terms.B * z_cob)


def state_vector(
    position: ArrayLike = (0.0, 0.0, 0.0),
    quaternion: ArrayLike = (1.0, 0.0, 0.0, 0.0),
    velocity: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
) -> np.ndarray:
    """One module's state ``[p_nb_n, q_nb, v_nb_b, w_nb_b]`` (13,) from its parts (quaternion normalised).

    Parameters
    ----------
    position : (3,) array_like
        Position ``p_nb_n`` of the body origin (CoM) in {n}, m.
    quaternion : (4,) array_like
        Attitude ``q_nb``, scalar first, body {b} to NED {n}; non-zero, normalised here.
    velocity : (6,) array_like
        Body velocity ``[v_nb_b, w_nb_b]`` in {b}, m/s and rad/s.

    Returns
    -------
    (13,) array
        ``[p (3), q (4), v (3), w (3)]``.
    """
    q = np.asarray(quaternion, dtype=float)
    return np.concatenate(
        [np.asarray(position, dtype=float), q / np.linalg.norm(q), np.asarray(velocity, dtype=float)]
    )
