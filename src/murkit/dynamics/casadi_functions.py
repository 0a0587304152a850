"""Named ``casadi.Function`` objects of the vehicle model, and C code generation (style habit 3).

Every function here builds its graph by calling the **same** physics functions the simulator evaluates in
NumPy (:func:`murkit.dynamics.fossen.module_rhs`, :func:`murkit.dynamics.planar.planar_rhs`) with the
:data:`murkit.backend.CASADI` backend; no equation is written a second time (``docs/decisions/001``).
Graphs are ``casadi.SX`` (scalar expressions: fast to evaluate, differentiate and code-generate).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from murkit.backend import CASADI
from murkit.dynamics.fossen import STATE_SIZE, HydroTerms, module_rhs, terms_from_params
from murkit.dynamics.planar import PLANAR_INPUT_SIZE, PLANAR_STATE_SIZE, planar_rhs
from murkit.errors import ParameterError
from murkit.params.vehicle import Environment, ModuleParams

WRENCH_SIZE = 6
"""Entries of a body wrench ``tau = [X, Y, Z, K, M, N]``."""


def _dm(value: Any) -> Any:
    """NumPy scalar/array -> CasADi constant (vectors become n x 1 columns)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim == 1:
        return ca.DM(arr.reshape(-1, 1))
    return ca.DM(arr)


def casadi_terms(params: ModuleParams, env: Environment) -> HydroTerms:
    """:class:`HydroTerms` of a parameter set as CasADi constants (``DM`` columns, matrices, float scalars).

    Parameters
    ----------
    params : ModuleParams
        The module (body origin at its CoM).
    env : Environment
        Gravity, water density, current.

    Returns
    -------
    HydroTerms
        Same numbers as :func:`murkit.dynamics.fossen.terms_from_params`, in the CASADI backend's types.
    """
    return terms_to_casadi(terms_from_params(params, env))


def terms_to_casadi(terms: HydroTerms) -> HydroTerms:
    """Convert NumPy :class:`HydroTerms` to CasADi constants (``DM`` columns and matrices, float scalars).

    Parameters
    ----------
    terms : HydroTerms
        NumPy coefficients (e.g. of a merged or morphology-level body).

    Returns
    -------
    HydroTerms
        The same numbers in the CASADI backend's types.
    """
    return terms._replace(**{k: _dm(v) for k, v in terms._asdict().items() if k != "water"})


def symbolic_terms(params: ModuleParams, env: Environment, param_vec: Any) -> HydroTerms:
    """:class:`HydroTerms` whose hydrodynamic coefficients are the entries of a symbolic parameter vector.

    ``param_vec`` is laid out as :meth:`ModuleParams.to_vector` (added mass (6), linear damping (6), quadratic
    damping (6), centre of buoyancy ``r_b`` (3), in that order; names :meth:`ModuleParams.names`). Mass,
    inertia, weight, buoyancy and current stay the numbers of ``params`` and ``env``. ``M = M_RB + diag(added
    mass)`` (spec 01, kinetics) and its inverse are built symbolically.

    Parameters
    ----------
    params : ModuleParams
        Supplies mass, inertia and volume.
    env : Environment
        Gravity, water density, current.
    param_vec : casadi.SX, (21, 1)
        Symbolic (or numeric) flattened parameters.

    Returns
    -------
    HydroTerms
        With CasADi entries.
    """
    n = len(ModuleParams.names())
    if param_vec.shape != (n, 1):
        raise ParameterError(
            f"parameter vector must have {n} entries, got shape {param_vec.shape}", key="param_vec"
        )
    added = param_vec[0:6]
    M = ca.DM(params.M_RB) + ca.diag(added)
    return HydroTerms(
        M=M,
        M_inv=ca.inv(M),
        D_L=param_vec[6:12],
        D_Q=param_vec[12:18],
        r_b=param_vec[18:21],
        W=params.weight(env),
        B=params.buoyancy(env),
        v_c_n=_dm(env.current_n),
    )


