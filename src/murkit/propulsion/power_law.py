"""Asymmetric, voltage-dependent power-law thrust map of a T200-class thruster (issue 16; spec 03, P6).

Manufacturers' bollard tables (Blue Robotics "T200 Public Performance Data", 10-20 V) show what one
symmetric law cannot: reverse thrust about 0.75-0.79 of forward, dead-band edges that differ by direction,
and a shape that changes with the supply voltage. Per direction ``s`` (forward ``+``, reverse ``-``) with
``x = |PWM - neutral|`` (us) the map is

    tau = s k_s(V) (max(x - e_s(V), 0) / x_ref)^n_s(V),       x_ref = 100 us,

with ``k`` the thrust ``x_ref`` beyond the edge (N), ``e`` the dead-band edge (us from neutral) and ``n`` the
shape exponent. Each is a polynomial of degree <= 2 in ``dv = V - V_nom`` (``log k`` for the gain, so it
stays positive)::

    k(V) = gain exp(gain_per_V dv + gain_per_V2 dv^2)
    e(V) = edge + edge_per_V dv + edge_per_V2 dv^2
    n(V) = exponent + exponent_per_V dv + exponent_per_V2 dv^2

The supply voltage is clamped to the fitted range ``[voltage_min_V, voltage_max_V]`` (a polynomial is not
extrapolated); :func:`voltage_note` says when a voltage lies outside it. The same law with its own
coefficients gives the electrical current drawn (A, where the data had current; ``current_*`` fields, a
gain of 0 meaning "no current law"), and the electrical power ``P = V I``.

Like the static map of table P2 this is a bollard map: inflow (thrust loss) is not part of it. Where a fitted
edge is negative the law's origin lies inside neutral: the map then jumps by a small thrust at neutral
itself (exactly zero at ``x = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from murkit.backend import NUMPY, Array, Ops
from murkit.errors import ParameterError

REFERENCE_US = 100.0
"""Reference PWM excess ``x_ref`` of the gain, us (the gain is the thrust 100 us beyond the edge)."""
DIRECTIONS: tuple[str, str] = ("forward", "reverse")
"""The two directions, sign +1 and -1."""
_LAW_KEYS: tuple[str, ...] = (
    "gain",
    "gain_per_V",
    "gain_per_V2",
    "edge_us",
    "edge_per_V",
    "edge_per_V2",
    "exponent",
    "exponent_per_V",
    "exponent_per_V2",
)


@dataclass(frozen=True, kw_only=True, slots=True)
class PowerLaw:
    """One direction's law ``y = k(V) (max(x - e(V), 0) / x_ref)^n(V)`` (module docstring).

    Attributes
    ----------
    gain : float
        ``k`` at the nominal voltage (N for thrust, A for current); 0 only for an absent current law.
    gain_per_V, gain_per_V2 : float
        Coefficients of ``log k`` in ``dv`` (1/V, 1/V^2).
    edge_us, edge_per_V, edge_per_V2 : float
        Dead-band edge ``e`` from neutral, us, and its coefficients (us/V, us/V^2).
    exponent, exponent_per_V, exponent_per_V2 : float
        Shape exponent ``n`` and its coefficients (1/V, 1/V^2).
    """

    gain: float
    gain_per_V: float = 0.0
    gain_per_V2: float = 0.0
    edge_us: float = 25.0
    edge_per_V: float = 0.0
    edge_per_V2: float = 0.0
    exponent: float = 1.5
    exponent_per_V: float = 0.0
    exponent_per_V2: float = 0.0

    def at(self, dv: float) -> tuple[float, float, float]:
        """``(k, e, n)`` at ``dv = V - V_nom`` (V): gain (N or A), edge (us), exponent."""
        k = self.gain * math.exp(self.gain_per_V * dv + self.gain_per_V2 * dv * dv)
        e = self.edge_us + self.edge_per_V * dv + self.edge_per_V2 * dv * dv
        n = self.exponent + self.exponent_per_V * dv + self.exponent_per_V2 * dv * dv
        return k, e, n

    def as_vector(self) -> np.ndarray:
        """The nine coefficients in field order, shape (9,)."""
        return np.array([getattr(self, k) for k in _LAW_KEYS], dtype=float)


@dataclass(frozen=True, kw_only=True, slots=True)
class PowerLawMap:
    """Asymmetric power-law thrust map with supply-voltage dependence (module docstring).

    The fields are flat numbers (``forward_gain``, ``reverse_edge_us`` ...: ``<direction>_<law field>`` and
    ``<direction>_current_<law field>`` of :class:`PowerLaw`) so that a preset can carry them as plain keys.

    Attributes
    ----------
    neutral_us : float
        Neutral PWM, us.
    nominal_voltage_V : float
        Supply voltage ``V_nom`` the coefficients are centred on, and the default voltage, V.
    voltage_min_V, voltage_max_V : float
        Voltage range of the data the map was fitted on, V (the voltage is clamped to it).
    forward_gain ... reverse_exponent_per_V2 : float
        Thrust laws (N).
    forward_current_gain ... reverse_current_exponent_per_V2 : float
        Current laws (A); gains 0 (the default): no current law.
    time_constant : float
        First-order lag of the thrust, s (0: static).
    """

    neutral_us: float = 1500.0
    nominal_voltage_V: float = 16.0
    voltage_min_V: float = 16.0
    voltage_max_V: float = 16.0
    forward_gain: float = 7.2
    forward_gain_per_V: float = 0.0
    forward_gain_per_V2: float = 0.0
    forward_edge_us: float = 16.0
    forward_edge_per_V: float = 0.0
    forward_edge_per_V2: float = 0.0
    forward_exponent: float = 1.47
    forward_exponent_per_V: float = 0.0
    forward_exponent_per_V2: float = 0.0
    reverse_gain: float = 5.9
    reverse_gain_per_V: float = 0.0
    reverse_gain_per_V2: float = 0.0
    reverse_edge_us: float = 17.0
    reverse_edge_per_V: float = 0.0
    reverse_edge_per_V2: float = 0.0
    reverse_exponent: float = 1.44
    reverse_exponent_per_V: float = 0.0
    reverse_exponent_per_V2: float = 0.0
    forward_current_gain: float = 0.0
    forward_current_gain_per_V: float = 0.0
    forward_current_gain_per_V2: float = 0.0
    forward_current_edge_us: float = 0.0
    forward_current_edge_per_V: float = 0.0
    forward_current_edge_per_V2: float = 0.0
    forward_current_exponent: float = 1.0
    forward_current_exponent_per_V: float = 0.0
    forward_current_exponent_per_V2: float = 0.0
    reverse_current_gain: float = 0.0
    reverse_current_gain_per_V: float = 0.0
    reverse_current_gain_per_V2: float = 0.0
    reverse_current_edge_us: float = 0.0
    reverse_current_edge_per_V: float = 0.0
    reverse_current_edge_per_V2: float = 0.0
    reverse_current_exponent: float = 1.0
    reverse_current_exponent_per_V: float = 0.0
    reverse_current_exponent_per_V2: float = 0.0
    time_constant: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ParameterError(f"'{f.name}' must be a finite number", key=f.name)
        if not 0.0 < self.voltage_min_V <= self.nominal_voltage_V <= self.voltage_max_V:
            raise ParameterError(
                "voltages must satisfy 0 < voltage_min_V <= nominal_voltage_V <= voltage_max_V",
                key="nominal_voltage_V",
            )
        for d in DIRECTIONS:
            if not getattr(self, f"{d}_gain") > 0.0:
                raise ParameterError(f"'{d}_gain' must be positive", key=f"{d}_gain")
            if getattr(self, f"{d}_current_gain") < 0.0:
                raise ParameterError(f"'{d}_current_gain' must be >= 0", key=f"{d}_current_gain")
        if self.time_constant < 0.0:
            raise ParameterError("'time_constant' must be >= 0", key="time_constant")
        for d in DIRECTIONS:
            for law in (self.law(d), self.current_law(d)):
                if law is not None and not law.at(self.nominal_voltage_V)[2] > 0.0:
                    raise ParameterError(f"'{d}' exponents must be positive", key=f"{d}_exponent")

    def law(self, direction: str) -> PowerLaw:
        """The thrust law of ``"forward"`` or ``"reverse"``."""
        return PowerLaw(**{k: getattr(self, f"{direction}_{k}") for k in _LAW_KEYS})

    def current_law(self, direction: str) -> PowerLaw | None:
        """The current law of a direction, or None where the map has none (gain 0)."""
        if getattr(self, f"{direction}_current_gain") == 0.0:
            return None
        return PowerLaw(**{k: getattr(self, f"{direction}_current_{k}") for k in _LAW_KEYS})

    @property
    def has_current(self) -> bool:
        """Whether both directions carry a current law."""
        return all(self.current_law(d) is not None for d in DIRECTIONS)

    @staticmethod
    def from_laws(
        forward: PowerLaw,
        reverse: PowerLaw,
        *,
        forward_current: PowerLaw | None = None,
        reverse_current: PowerLaw | None = None,
        **settings: float,
    ) -> PowerLawMap:
        """Build a map from its laws and the scalar settings (``nominal_voltage_V`` ...)."""
        flat: dict[str, float] = dict(settings)
        for prefix, law in (
            ("forward", forward),
            ("reverse", reverse),
            ("forward_current", forward_current),
            ("reverse_current", reverse_current),
        ):
            if law is not None:
                flat.update({f"{prefix}_{k}": float(getattr(law, k)) for k in _LAW_KEYS})
        return PowerLawMap(**flat)

    def clamped_voltage(self, voltage_V: float | None) -> float:
        """The supply voltage used: ``voltage_V`` clamped to the fitted range (nominal when None), V."""
        if voltage_V is None:
            return self.nominal_voltage_V
        return float(min(max(float(voltage_V), self.voltage_min_V), self.voltage_max_V))


def voltage_note(model: object, voltage_V: float | None) -> str | None:
    """Why a thrust map at ``voltage_V`` is not what the data showed, or None when it is.

    Parameters
    ----------
    model : thrust model
        A :class:`PowerLawMap` or one of the voltage-independent models of :mod:`murkit.propulsion.params`.
    voltage_V : float or None
        Supply voltage, V (None: the model's nominal voltage).

    Returns
    -------
    str or None
        For a :class:`PowerLawMap`: a note when the voltage lies outside the fitted range (the map is then
        evaluated at the nearest end of it). For other models: a note that they have no voltage dependence
        when a voltage is given.
    """
    if voltage_V is None:
        return None
    if not isinstance(model, PowerLawMap):
        return (
            f"the {type(model).__name__} thrust model has no voltage dependence: {voltage_V:g} V is ignored"
        )
    if model.voltage_min_V <= voltage_V <= model.voltage_max_V:
        return None
    used = model.clamped_voltage(voltage_V)
    return (
        f"{voltage_V:g} V lies outside the voltages the map was fitted on "
        f"({model.voltage_min_V:g}..{model.voltage_max_V:g} V): evaluated at {used:g} V"
    )


def _law_value(ops: Ops, x: Array, law: PowerLaw, dv: Array) -> Array:
    """``k (max(x - e, 0) / x_ref)^n`` at ``dv`` for ``x >= 0`` (never a negative base).

    ``dv`` (V) is a float or, for a supply voltage that is an input of a CasADi graph, a symbol: the law's
    polynomials are then built with ``ops`` (the same formulas as :meth:`PowerLaw.at`).
    """
    if isinstance(dv, int | float):
        k, e, n = law.at(float(dv))
    else:
        k = law.gain * ops.exp(law.gain_per_V * dv + law.gain_per_V2 * dv * dv)
        e = law.edge_us + law.edge_per_V * dv + law.edge_per_V2 * dv * dv
        n = law.exponent + law.exponent_per_V * dv + law.exponent_per_V2 * dv * dv
    excess = ops.where(x - e > 0.0, x - e, 0.0)
    return k * ops.power(excess / REFERENCE_US, n)


def voltage_offset(ops: Ops, model: PowerLawMap, voltage_V: Array | float | None) -> Array:
    """``dv = clamp(V, V_min, V_max) - V_nom`` (V): a float for a number, an expression for a symbol.

    Parameters
    ----------
    ops : backend
    model : PowerLawMap
    voltage_V : float, CasADi scalar or None
        Supply voltage, V (None: the nominal voltage).

    Returns
    -------
    float or CasADi scalar
        Offset from the nominal voltage after clamping to the fitted range, V.
    """
    if voltage_V is None or isinstance(voltage_V, int | float | np.floating):
        return (
            model.clamped_voltage(None if voltage_V is None else float(voltage_V)) - model.nominal_voltage_V
        )
    return ops.clip(voltage_V, model.voltage_min_V, model.voltage_max_V) - model.nominal_voltage_V


def power_law_thrust(
    ops: Ops, pwm_us: Array, model: PowerLawMap, voltage_V: Array | float | None = None
) -> Array:
    """Thrust of the asymmetric power-law map at a supply voltage (module docstring).

    Parameters
    ----------
    ops : backend
    pwm_us : scalar or (n,) array
        Command, us.
    model : PowerLawMap
    voltage_V : float or CasADi scalar, optional
        Supply voltage, V (default the nominal voltage; clamped to the fitted range). A symbol (an input of
        the compiled step) gives the same formulas as a number.

    Returns
    -------
    scalar or (n,) array
        Thrust, N (negative in reverse; exactly 0 at neutral and inside both edges).
    """
    dv = voltage_offset(ops, model, voltage_V)
    d = pwm_us - model.neutral_us
    x = ops.fabs(d)
    fwd = _law_value(ops, x, model.law("forward"), dv)
    rev = _law_value(ops, x, model.law("reverse"), dv)
    return ops.where(d > 0.0, fwd, ops.where(d < 0.0, -rev, 0.0))


def power_law_current(
    pwm_us: np.ndarray | float, model: PowerLawMap, voltage_V: np.ndarray | float | None = None
) -> np.ndarray:
    """Electrical current drawn at a PWM and supply voltage (NumPy), A.

    Parameters
    ----------
    pwm_us : scalar or (n,) array
        Command, us.
    model : PowerLawMap
        Must carry current laws (:attr:`PowerLawMap.has_current`).
    voltage_V : float or (n,) array, optional
        Supply voltage, V (default nominal; clamped to the fitted range); an array gives one voltage per PWM.

    Returns
    -------
    (n,) or 0-d array
        Current, A (>= 0).

    Raises
    ------
    ParameterError
        If the map has no current law.
    """
    fwd, rev = model.current_law("forward"), model.current_law("reverse")
    if fwd is None or rev is None:
        raise ParameterError("this thrust map has no current law (fitted without current data)")
    dv = voltage_offset(NUMPY, model, voltage_V)
    d = np.asarray(pwm_us, dtype=float) - model.neutral_us
    x = np.abs(d)
    out: np.ndarray = np.where(
        d > 0.0, _law_value(NUMPY, x, fwd, dv), np.where(d < 0.0, _law_value(NUMPY, x, rev, dv), 0.0)
    )
    return out


def power_law_electrical_power(
    pwm_us: np.ndarray | float, model: PowerLawMap, voltage_V: float | None = None
) -> np.ndarray:
    """Electrical power ``P = V I`` drawn at a PWM and supply voltage (NumPy), W.

    Parameters
    ----------
    pwm_us : scalar or (n,) array
        Command, us.
    model : PowerLawMap
        With current laws.
    voltage_V : float, optional
        Supply voltage, V (default nominal). The power uses the voltage as given; the current law is
        evaluated at the clamped voltage.

    Returns
    -------
    (n,) or 0-d array
        Power, W.
    """
    v = model.nominal_voltage_V if voltage_V is None else float(voltage_V)
    out: np.ndarray = v * power_law_current(pwm_us, model, voltage_V)
    return out


def pwm_from_power_law_thrust(
    tau: np.ndarray | float, model: PowerLawMap, voltage_V: float | None = None
) -> np.ndarray:
    """Inverse of :func:`power_law_thrust` (NumPy): ``x = e + x_ref (|tau| / k)^(1/n)`` per direction.

    A thrust of exactly 0 gives the neutral PWM; a nonzero thrust just beyond the edge maps just beyond it.
    PWM limits are not applied.

    Parameters
    ----------
    tau : scalar or (n,) array
        Wanted thrust, N.
    model : PowerLawMap
    voltage_V : float, optional
        Supply voltage, V (default nominal; clamped).

    Returns
    -------
    (n,) or 0-d array
        PWM, us.
    """
    t = np.asarray(tau, dtype=float)
    dv = model.clamped_voltage(voltage_V) - model.nominal_voltage_V
    out = np.full(t.shape, model.neutral_us)
    for sign, direction in ((1.0, "forward"), (-1.0, "reverse")):
        k, e, n = model.law(direction).at(dv)
        x = e + REFERENCE_US * np.power(np.abs(t) / k, 1.0 / n)
        x = np.maximum(x, np.nextafter(max(e, 0.0), np.inf))
        out = np.where(np.sign(t) == sign, model.neutral_us + sign * x, out)
    result: np.ndarray = np.asarray(out)
    return result
