"""One propulsion definition, two backends: NumPy values equal the CasADi graph's (style habit 3, spec 03).

Each CasADi function is built once from symbols through the same source code; hypothesis draws the inputs.
The CasADi Jacobian of the thruster wrench is also checked against central finite differences of NumPy.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from murkit.backend import CASADI, NUMPY
from murkit.propulsion import (
    DcMotorParams,
    PropellerMap,
    StaticPwmMap,
    direction_from_angles,
    heavy_layout,
    motor_rhs,
    thrust,
    thrust_lag_rhs,
    thruster_thrusts,
    thruster_wrench,
)

RHO = 1025.0  # sea water, to exercise rho
#: Same float64 operations in both backends; only evaluation order may differ.
AGREE_RTOL = 1e-12
AGREE_ATOL = 1e-12
#: Central differences with step 1e-6 on O(1) velocities: truncation ~1e-12, round-off ~1e-10 relative.
FD_STEP = 1e-6
FD_ATOL = 1e-6

MODELS = {
    "propeller": PropellerMap(reverse_ratio=0.7),
    "static": StaticPwmMap(reverse_ratio=0.8),
}
LAYOUT = heavy_layout(PropellerMap(reverse_ratio=0.7))
SETTINGS = settings(max_examples=40, deadline=None)


def _thrust_function(model: PropellerMap | StaticPwmMap) -> ca.Function:
    pwm = ca.SX.sym("pwm")
    u_a = ca.SX.sym("u_a")
    return ca.Function("thrust", [pwm, u_a], [thrust(CASADI, pwm, u_a, model, RHO)])


THRUST_FUNCTIONS = {name: _thrust_function(m) for name, m in MODELS.items()}
_pwm = ca.SX.sym("pwm", 8)
_nu = ca.SX.sym("nu", 6)
_vc = ca.SX.sym("v_c", 3)
WRENCH_FUNCTION = ca.Function(
    "wrench",
    [_pwm, _nu, _vc],
    [
        thruster_wrench(CASADI, _pwm, _nu, _vc, LAYOUT, RHO),
        thruster_thrusts(CASADI, _pwm, _nu, _vc, LAYOUT, RHO),
    ],
)
MIXED = (
    heavy_layout(PropellerMap(reverse_ratio=0.7))[0:4] + heavy_layout(StaticPwmMap(reverse_ratio=0.8))[4:8]
)
MIXED_FUNCTION = ca.Function("mixed", [_pwm, _nu, _vc], [thruster_wrench(CASADI, _pwm, _nu, _vc, MIXED, RHO)])
WRENCH_JACOBIAN = ca.Function(
    "wrench_jac", [_pwm, _nu, _vc], [ca.jacobian(thruster_wrench(CASADI, _pwm, _nu, _vc, LAYOUT, RHO), _nu)]
)

pwm_values = st.floats(1100.0, 1900.0)
speeds = st.floats(-2.0, 2.0)


@pytest.mark.parametrize("name", list(MODELS))
@SETTINGS
@given(pwm=pwm_values, u_a=speeds)
def test_thrust_numpy_equals_casadi(name: str, pwm: float, u_a: float) -> None:
    """``thrust`` of both models (dead zone, RPM map, thrust loss, reverse ratio) agrees across backends."""
    ref = float(thrust(NUMPY, pwm, u_a, MODELS[name], RHO))
    got = float(THRUST_FUNCTIONS[name](pwm, u_a))
    assert got == pytest.approx(ref, rel=AGREE_RTOL, abs=AGREE_ATOL)


@SETTINGS
@given(
    pwm=st.lists(pwm_values, min_size=8, max_size=8),
    nu=st.lists(speeds, min_size=6, max_size=6),
    v_c=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
)
def test_thruster_wrench_numpy_equals_casadi(pwm: list[float], nu: list[float], v_c: list[float]) -> None:
    """Heavy layout (one model, and mixed models): wrench and thrusts agree across backends."""
    args = (np.array(pwm), np.array(nu), np.array(v_c))
    wrench_ref = thruster_wrench(NUMPY, *args, LAYOUT, RHO)
    thrusts_ref = thruster_thrusts(NUMPY, *args, LAYOUT, RHO)
    wrench, thrusts = WRENCH_FUNCTION(*args)
    np.testing.assert_allclose(wrench.full().ravel(), wrench_ref, rtol=AGREE_RTOL, atol=AGREE_ATOL)
    np.testing.assert_allclose(thrusts.full().ravel(), thrusts_ref, rtol=AGREE_RTOL, atol=AGREE_ATOL)
    mixed_ref = thruster_wrench(NUMPY, *args, MIXED, RHO)
    np.testing.assert_allclose(
        MIXED_FUNCTION(*args).full().ravel(), mixed_ref, rtol=AGREE_RTOL, atol=AGREE_ATOL
    )


def test_casadi_jacobian_matches_finite_differences() -> None:
    """d(wrench)/d(nu) from CasADi equals central differences of NumPy (PWMs away from the dead zone)."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        pwm = rng.choice([-1.0, 1.0], 8) * rng.uniform(60.0, 400.0, 8) + 1500.0
        nu = rng.uniform(-1.0, 1.0, 6)
        v_c = rng.uniform(-0.3, 0.3, 3)
        jac = WRENCH_JACOBIAN(pwm, nu, v_c).full()
        fd = np.zeros((6, 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = FD_STEP
            fd[:, k] = (
                thruster_wrench(NUMPY, pwm, nu + e, v_c, LAYOUT, RHO)
                - thruster_wrench(NUMPY, pwm, nu - e, v_c, LAYOUT, RHO)
            ) / (2.0 * FD_STEP)
        np.testing.assert_allclose(jac, fd, atol=FD_ATOL)


_w = ca.SX.sym("w")
_V = ca.SX.sym("V")
_u = ca.SX.sym("u")
_MOTOR = DcMotorParams()
MOTOR_FUNCTION = ca.Function("motor", [_w, _V, _u], [motor_rhs(CASADI, _w, _V, _u, _MOTOR)])
LAG_FUNCTION = ca.Function("lag", [_w, _V], [thrust_lag_rhs(CASADI, _w, _V, 0.05)])
_a = ca.SX.sym("a")
_b = ca.SX.sym("b")
DIRECTION_FUNCTION = ca.Function("dir", [_a, _b], [direction_from_angles(CASADI, _a, _b)])


@SETTINGS
@given(w=st.floats(-450.0, 450.0), V=st.floats(-16.0, 16.0), u_a=speeds)
def test_actuator_dynamics_numpy_equals_casadi(w: float, V: float, u_a: float) -> None:
    """DC motor right-hand side and thrust lag agree across backends."""
    assert float(MOTOR_FUNCTION(w, V, u_a)) == pytest.approx(
        float(motor_rhs(NUMPY, w, V, u_a, _MOTOR)), rel=AGREE_RTOL, abs=1e-9
    )
    assert float(LAG_FUNCTION(w, V)) == pytest.approx(
        float(thrust_lag_rhs(NUMPY, w, V, 0.05)), rel=AGREE_RTOL, abs=AGREE_ATOL
    )


@SETTINGS
@given(a=st.floats(-1.5, 1.5), b=st.floats(-3.1, 3.1))
def test_direction_numpy_equals_casadi(a: float, b: float) -> None:
    """Thrust axis from elevation and azimuth agrees across backends and has unit length."""
    got = DIRECTION_FUNCTION(a, b).full().ravel()
    np.testing.assert_allclose(got, direction_from_angles(NUMPY, a, b), rtol=AGREE_RTOL, atol=AGREE_ATOL)
    assert np.linalg.norm(got) == pytest.approx(1.0, rel=1e-14)
