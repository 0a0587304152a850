"""Optional actuator dynamics as explicit states: a first-order thrust lag and a DC motor model (spec 03).

Both are off by default (spin-up is fast, spec 03): the static chain of :mod:`murkit.propulsion.thrust` is the
default. When used, the simulator carries the extra state (one thrust or one shaft speed per thruster) and
integrates the right-hand sides below; nothing here integrates or clamps.

DC motor model (spec 03, "Motor dynamics"; the brushless motor treated as DC)::

    J_m omega_dot = k_q (V - k_t omega) / R_m - k_f omega - Q_p(omega, u_a)
    Q_p = Q_|w|w |omega| omega - Q_wu omega u_a,        k_i k_t = 1

With ``u_a = 0`` the load torque is the spec's ``Q_|w|w |omega| omega``; the inflow term is the spec's
propeller torque ``Q_p`` (torque loss in forward flow, as the thrust loss of
:func:`~murkit.propulsion.thrust.propeller_thrust`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from murkit.backend import Array, Ops
from murkit.errors import ParameterError


def thrust_lag_rhs(ops: Ops, thrust: Array, thrust_static: Array, time_constant: float) -> Array:
    """First-order thrust lag ``thrust_dot = (thrust_static - thrust) / time_constant`` (spec 03, habit 2).

    Parameters
    ----------
    ops : backend
        Unused (the expression is plain arithmetic); kept for the uniform signature.
    thrust : scalar or (n,) array
        Current thrust state, N.
    thrust_static : scalar or (n,) array
        Static thrust the lag tends to (e.g. :func:`~murkit.propulsion.thrust.thrust`), N.
    time_constant : float
        Lag time constant, s (> 0; ``time_constant = 0`` means "no lag": use the static thrust directly).

    Returns
    -------
    scalar or (n,) array
        ``thrust_dot``, N/s.
    """
    if not time_constant > 0.0:
        raise ParameterError(
            "'time_constant' must be > 0 for a thrust lag (0 means static thrust)", key="time_constant"
        )
    return (thrust_static - thrust) / time_constant


@dataclass(frozen=True, kw_only=True, slots=True)
class DcMotorParams:
    """Parameters of the DC motor model of spec 03. The defaults are **assumptions**, not measurements.

    The source gives the model but no values. The defaults describe a T200-like thruster at 16 V and were
    chosen so that the motor reproduces the measured P6 map's top speed: at V = 16 V and u_a = 0 the steady
    shaft speed is about 411 rad/s (3925 RPM; the P6 map gives 3906 RPM at 1900 us), drawing about 21 A, with
    a spin-up time constant of about 23 ms. Assumed values and their reasons:

    * ``k_t`` = 60 / (2 pi 400) V s/rad: speed constant ``k_i = 1 / k_t`` of 400 RPM/V (assumed motor rating).
    * ``k_q = k_t``: ideal motor in SI units (torque constant N m/A equals back-EMF constant V s/rad).
    * ``R_m`` = 0.3 ohm winding resistance; ``k_f`` = 1e-5 N m s/rad viscous friction (assumed).
    * ``J_m`` = 1e-4 kg m^2: rotor, propeller and entrained water (assumed).
    * ``Q_absw_w = K_Q0 rho D^5 / (4 pi^2)``, torque coefficient ``K_Q0`` = 0.045, rho = 1000, D = 0.076 m.
    * ``Q_wu = 0.03 rho D^4 / (2 pi)``: a torque-coefficient slope of -0.03 per unit advance ratio, by analogy
      with ``T_|w|u`` (assumed).

    Attributes
    ----------
    J_m : float
        Shaft inertia, kg m^2.
    k_q : float
        Torque constant, N m/A.
    k_t : float
        Back-EMF constant, V s/rad (``k_i = 1/k_t`` is the speed constant).
    R_m : float
        Winding resistance, ohm.
    k_f : float
        Viscous friction, N m s/rad (>= 0).
    Q_absw_w : float
        Quadratic propeller torque coefficient ``Q_|w|w``, N m s^2/rad^2 (>= 0).
    Q_wu : float
        Propeller torque loss coefficient ``Q_wu``, N m s^2/(rad m) (>= 0: torque drops with forward inflow).
    """

    J_m: float = 1.0e-4
    k_q: float = 60.0 / (2.0 * math.pi * 400.0)
    k_t: float = 60.0 / (2.0 * math.pi * 400.0)
    R_m: float = 0.3
    k_f: float = 1.0e-5
    Q_absw_w: float = 0.045 * 1000.0 * 0.076**5 / (4.0 * math.pi**2)
    Q_wu: float = 0.03 * 1000.0 * 0.076**4 / (2.0 * math.pi)

    def __post_init__(self) -> None:
        for key in ("J_m", "k_q", "k_t", "R_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"'{key}' must be a positive finite number, got {value}", key=key)
        for key in ("k_f", "Q_absw_w", "Q_wu"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"'{key}' must be a finite number >= 0, got {value}", key=key)

    @property
    def k_i(self) -> float:
        """Speed constant ``k_i = 1 / k_t`` in rad/(V s) (spec 03: ``k_i k_t = 1``)."""
        return 1.0 / self.k_t


def propeller_torque(ops: Ops, omega: Array, u_a: Array, motor: DcMotorParams) -> Array:
    """Propeller load torque ``Q_p = Q_|w|w |omega| omega - Q_wu omega u_a`` (spec 03).

    Parameters
    ----------
    ops : backend
    omega : scalar or (n,) array
        Shaft speed, rad/s.
    u_a : scalar or (n,) array
        Axial inflow speed, m/s.
    motor : DcMotorParams
        Torque coefficients.

    Returns
    -------
    scalar or (n,) array
        Load torque on the shaft, N m.
    """
    return motor.Q_absw_w * ops.fabs(omega) * omega - motor.Q_wu * omega * u_a


def motor_rhs(ops: Ops, omega: Array, voltage: Array, u_a: Array, motor: DcMotorParams) -> Array:
    """Shaft acceleration of the DC motor model (spec 03, "Motor dynamics").

    ``omega_dot = (k_q (V - k_t omega) / R_m - k_f omega - Q_p(omega, u_a)) / J_m`` with ``Q_p`` from
    :func:`propeller_torque` (the spec's ``Q_|w|w |omega| omega`` when ``u_a = 0``).

    Parameters
    ----------
    ops : backend
    omega : scalar or (n,) array
        Shaft speed state, rad/s.
    voltage : scalar or (n,) array
        Motor voltage V, volt.
    u_a : scalar or (n,) array
        Axial inflow speed, m/s.
    motor : DcMotorParams
        Motor and propeller-torque parameters.

    Returns
    -------
    scalar or (n,) array
        ``omega_dot``, rad/s^2.
    """
    drive = motor.k_q * (voltage - motor.k_t * omega) / motor.R_m
    return (drive - motor.k_f * omega - propeller_torque(ops, omega, u_a, motor)) / motor.J_m
