"""The split of the thrust chain at the state (decision 026): the PWM-only command part and the inflow rest.

References: the propeller law of spec 03, ``tau = T_|w|w |w| w + T_|w|u |w| u_a``, is affine in the inflow
``u_a`` with a slope ``T_|w|u |w|`` fixed by the PWM alone (times the reverse ratio where the shaft turns
backwards); the static map (P2) and the power law do not depend on the inflow at all. The command part must
carry exactly these PWM-only factors, in both backends.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from murkit.backend import CASADI, NUMPY
from murkit.propulsion import (
    PropellerMap,
    StaticPwmMap,
    commands_size,
    standard_layout,
    thrust,
    thrust_coefficients,
    thrust_command,
    thruster_commands,
    thruster_thrusts,
    thrusts_from_commands,
)
from murkit.propulsion.power_law import PowerLawMap

RHO = 1000.0
PWM = np.array([1100.0, 1300.0, 1480.0, 1500.0, 1526.0, 1700.0, 1900.0])


def test_propeller_thrust_is_affine_in_inflow_with_the_pwm_only_slope():
    """``tau(u_a) - tau(0) = s T_|w|u |w| u_a`` with ``s`` the reverse ratio for ``w < 0`` (spec 03, 07)."""
    model = PropellerMap(reverse_ratio=0.7)
    omega, quadratic, loss = thrust_command(NUMPY, PWM, model, RHO)
    _, T_u = thrust_coefficients(model, RHO)
    assert np.allclose(loss, T_u * np.abs(omega), rtol=1e-15, atol=0)
    scale = np.where(omega < 0.0, 0.7, 1.0)
    for u_a in (-0.4, 0.3, 1.1):
        delta = thrust(NUMPY, PWM, np.full(PWM.size, u_a), model, RHO) - thrust(
            NUMPY, PWM, 0.0 * PWM, model, RHO
        )
        assert np.allclose(delta, scale * loss * u_a, rtol=1e-12, atol=1e-12)
    assert np.allclose(thrust(NUMPY, PWM, 0.0 * PWM, model, RHO), scale * quadratic, rtol=1e-15, atol=0)
    assert np.all(omega[np.abs(PWM - 1500.0) <= 25.0] == 0.0)  # the closed dead zone: no shaft speed


@pytest.mark.parametrize("model", [StaticPwmMap(), PowerLawMap()], ids=["static", "power-law"])
def test_inflow_free_maps_are_all_command(model):
    """The static and power-law maps: the command part is the thrust itself, whatever the inflow."""
    (cmd,) = thrust_command(NUMPY, PWM, model, RHO)
    for u_a in (0.0, 0.8):
        assert np.array_equal(thrust(NUMPY, PWM, np.full(PWM.size, u_a), model, RHO), cmd)


def test_layout_commands_agree_between_backends_and_with_the_whole_chain():
    """A layout of two models: CasADi and NumPy give the same commands and thrusts, and the thrusts equal
    each thruster's own :func:`thrust` at its inflow."""
    layout = standard_layout(PropellerMap(reverse_ratio=0.7))
    layout = (dataclasses.replace(layout[0], model=StaticPwmMap()), *layout[1:])
    pwm, nu, vc = PWM[:6], np.array([0.4, -0.1, 0.2, 0.05, -0.1, 0.3]), np.array([0.1, 0.0, -0.05])
    c_np = thruster_commands(NUMPY, pwm, layout, RHO)
    assert c_np.shape == (commands_size(layout),) == (1 + 3 * 5,)
    c_ca = np.array(ca.evalf(thruster_commands(CASADI, ca.DM(pwm), layout, RHO))).ravel()
    assert np.allclose(c_ca, c_np, rtol=1e-15, atol=0)
    got = thrusts_from_commands(NUMPY, c_np, nu, vc, layout)
    assert np.array_equal(got, thruster_thrusts(NUMPY, pwm, nu, vc, layout, RHO))
    u_a = [float(th.direction @ (nu[:3] - vc + np.cross(nu[3:], th.position))) for th in layout]
    each = [float(thrust(NUMPY, pwm[j], u_a[j], th.model, RHO)) for j, th in enumerate(layout)]
    assert np.allclose(got, each, rtol=1e-13, atol=1e-13)