def module_rhs_function(
    params: ModuleParams,
    env: Environment,
    *,
    gamma: float = 0.0,
    symbolic_params: bool = False,
    size: Any = None,
) -> Any:
    """CasADi function ``module_rhs`` of one free module, ``x_dot = f(x, tau[, param_vec])`` (spec 01).

    Built by calling :func:`murkit.dynamics.fossen.module_rhs` with the CASADI backend.

    Parameters
    ----------
    params : ModuleParams
        The module.
    env : Environment
        Gravity, water density, constant current.
    gamma : float
        Quaternion unit-norm correction gain, 1/s (spec 01, kinematics), >= 0.
    symbolic_params : bool
        If true, a third input ``param_vec`` (21,) in :meth:`ModuleParams.to_vector` order replaces the
        hydrodynamic coefficients of ``params`` (for identification and MPC over parameters).
    size : (3,) array, optional
        Hull box ``[length, width, height]``, m: with a water surface in ``env`` buoyancy follows the immersed
        part of the hull (:mod:`murkit.dynamics.immersion`, the same formula as the NumPy path).

    Returns
    -------
    casadi.Function
        Named ``'module_rhs'``; inputs ``x`` (13: ``[p_nb_n, q_nb, v_nb_b, omega_nb_b]``), ``tau`` (6, body
        wrench, N and N m) [, ``param_vec`` (21)]; output ``x_dot`` (13).
    """
    if not np.isfinite(gamma) or gamma < 0.0:
        raise ParameterError(f"'gamma' must be a finite number >= 0, got {gamma}", key="gamma")
    x = ca.SX.sym("x", STATE_SIZE)
    tau = ca.SX.sym("tau", WRENCH_SIZE)
    if symbolic_params:
        param_vec = ca.SX.sym("param_vec", len(ModuleParams.names()))
        sym = symbolic_terms(params, env, param_vec)._replace(
            water=terms_from_params(params, env, size).water
        )
        x_dot = module_rhs(CASADI, x, tau, sym, float(gamma))
        return ca.Function("module_rhs", [x, tau, param_vec], [x_dot], ["x", "tau", "param_vec"], ["x_dot"])
    x_dot = module_rhs(CASADI, x, tau, terms_to_casadi(terms_from_params(params, env, size)), float(gamma))
    return ca.Function("module_rhs", [x, tau], [x_dot], ["x", "tau"], ["x_dot"])


def planar_rhs_function(M_diag: Any, D_diag: Any) -> Any:
    """CasADi function ``planar_rhs`` of the planar 3-DOF model (spec 01, planar reduction).

    Built by calling :func:`murkit.dynamics.planar.planar_rhs` with the CASADI backend.

    Parameters
    ----------
    M_diag : (3,) array
        Diagonal of the mass matrix (kg, kg, kg m^2), > 0.
    D_diag : (3,) array
        Diagonal of the linear damping (kg/s, kg/s, kg m^2/s), >= 0.

    Returns
    -------
    casadi.Function
        Named ``'planar_rhs'``; inputs ``x`` (6: ``[N, E, psi, u, v, r]``), ``u`` (3: ``[X, Y, N]``);
        output ``x_dot`` (6).
    """
    M = np.asarray(M_diag, dtype=float).reshape(-1)
    D = np.asarray(D_diag, dtype=float).reshape(-1)
    for key, arr, ok in (
        ("M_diag", M, M.size == 3 and np.all(M > 0)),
        ("D_diag", D, D.size == 3 and np.all(D >= 0)),
    ):
        if not ok or not np.all(np.isfinite(arr)):
            raise ParameterError(
                f"'{key}' must be 3 finite numbers (M > 0, D >= 0), got {arr.tolist()}", key=key
            )
    x = ca.SX.sym("x", PLANAR_STATE_SIZE)
    u = ca.SX.sym("u", PLANAR_INPUT_SIZE)
    x_dot = planar_rhs(CASADI, x, u, _dm(M), _dm(D))
    return ca.Function("planar_rhs", [x, u], [x_dot], ["x", "u"], ["x_dot"])


def generate_c(function: Any, directory: str | Path) -> Path:
    """Write self-contained C source of a CasADi function with CasADi's ``CodeGenerator``.

    The file is ``<directory>/<function name>.c`` and exports the function under its own name (CasADi's
    calling convention; compile it into a shared library, e.g. ``gcc -fPIC -shared -O2 f.c -o f.so``, and load
    it back with ``casadi.external(name, path)``).

    Parameters
    ----------
    function : casadi.Function
        The function to export.
    directory : str or Path
        Existing or new folder for the source file.

    Returns
    -------
    Path
        The generated ``.c`` file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    name = function.name()
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    generator.add(function)
    generator.generate(str(directory) + "/")
    path = directory / f"{name}.c"
    if not path.is_file():
        raise RuntimeError(f"CasADi did not write {path}")
    return path
