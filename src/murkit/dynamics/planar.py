"""Planar 3-DOF reduction used by the docking controller (spec 01, "Planar reduction"; spec 05).

``eta = [N, E, psi]``, ``nu = [u, v, r]``, ``eta_dot = R_z(psi) nu``, ``M nu_dot + D nu = u`` with diagonal M, D.
"""

from __future__ import annotations

from murkit.backend import Array, Ops

PLANAR_STATE_SIZE = 6
PLANAR_INPUT_SIZE = 3


def planar_rhs(ops: Ops, x: Array, u: Array, M_diag: Array, D_diag: Array) -> Array:
    """State derivative of the planar model.

    Parameters
    ----------
    ops : backend
    x : (6,) ``[N, E, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s)
    u : (3,) input force/torque ``[X, Y, N]`` (N, N, N m)
    M_diag : (3,) diagonal of the mass matrix (kg, kg, kg m^2)
    D_diag : (3,) diagonal of the linear damping (kg/s, kg/s, kg m^2/s)

    Returns
    -------
    (6,) ``x_dot``
    """
    psi = x[2]
    c, s = ops.cos(psi), ops.sin(psi)
    nu = x[3:6]
    eta_dot = ops.vec([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])
    nu_dot = (u - D_diag * nu) / M_diag
    return ops.vec([eta_dot, nu_dot])
