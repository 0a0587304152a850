"""The CasADi view of the model (style habit 3: one physics definition, two backends, proven equal).

The NumPy evaluation of ``module_rhs`` / ``planar_rhs`` is the reference; the CasADi ``Function`` (built
from the same code), its Jacobians (against central finite differences of the NumPy version), its
symbolic-parameter variant (against NumPy on ``ModuleParams.from_vector``) and the generated C (compiled
with gcc and loaded back with ``casadi.external``) must reproduce it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from murkit.backend import NUMPY
from murkit.dynamics.casadi_functions import generate_c, module_rhs_function, planar_rhs_function
from murkit.dynamics.fossen import module_rhs, terms_from_params
from murkit.dynamics.planar import planar_rhs
from murkit.errors import ParameterError
from murkit.params.vehicle import Environment, ModuleParams

#: Issue 2: NumPy and CasADi evaluations agree to 1e-12 (relative to the size of x_dot, floor 1).
AGREE_TOL = 1e-12
#: Central differences with step FD_STEP: truncation ~ h^2 |f'''| ~ 1e-10, rounding ~ eps |f| / h ~ 1e-9.
FD_STEP = 1e-6
FD_TOL = 1e-6
#: The quaternion correction gain used where one is needed (1/s).
GAMMA = 0.7

#: P2 numbers (spec 06), with a coupled inertia, an off-axis CoB, 2 % heavy and a current: every term active.
PARAMS = ModuleParams(
    mass=14.3,
    inertia=[[0.13, 0.01, -0.005], [0.01, 0.16, 0.002], [-0.005, 0.002, 0.02]],
    added_mass=[6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453],
    linear_damping=[0.61, 3.0, 1.9, 0.05, 0.0353, 0.0764],
    quadratic_damping=[3.8, 18.9, 12.1, 0.0082, 0.05, 0.108],
    r_b=[0.003, -0.002, -0.0114],
    volume=0.98 * 14.3 / 1000.0,
)
ENV = Environment(rho=1000.0, current_n=[0.2, -0.1, 0.05])
M_P7 = np.array([10.0, 10.0, 1.0])
D_P7 = np.array([30.0, 30.0, 1.0])

finite = {"allow_nan": False, "allow_infinity": False}
state_st = st.tuples(
    arrays(np.float64, 3, elements=st.floats(-10.0, 10.0, **finite)),
    arrays(np.float64, 4, elements=st.floats(-1.0, 1.0, **finite)).filter(lambda q: np.linalg.norm(q) > 0.2),
    arrays(np.float64, 6, elements=st.floats(-2.0, 2.0, **finite)),
).map(lambda parts: np.concatenate(parts))
tau_st = arrays(np.float64, 6, elements=st.floats(-20.0, 20.0, **finite))


def _close(got: object, expected: np.ndarray, tol: float) -> None:
    got = np.array(got, dtype=float).reshape(expected.shape)
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=tol * scale)


@pytest.fixture(scope="module")
def rhs_fn() -> ca.Function:
    return module_rhs_function(PARAMS, ENV, gamma=GAMMA)


@pytest.fixture(scope="module")
def rhs_fn_params() -> ca.Function:
    return module_rhs_function(PARAMS, ENV, gamma=GAMMA, symbolic_params=True)


def test_function_signatures(rhs_fn: ca.Function, rhs_fn_params: ca.Function) -> None:
    """Names and sizes of the named Functions: module_rhs(x[13], tau[6][, param_vec[21]]) -> x_dot[13];
    planar_rhs(x[6], u[3]) -> x_dot[6] (spec 01 state layouts)."""
    assert rhs_fn.name() == "module_rhs"
    assert rhs_fn.name_in() == ["x", "tau"] and rhs_fn.name_out() == ["x_dot"]
    assert [rhs_fn.size1_in(i) for i in range(2)] == [13, 6] and rhs_fn.size1_out(0) == 13
    assert rhs_fn_params.name_in() == ["x", "tau", "param_vec"] and rhs_fn_params.size1_in(2) == 21
    planar = planar_rhs_function(M_P7, D_P7)
    assert planar.name() == "planar_rhs" and planar.name_in() == ["x", "u"]
    assert [planar.size1_in(0), planar.size1_in(1), planar.size1_out(0)] == [6, 3, 6]


@settings(max_examples=100, deadline=None)
@given(state_st, tau_st)
def test_module_rhs_numpy_and_casadi_agree(x: np.ndarray, tau: np.ndarray) -> None:
    """module_rhs evaluated by NumPy and by the CasADi Function agree to 1e-12 on random states (including
    non-unit quaternions, with the unit-norm correction on) and wrenches (issue 2)."""
    expected = module_rhs(NUMPY, x, tau, terms_from_params(PARAMS, ENV), GAMMA)
    _close(_RHS(x, tau), expected, AGREE_TOL)


_RHS = module_rhs_function(PARAMS, ENV, gamma=GAMMA)
_PLANAR = planar_rhs_function(M_P7, D_P7)


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.float64, 6, elements=st.floats(-10.0, 10.0, **finite)),
    arrays(np.float64, 3, elements=st.floats(-5.0, 5.0, **finite)),
)
def test_planar_rhs_numpy_and_casadi_agree(x: np.ndarray, u: np.ndarray) -> None:
    """planar_rhs evaluated by NumPy and by the CasADi Function agree to 1e-12 (P7 M_i, D_i)."""
    _close(_PLANAR(x, u), planar_rhs(NUMPY, x, u, M_P7, D_P7), AGREE_TOL)


def _away_from_kinks(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random state whose velocities (absolute and relative to the current) stay >= 0.1 from 0, where the
    quadratic damping |nu| nu has a kink in its second derivative."""
    x = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1, 1, 4), np.zeros(6)])
    x[3:7] /= np.linalg.norm(x[3:7])
    x[7:13] = rng.choice([-1.0, 1.0], 6) * rng.uniform(0.5, 2.0, 6)
    return x, rng.uniform(-10, 10, 6)


