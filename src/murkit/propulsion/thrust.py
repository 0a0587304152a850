"""Static thrust of one thruster: dead zone, PWM -> shaft speed, propeller law with thrust loss (spec 03, P6).

The chain of spec 03, "Propulsion chain"::

    PWM ──ESC──> shaft speed omega ──propeller, inflow u_a──> thrust tau

Every physics function takes the backend ``ops`` first (:mod:`murkit.backend`) and is elementwise, so it
accepts a scalar or a vector of PWMs (NumPy 1-D array or CasADi column) and builds a CasADi graph from
symbols. Piecewise parts use ``ops.where``; no branch ever raises a negative number to a fractional power (the
argument is clipped first), so NumPy never warns and CasADi Jacobians stay finite away from the dead-zone
edge.

Conventions
-----------
* PWM in microseconds (the ``_us`` suffix), shaft speed in rad/s, RPM only at the map's edge (``_rpm``).
* **Dead zone is closed**: ``|PWM - neutral| <= dead_zone_us`` gives exactly zero thrust (spec 03: "nothing
  within 1500 +- 25 us"; the RPM map is stated "for PWM > 1525"). The smallest thrust outside it is the *edge
  thrust* (a finite jump: ``rpm_c`` = 300 RPM on the T200, or ``K_L dz + K_Q dz^2`` for the static map).
* **Reverse asymmetry**: where the thruster turns backwards (``omega < 0`` or ``dPWM < 0``) the thrust is
  multiplied by the model's ``reverse_ratio`` (T200: about 0.7; the dataclass default 1.0 is symmetric).
* The inverse map (:func:`pwm_from_thrust`) is NumPy only: allocation is a numerical procedure, not a model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.propulsion.params import PropellerMap, StaticPwmMap
from murkit.propulsion.power_law import (
    PowerLawMap,
    power_law_thrust,
    pwm_from_power_law_thrust,
    voltage_note,
)

RAD_S_PER_RPM = 2.0 * math.pi / 60.0
"""Conversion factor: one revolution per minute in rad/s."""

ThrustModel = PropellerMap | StaticPwmMap | PowerLawMap
"""A thrust model: :mod:`murkit.propulsion.params` (the source's laws) or :mod:`murkit.propulsion.power_law`."""
TABLE_PWM_US: tuple[float, float, float] = (1100.0, 1900.0, 4.0)
"""First, last and step PWM of :func:`thrust_map_table`, us (the grid of the manufacturer's tables)."""


def rad_s_from_rpm(rpm: Array) -> Array:
    """Shaft speed in rad/s from revolutions per minute (``omega = 2 pi RPM / 60``).

    Parameters
    ----------
    rpm : scalar or (n,) array
        Shaft speed, RPM (signed).

    Returns
    -------
    scalar or (n,) array
        Shaft speed, rad/s.
    """
    return rpm * RAD_S_PER_RPM


def rpm_from_rad_s(omega: Array) -> Array:
    """Revolutions per minute from a shaft speed in rad/s (inverse of :func:`rad_s_from_rpm`).

    Parameters
    ----------
    omega : scalar or (n,) array
        Shaft speed, rad/s (signed).

    Returns
    -------
    scalar or (n,) array
        Shaft speed, RPM.
    """
    return omega / RAD_S_PER_RPM


def in_dead_zone(ops: Ops, pwm_us: Array, model: PropellerMap | StaticPwmMap) -> Array:
    """Whether a PWM lies in the closed dead zone ``|PWM - neutral| <= dead_zone_us`` (spec 03, P6).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : PropellerMap or StaticPwmMap
        Supplies ``neutral_us`` and ``dead_zone_us``.

    Returns
    -------
    scalar or (n,) boolean (NumPy) / 0-1 expression (CasADi)
    """
    return ops.fabs(pwm_us - model.neutral_us) <= model.dead_zone_us


def dead_zone(ops: Ops, pwm_us: Array, model: PropellerMap | StaticPwmMap) -> Array:
    """PWM offset ``dPWM = PWM - neutral`` outside the dead zone, exactly zero inside it (spec 03, P6).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : PropellerMap or StaticPwmMap
        Supplies ``neutral_us`` and ``dead_zone_us``.

    Returns
    -------
    scalar or (n,) array
        ``dPWM``, us (signed; 0 for ``|dPWM| <= dead_zone_us``).
    """
    d = pwm_us - model.neutral_us
    return ops.where(ops.fabs(d) > model.dead_zone_us, d, 0.0)


def reverse_asymmetry(ops: Ops, tau: Array, signal: Array, reverse_ratio: float) -> Array:
    """Scale a thrust by ``reverse_ratio`` where the thruster runs backwards (``signal < 0``) (spec 07).

    Parameters
    ----------
    ops : backend
    tau : scalar or (n,) array
        Symmetric thrust, N.
    signal : scalar or (n,) array
        Quantity whose sign says forward or reverse (shaft speed or PWM offset).
    reverse_ratio : float
        Reverse thrust as a fraction of forward thrust at the same magnitude of ``signal``.

    Returns
    -------
    scalar or (n,) array
        Thrust, N.
    """
    return ops.where(signal < 0.0, reverse_ratio * tau, tau)


def rpm_from_pwm(ops: Ops, pwm_us: Array, model: PropellerMap) -> Array:
    """Map PWM to RPM: ``RPM = a (PWM - 1525)^b + c`` forward, mirrored in reverse, 0 in the dead zone (P6).

    With ``e = |PWM - neutral| - dead_zone_us`` the map is ``sign(PWM - neutral) (a e^b + c)`` for ``e > 0``
    and 0 otherwise (table P6: a = 194.52, b = 0.4924, c = 299.98 for the T200; the ESC holds the RPM
    regardless of inflow, spec 03).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : PropellerMap
        Map coefficients ``rpm_a``, ``rpm_b``, ``rpm_c`` and the dead zone.

    Returns
    -------
    scalar or (n,) array
        Shaft speed, RPM (signed: negative in reverse).
    """
    d = pwm_us - model.neutral_us
    excess = ops.fabs(d) - model.dead_zone_us
    excess_pos = ops.where(excess > 0.0, excess, 0.0)
    magnitude = model.rpm_a * ops.power(excess_pos, model.rpm_b) + model.rpm_c
    return ops.where(excess > 0.0, ops.sign(d) * magnitude, 0.0)


def shaft_speed_from_pwm(ops: Ops, pwm_us: Array, model: PropellerMap) -> Array:
    """Shaft speed ``omega`` in rad/s from PWM: :func:`rpm_from_pwm` converted to rad/s (spec 03).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : PropellerMap
        ESC map and dead zone.

    Returns
    -------
    scalar or (n,) array
        Shaft speed, rad/s (signed).
    """
    return rad_s_from_rpm(rpm_from_pwm(ops, pwm_us, model))


def thrust_coefficients(model: PropellerMap, rho: float) -> tuple[float, float]:
    """Coefficients of the propeller law from the line ``K_T = alpha0 + alpha1 J`` (spec 03).

    ``T_|w|w = alpha0 rho D^4 / (4 pi^2)`` and ``T_|w|u = alpha1 rho D^3 / (2 pi)``; with
    ``J = 2 pi u_a / (omega D)`` these make ``tau_p = T_|w|w |w| w + T_|w|u |w| u_a`` equal to
    ``K_T rho D^4 |w| w / (4 pi^2)``, i.e. ``K_T = 4 pi^2 tau_p / (rho |w| w D^4)`` (omega in rad/s).

    Parameters
    ----------
    model : PropellerMap
        ``kt_alpha0``, ``kt_alpha1`` and ``diameter`` D (m).
    rho : float
        Water density, kg/m^3.

    Returns
    -------
    T_absw_w : float
        Quadratic coefficient, N s^2 / rad^2 (> 0).
    T_absw_u : float
        Thrust-loss coefficient, N s^2 / (rad m) (negative for alpha1 < 0: thrust drops as inflow grows).
    """
    D = model.diameter
    T_absw_w = model.kt_alpha0 * rho * D**4 / (4.0 * math.pi**2)
    T_absw_u = model.kt_alpha1 * rho * D**3 / (2.0 * math.pi)
    return T_absw_w, T_absw_u


def propeller_thrust(ops: Ops, omega: Array, u_a: Array, model: PropellerMap, rho: float) -> Array:
    """Propeller thrust with thrust loss, ``tau_p = T_|w|w |w| w + T_|w|u |w| u_a`` (spec 03, lift theory).

    Coefficients from :func:`thrust_coefficients`; the reverse ratio applies where ``omega < 0``. The law is
    used as stated, without clamping: for advance ratios beyond ``J = -alpha0/alpha1`` (T200: 1.2) it changes
    sign.

    Parameters
    ----------
    ops : backend
    omega : scalar or (n,) array
        Shaft speed, rad/s (signed).
    u_a : scalar or (n,) array
        Inflow speed along the thruster axis, m/s (positive when the thruster advances along its axis).
    model : PropellerMap
        Thrust-coefficient line, diameter and reverse ratio.
    rho : float
        Water density, kg/m^3.

    Returns
    -------
    scalar or (n,) array
        Thrust along the thruster axis, N.
    """
    quadratic, loss = propeller_factors(ops, omega, model, rho)
    return _propeller_from_factors(ops, omega, quadratic, loss, u_a, model)


def propeller_factors(ops: Ops, omega: Array, model: PropellerMap, rho: float) -> tuple[Array, Array]:
    """The inflow-free factors of :func:`propeller_thrust`: ``(T_|w|w |w| w, T_|w|u |w|)``.

    ``tau_p = T_|w|w |w| w + T_|w|u |w| u_a`` is affine in the inflow ``u_a`` with these two coefficients,
    which depend on the shaft speed alone (hence on the PWM alone: :func:`thrust_command`).

    Parameters
    ----------
    ops : backend
    omega : scalar or (n,) array
        Shaft speed, rad/s (signed).
    model : PropellerMap
        Thrust-coefficient line and diameter.
    rho : float
        Water density, kg/m^3.

    Returns
    -------
    quadratic : scalar or (n,) array
        ``T_|w|w |w| w``, N.
    loss : scalar or (n,) array
        ``T_|w|u |w|``, N s/m (thrust per m/s of inflow).
    """
    T_absw_w, T_absw_u = thrust_coefficients(model, rho)
    abs_w = ops.fabs(omega)
    return T_absw_w * abs_w * omega, T_absw_u * abs_w


def _propeller_from_factors(
    ops: Ops, omega: Array, quadratic: Array, loss: Array, u_a: Array, model: PropellerMap
) -> Array:
    """``tau_p = quadratic + loss u_a``, the reverse ratio where ``omega < 0`` (:func:`propeller_thrust`), N."""
    tau = quadratic + loss * u_a
    return reverse_asymmetry(ops, tau, omega, model.reverse_ratio)


def bollard_thrust(ops: Ops, omega: Array, model: PropellerMap, rho: float) -> Array:
    """Bollard-pull static map ``tau = K_T rho D^4 |n| n`` with ``K_T = alpha0`` (spec 03, no inflow).

    The spec writes this map as ``K_T rho D^4 |omega| omega``; with ``K_T`` defined by ``K_T = 4 pi^2 tau /
    (rho |omega| omega D^4)`` (omega in rad/s) that only holds for the shaft speed in revolutions per second,
    ``n = omega / (2 pi)``, which is what this function uses. It equals :func:`propeller_thrust` at ``u_a =
    0`` (T200 at 1900 us: about 41 N; with omega in rad/s it would be 4 pi^2 times that).

    Parameters
    ----------
    ops : backend
    omega : scalar or (n,) array
        Shaft speed, rad/s (signed).
    model : PropellerMap
        ``kt_alpha0``, diameter and reverse ratio.
    rho : float
        Water density, kg/m^3.

    Returns
    -------
    scalar or (n,) array
        Thrust, N.
    """
    n_rev_s = omega / (2.0 * math.pi)
    tau = model.kt_alpha0 * rho * model.diameter**4 * ops.fabs(n_rev_s) * n_rev_s
    return reverse_asymmetry(ops, tau, omega, model.reverse_ratio)


def static_pwm_thrust(ops: Ops, pwm_us: Array, model: StaticPwmMap) -> Array:
    """Map PWM to thrust directly: ``tau = K_L dPWM + K_Q |dPWM| dPWM`` outside the dead zone (spec 03, P2).

    ``dPWM = PWM - neutral`` (not measured from the dead-zone edge); hull-mounted T200 on the sphere modules:
    K_L = 3.123e-2 N/us, K_Q = 2.52e-4 N/us^2. The reverse ratio applies where ``dPWM < 0``. Inflow is not
    part of this fit.

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : StaticPwmMap
        ``K_L``, ``K_Q``, dead zone, neutral and reverse ratio.

    Returns
    -------
    scalar or (n,) array
        Thrust, N.
    """
    d = dead_zone(ops, pwm_us, model)
    tau = model.K_L * d + model.K_Q * ops.fabs(d) * d
    return reverse_asymmetry(ops, tau, d, model.reverse_ratio)


def thrust(
    ops: Ops,
    pwm_us: Array,
    u_a: Array,
    model: ThrustModel,
    rho: float,
    voltage_V: Array | float | None = None,
) -> Array:
    """Compute the static thrust of one thruster model from PWM and axial inflow (spec 03, whole chain).

    :class:`PropellerMap`: PWM -> RPM (:func:`rpm_from_pwm`) -> rad/s -> :func:`propeller_thrust` with thrust
    loss from ``u_a``. :class:`StaticPwmMap`: :func:`static_pwm_thrust` (``u_a`` and ``rho`` unused: the map
    was fitted at bollard pull in the tank's water). :class:`PowerLawMap`:
    :func:`murkit.propulsion.power_law.power_law_thrust` at the supply voltage (``u_a``, ``rho`` unused; the
    other two models have no voltage dependence and ignore ``voltage_V``). All are exactly zero in the dead
    zone.

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    u_a : scalar or (n,) array
        Inflow speed along the thruster axis, m/s.
    model : PropellerMap or StaticPwmMap
        Thrust model.
    rho : float
        Water density, kg/m^3.
    voltage_V : float or CasADi scalar, optional
        Supply voltage, V (:class:`PowerLawMap` only; default its nominal voltage; a symbol where the
        voltage is an input of the compiled step).

    Returns
    -------
    scalar or (n,) array
        Thrust along the thruster axis, N.
    """
    return thrust_from_command(ops, thrust_command(ops, pwm_us, model, rho, voltage_V), u_a, model)


def command_size(model: ThrustModel) -> int:
    """Number of entries of :func:`thrust_command` per thruster of a model (3 propeller, 1 the others)."""
    return 3 if isinstance(model, PropellerMap) else 1


def thrust_command(
    ops: Ops, pwm_us: Array, model: ThrustModel, rho: float, voltage_V: Array | float | None = None
) -> tuple[Array, ...]:
    """The part of :func:`thrust` that depends on the command alone, not on the state (decision 026).

    The PWM and the supply voltage are held over a simulation step, so this part is evaluated once per step
    where the inflow-dependent rest (:func:`thrust_from_command`) is evaluated at every integrator stage.
    :class:`PropellerMap`: the shaft speed of the ESC map (:func:`shaft_speed_from_pwm`, with its power law)
    and the two factors of :func:`propeller_factors`; :class:`StaticPwmMap` and :class:`PowerLawMap`: the
    thrust itself (inflow does not enter these fits).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : ThrustModel
    rho : float
        Water density, kg/m^3.
    voltage_V : float or CasADi scalar, optional
        Supply voltage, V (:class:`PowerLawMap` only).

    Returns
    -------
    tuple of :func:`command_size` scalars or (n,) arrays
        ``(omega (rad/s), T_|w|w |w| w (N), T_|w|u |w| (N s/m))`` or ``(thrust (N),)``.
    """
    if isinstance(model, PropellerMap):
        omega = shaft_speed_from_pwm(ops, pwm_us, model)
        return (omega, *propeller_factors(ops, omega, model, rho))
    if isinstance(model, StaticPwmMap):
        return (static_pwm_thrust(ops, pwm_us, model),)
    if isinstance(model, PowerLawMap):
        return (power_law_thrust(ops, pwm_us, model, voltage_V),)
    raise TypeError(f"unknown thrust model {type(model).__name__}")


def thrust_from_command(ops: Ops, command: Sequence[Array], u_a: Array, model: ThrustModel) -> Array:
    """The thrust from :func:`thrust_command` and the axial inflow (the rest of :func:`thrust`).

    Parameters
    ----------
    ops : backend
    command : sequence of scalars or (n,) arrays
        What :func:`thrust_command` returns for ``model``.
    u_a : scalar or (n,) array
        Inflow speed along the thruster axis, m/s.
    model : ThrustModel

    Returns
    -------
    scalar or (n,) array
        Thrust along the thruster axis, N.
    """
    if isinstance(model, PropellerMap):
        omega, quadratic, loss = command
        return _propeller_from_factors(ops, omega, quadratic, loss, u_a, model)
    if isinstance(model, (StaticPwmMap, PowerLawMap)):
        return command[0]
    raise TypeError(f"unknown thrust model {type(model).__name__}")


def _edge_pwm(model: ThrustModel, sign: np.ndarray, voltage_V: float | None = None) -> np.ndarray:
    """First representable PWM outside the closed dead zone on the side of ``sign`` (+1 or -1), us."""
    if isinstance(model, PowerLawMap):
        dv = model.clamped_voltage(voltage_V) - model.nominal_voltage_V
        up = max(model.law("forward").at(dv)[1], 0.0)
        down = max(model.law("reverse").at(dv)[1], 0.0)
    else:
        up = down = model.dead_zone_us
    hi = np.nextafter(model.neutral_us + up, np.inf)
    lo = np.nextafter(model.neutral_us - down, -np.inf)
    edge: np.ndarray = np.asarray(np.where(sign > 0.0, hi, lo), dtype=float)
    return edge


def dead_zone_edge_thrust(
    model: ThrustModel, rho: float, voltage_V: float | None = None
) -> tuple[float, float]:
    """Smallest nonzero thrusts of a model: the thrust just outside each side of the dead zone (NumPy).

    Thrusts strictly between these and zero cannot be produced (the map jumps at the dead-zone edge; T200 with
    the P6 maps: 300 RPM, about 0.24 N; static map P2: ``K_L dz + K_Q dz^2`` = 0.94 N).

    Parameters
    ----------
    model : PropellerMap or StaticPwmMap
        Thrust model.
    rho : float
        Water density, kg/m^3.
    voltage_V : float, optional
        Supply voltage, V (:class:`PowerLawMap` only).

    Returns
    -------
    reverse, forward : float
        Edge thrust below (<= 0) and above (>= 0) the dead zone at zero inflow, N.
    """
    edges = _edge_pwm(model, np.array([-1.0, 1.0]), voltage_V)
    values = thrust(NUMPY, edges, np.zeros(2), model, rho, voltage_V)
    return float(values[0]), float(values[1])


def pwm_from_thrust(tau: Array, model: ThrustModel, rho: float, voltage_V: float | None = None) -> np.ndarray:
    """Invert the static map at zero inflow: the PWM that produces a thrust (NumPy; spec 03, allocation).

    Exact inverse of :func:`thrust` with ``u_a = 0`` outside the dead zone (closed-form: the quadratic of the
    static map in its cancellation-free form ``|d| = 2 x / (K_L + sqrt(K_L^2 + 4 K_Q x))``; for the propeller
    map ``|omega| = sqrt(|tau| / T_|w|w)`` then ``PWM - 1525 = ((RPM - c) / a)^(1/b)``), with the reverse
    ratio undone for negative thrust. A thrust of exactly 0 gives the neutral PWM. A nonzero thrust smaller
    than the edge thrust cannot be produced; it maps to the first PWM just outside the dead zone
    (``nextafter`` of the edge), which produces the edge thrust. PWM limits are not applied here.

    Parameters
    ----------
    tau : scalar or (n,) array
        Wanted thrust, N.
    model : PropellerMap or StaticPwmMap
        Thrust model.
    rho : float
        Water density, kg/m^3 (used by :class:`PropellerMap` only).
    voltage_V : float, optional
        Supply voltage, V (:class:`PowerLawMap` only: its own inverse,
        :func:`murkit.propulsion.power_law.pwm_from_power_law_thrust`).

    Returns
    -------
    (n,) or 0-d array
        PWM, us.
    """
    if isinstance(model, PowerLawMap):
        return pwm_from_power_law_thrust(np.asarray(tau, dtype=float), model, voltage_V)
    tau_arr = np.asarray(tau, dtype=float)
    sign = np.sign(tau_arr)
    ratio = np.where(tau_arr < 0.0, model.reverse_ratio, 1.0)
    x = np.abs(tau_arr) / ratio
    if isinstance(model, PropellerMap):
        T_absw_w, _ = thrust_coefficients(model, rho)
        rpm = rpm_from_rad_s(np.sqrt(x / T_absw_w))
        above = np.maximum(rpm - model.rpm_c, 0.0) / model.rpm_a
        offset = model.dead_zone_us + np.power(above, 1.0 / model.rpm_b)
    elif isinstance(model, StaticPwmMap):
        with np.errstate(invalid="ignore", divide="ignore"):  # 0/0 only where tau == 0 (replaced below)
            offset = 2.0 * x / (model.K_L + np.sqrt(model.K_L**2 + 4.0 * model.K_Q * x))
    else:
        raise TypeError(f"unknown thrust model {type(model).__name__}")
    pwm = model.neutral_us + sign * offset
    edge = _edge_pwm(model, sign)
    pwm = np.where(sign > 0.0, np.maximum(pwm, edge), np.minimum(pwm, edge))
    result: np.ndarray = np.where(sign == 0.0, model.neutral_us, pwm)
    return result


def thrust_map_table(
    model: ThrustModel, *, voltage_V: float | None = None, rho: float = 1000.0
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Tabulate a thrust map at bollard pull: ``pwm_us -> thrust_N`` for 1100..1900 us in 4 us steps.

    The grid of the manufacturer's tables (:data:`TABLE_PWM_US`), at zero inflow.

    Parameters
    ----------
    model : ThrustModel
    voltage_V : float, optional
        Supply voltage, V (a :class:`PowerLawMap` is evaluated there, clamped to its fitted range; the other
        models have no voltage dependence).
    rho : float
        Water density, kg/m^3 (:class:`PropellerMap` only).

    Returns
    -------
    pwm_us : (201,) array
        PWM, us.
    thrust_N : (201,) array
        Thrust, N.
    note : str or None
        :func:`murkit.propulsion.power_law.voltage_note`: why the table is not at ``voltage_V`` as asked.
    """
    first, last, step = TABLE_PWM_US
    pwm = first + step * np.arange(round((last - first) / step) + 1)
    values = np.asarray(thrust(NUMPY, pwm, np.zeros(pwm.size), model, rho, voltage_V), dtype=float)
    return pwm, values, voltage_note(model, voltage_V)
