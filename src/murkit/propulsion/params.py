"""Frozen parameter sets of one thruster: where it sits, where it points, and how PWM becomes thrust.

Two thrust models (spec 03, table P6): the T200 propeller chain (:class:`PropellerMap`: dead zone, PWM -> RPM
map, ``K_T = alpha0 + alpha1 J`` with thrust loss from inflow) and the static PWM map fitted on a hull-mounted
thruster (:class:`StaticPwmMap`: ``tau = K_L dPWM + K_Q |dPWM| dPWM``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from murkit.errors import ParameterError
from murkit.propulsion.power_law import PowerLawMap


@dataclass(frozen=True, kw_only=True, slots=True)
class PropellerMap:
    """T200-class propeller chain (spec 03; table P6 defaults).

    Attributes
    ----------
    dead_zone_us : float
        Half width of the dead zone around the neutral PWM, us (25: nothing happens within 1500 +- 25 us).
    neutral_us : float
        Neutral PWM, us.
    rpm_a, rpm_b, rpm_c : float
        ``RPM = a (PWM - (neutral + dead_zone))^b + c`` forward, mirrored in reverse.
    kt_alpha0, kt_alpha1 : float
        Thrust coefficient ``K_T = alpha0 + alpha1 J`` (alpha1 < 0: thrust falls as inflow grows).
    diameter : float
        Propeller diameter D, m.
    reverse_ratio : float
        Reverse thrust as a fraction of forward thrust at the same |PWM offset| (T200: about 0.7).
    time_constant : float
        First-order lag of the thrust, s (0: static, the default, because spin-up is fast).
    """

    dead_zone_us: float = 25.0
    neutral_us: float = 1500.0
    rpm_a: float = 194.52
    rpm_b: float = 0.4924
    rpm_c: float = 299.98
    kt_alpha0: float = 0.289
    kt_alpha1: float = -0.24
    diameter: float = 0.076
    reverse_ratio: float = 1.0
    time_constant: float = 0.0

    def __post_init__(self) -> None:
        for key in ("dead_zone_us", "rpm_a", "rpm_b", "diameter", "kt_alpha0"):
            if not getattr(self, key) > 0.0:
                raise ParameterError(f"'{key}' must be positive", key=key)
        if not 0.0 < self.reverse_ratio <= 1.5:
            raise ParameterError("'reverse_ratio' must be in (0, 1.5]", key="reverse_ratio")
        if self.time_constant < 0.0:
            raise ParameterError("'time_constant' must be >= 0", key="time_constant")


@dataclass(frozen=True, kw_only=True, slots=True)
class StaticPwmMap:
    """Static thrust map fitted directly on PWM: ``tau = K_L dPWM + K_Q |dPWM| dPWM`` outside the dead zone.

    Attributes
    ----------
    K_L : float
        Linear coefficient, N/us.
    K_Q : float
        Quadratic coefficient, N/us^2.
    dead_zone_us, neutral_us : float
        As in :class:`PropellerMap`; ``dPWM = PWM - neutral``.
    reverse_ratio : float
        Reverse thrust fraction.
    time_constant : float
        First-order lag, s (0 = static).
    """

    K_L: float = 3.123e-2
    K_Q: float = 2.52e-4
    dead_zone_us: float = 25.0
    neutral_us: float = 1500.0
    reverse_ratio: float = 1.0
    time_constant: float = 0.0

    def __post_init__(self) -> None:
        if self.K_L < 0.0 or self.K_Q < 0.0 or self.K_L + self.K_Q <= 0.0:
            raise ParameterError("'K_L' and 'K_Q' must be >= 0 and not both zero", key="K_L")
        if self.dead_zone_us < 0.0:
            raise ParameterError("'dead_zone_us' must be >= 0", key="dead_zone_us")
        if not 0.0 < self.reverse_ratio <= 1.5:
            raise ParameterError("'reverse_ratio' must be in (0, 1.5]", key="reverse_ratio")
        if self.time_constant < 0.0:
            raise ParameterError("'time_constant' must be >= 0", key="time_constant")


@dataclass(frozen=True, kw_only=True, slots=True)
class ThrusterParams:
    """One thruster of a module.

    Attributes
    ----------
    name : str
        Label (e.g. ``"t1"``); column ``<module>.pwm<k>`` uses the 1-based index k in the module's list.
    position : (3,) array
        Thruster position ``p_j`` in {b} (relative to the CoM), m.
    direction : (3,) array
        Unit thrust axis ``t_j`` in {b}: positive thrust pushes the body along it. A negative entry pattern
        encodes propeller handedness; it is kept as given (normalised to unit length).
    model : PropellerMap, StaticPwmMap or PowerLawMap
        How PWM becomes thrust.
    pwm_min_us, pwm_max_us : float
        Saturation of the command, us.
    """

    name: str
    position: np.ndarray
    direction: np.ndarray
    model: PropellerMap | StaticPwmMap | PowerLawMap = field(default_factory=PropellerMap)
    pwm_min_us: float = 1100.0
    pwm_max_us: float = 1900.0

    def __post_init__(self) -> None:
        pos = np.array(self.position, dtype=float).reshape(-1)
        d = np.array(self.direction, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ParameterError(
                f"thruster '{self.name}': 'position' must be 3 finite numbers", key="position"
            )
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
            raise ParameterError(
                f"thruster '{self.name}': 'direction' must be 3 finite numbers, not all zero", key="direction"
            )
        d = d / np.linalg.norm(d)
        pos.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "direction", d)
        if not self.pwm_min_us < self.pwm_max_us:
            raise ParameterError(f"thruster '{self.name}': pwm_min_us must be < pwm_max_us", key="pwm_min_us")

    @staticmethod
    def direction_from_angles(elevation: float, azimuth: float) -> np.ndarray:
        """Compute ``t = [cos a cos b, -cos a sin b, sin a]`` from elevation, azimuth in rad (spec 03)."""
        return np.array(
            [np.cos(elevation) * np.cos(azimuth), -np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
        )


def pwm_limits(thrusters: Sequence[ThrusterParams]) -> tuple[np.ndarray, np.ndarray]:
    """The PWM ranges of thrusters as arrays ``(pwm_min_us, pwm_max_us)``, each (n,), us.

    Parameters
    ----------
    thrusters : sequence of ThrusterParams

    Returns
    -------
    tuple of (n,) arrays
    """
    return (
        np.array([t.pwm_min_us for t in thrusters], dtype=float),
        np.array([t.pwm_max_us for t in thrusters], dtype=float),
    )


def pwm_range_text(thrusters: Sequence[ThrusterParams]) -> str:
    """The PWM ranges of a module's thrusters for messages: ``"1100..1900 us"`` when they agree, else per name.

    Parameters
    ----------
    thrusters : sequence of ThrusterParams

    Returns
    -------
    str
    """
    ranges = [(t.pwm_min_us, t.pwm_max_us) for t in thrusters]
    if len(set(ranges)) == 1:
        lo, hi = ranges[0]
        return f"{lo:g}..{hi:g} us"
    return ", ".join(f"{t.name} {t.pwm_min_us:g}..{t.pwm_max_us:g} us" for t in thrusters)