@pytest.mark.parametrize("seed", range(4))
def test_casadi_jacobian_matches_finite_differences(seed: int) -> None:
    """The CasADi Jacobians d x_dot / d x and d x_dot / d tau equal central finite differences of the NumPy
    module_rhs (an independent derivative: no automatic differentiation involved)."""
    x_sym, tau_sym = ca.SX.sym("x", 13), ca.SX.sym("tau", 6)
    out = _RHS(x_sym, tau_sym)
    jac = ca.Function("rhs_jacobian", [x_sym, tau_sym], [ca.jacobian(out, x_sym), ca.jacobian(out, tau_sym)])
    terms = terms_from_params(PARAMS, ENV)
    x, tau = _away_from_kinks(np.random.default_rng(seed))

    def f(xx: np.ndarray, tt: np.ndarray) -> np.ndarray:
        return module_rhs(NUMPY, xx, tt, terms, GAMMA)

    fd_x = np.column_stack(
        [(f(x + FD_STEP * e, tau) - f(x - FD_STEP * e, tau)) / (2 * FD_STEP) for e in np.eye(13)]
    )
    fd_tau = np.column_stack(
        [(f(x, tau + FD_STEP * e) - f(x, tau - FD_STEP * e)) / (2 * FD_STEP) for e in np.eye(6)]
    )
    J_x, J_tau = jac(x, tau)
    _close(J_x, fd_x, FD_TOL)
    _close(J_tau, fd_tau, FD_TOL)
    # d nu_dot / d tau is M^-1 exactly (tau enters linearly)
    _close(np.array(J_tau)[7:13], np.linalg.inv(PARAMS.M), AGREE_TOL)


@pytest.mark.parametrize("seed", range(3))
def test_symbolic_parameters_match_numpy_on_replaced_params(rhs_fn_params: ca.Function, seed: int) -> None:
    """With symbolic_params, evaluating at param_vec equals NumPy's module_rhs for
    ModuleParams.from_vector(param_vec), both at the nominal vector and at a perturbed one; the Jacobian with
    respect to param_vec matches central differences through from_vector."""
    rng = np.random.default_rng(10 + seed)
    x, tau = _away_from_kinks(rng)
    nominal = PARAMS.to_vector()
    _close(
        rhs_fn_params(x, tau, nominal),
        module_rhs(NUMPY, x, tau, terms_from_params(PARAMS, ENV), GAMMA),
        AGREE_TOL,
    )
    perturbed = nominal * rng.uniform(0.5, 1.5, nominal.size)
    other = PARAMS.from_vector(perturbed)
    _close(
        rhs_fn_params(x, tau, perturbed),
        module_rhs(NUMPY, x, tau, terms_from_params(other, ENV), GAMMA),
        AGREE_TOL,
    )

    p_sym = ca.SX.sym("p", nominal.size)
    jac = ca.Function("rhs_param_jacobian", [p_sym], [ca.jacobian(rhs_fn_params(x, tau, p_sym), p_sym)])

    def f(v: np.ndarray) -> np.ndarray:
        return module_rhs(NUMPY, x, tau, terms_from_params(PARAMS.from_vector(v), ENV), GAMMA)

    h = FD_STEP * np.maximum(np.abs(perturbed), 1e-3)  # the smallest coefficients are ~1e-3
    fd = np.column_stack(
        [
            (f(perturbed + hi * e) - f(perturbed - hi * e)) / (2 * hi)
            for hi, e in zip(h, np.eye(21), strict=True)
        ]
    )
    _close(jac(perturbed), fd, FD_TOL)


def test_input_refusals() -> None:
    """A negative quaternion gain or a non-positive planar mass is refused with the key (ParameterError)."""
    with pytest.raises(ParameterError) as info:
        module_rhs_function(PARAMS, ENV, gamma=-1.0)
    assert info.value.key == "gamma"
    with pytest.raises(ParameterError) as info:
        planar_rhs_function([10.0, 0.0, 1.0], D_P7)
    assert info.value.key == "M_diag"
    with pytest.raises(ParameterError) as info:
        planar_rhs_function(M_P7, [30.0, 30.0])
    assert info.value.key == "D_diag"


def _compile(c_file: Path) -> Path:
    lib = c_file.with_suffix(".so")
    subprocess.run(["gcc", "-O2", "-fPIC", "-shared", str(c_file), "-o", str(lib), "-lm"], check=True)
    return lib


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to compile the generated C")
def test_generated_c_compiles_and_reproduces_numpy(tmp_path: Path, rhs_fn_params: ca.Function) -> None:
    """generate_c writes C that gcc compiles into a shared library; loaded with casadi.external it reproduces
    the NumPy model (module_rhs with and without symbolic parameters, planar_rhs) to 1e-12."""
    rng = np.random.default_rng(42)
    terms = terms_from_params(PARAMS, ENV)
    c_file = generate_c(_RHS, tmp_path / "numeric")
    assert c_file == tmp_path / "numeric" / "module_rhs.c" and c_file.is_file()
    ext = ca.external("module_rhs", str(_compile(c_file)))
    ext_p = ca.external("module_rhs", str(_compile(generate_c(rhs_fn_params, tmp_path / "params"))))
    ext_planar = ca.external("planar_rhs", str(_compile(generate_c(_PLANAR, tmp_path / "planar"))))
    for _ in range(20):
        x = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1, 1, 4), rng.uniform(-2, 2, 6)])
        tau = rng.uniform(-20, 20, 6)
        expected = module_rhs(NUMPY, x, tau, terms, GAMMA)
        _close(ext(x, tau), expected, AGREE_TOL)
        _close(ext_p(x, tau, PARAMS.to_vector()), expected, AGREE_TOL)
        xp, u = rng.uniform(-5, 5, 6), rng.uniform(-5, 5, 3)
        _close(ext_planar(xp, u), planar_rhs(NUMPY, xp, u, M_P7, D_P7), AGREE_TOL)
