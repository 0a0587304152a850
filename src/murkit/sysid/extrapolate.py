"""Damping coefficients of unmeasured axes from the measured ones (spec 01, "Damping from sparse data").

Ratio rules (added-mass ratios carry a measured axis's damping to a similar one):
``Y_|v|v = (Y_vdot / Z_wdot) Z_|w|w``, ``Y_v = (Y_vdot / Z_wdot) Z_w``,
``K_|p|p = (K_pdot / M_qdot) M_|q|q``, ``K_p = (K_pdot / M_qdot) M_q``,
``N_|r|r = (N_rdot / M_qdot) M_|q|q``, ``N_r = (N_rdot / M_qdot) M_q``.
Table P4's sway, roll and yaw entries were produced this way from surge, heave and pitch. Added masses are
taken as exact, so a measured coefficient's interval scales by the same ratio.

Other rules of the same section, for axes with nothing to scale from:
``D_L = 0.16 D_Q`` (translational), ``D_L = 2 zeta m sqrt(r / (m + m_a))`` (rotational, damping ratio zeta,
restoring stiffness r), ``N_r = (K_p / K_|p|p) N_|r|r`` (yaw, no restoring force).

Coefficient names follow :mod:`murkit.params.vehicle` (``X_u`` ... ``N_r``, ``X_uabsu`` ... ``N_rabsr``);
values are positive magnitudes.

The rules themselves are :mod:`murkit.params.ratio_rules` (the one implementation, which presets use too);
this module applies them to named, provenance-carrying coefficients with intervals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from murkit.params import ratio_rules as rr
from murkit.params.vehicle import ADDED_MASS_NAMES, DOF_NAMES, LINEAR_DAMPING_NAMES, QUADRATIC_DAMPING_NAMES

LINEAR_FRACTION_OF_QUADRATIC = rr.LINEAR_FROM_QUADRATIC_FRACTION
"""``D_L = 0.16 D_Q`` for translational axes (spec 01; from :mod:`murkit.params.ratio_rules`)."""

MEASURED = "measured"
DERIVED = "derived"
ASSUMED = "assumed"


@dataclass(frozen=True, kw_only=True, slots=True)
class Coefficient:
    """One hydrodynamic coefficient with its provenance.

    Attributes
    ----------
    name : str
        ``X_u`` ... ``N_rabsr`` (see :mod:`murkit.params.vehicle`).
    value : float
        Positive magnitude, SI.
    ci_low, ci_high : float or None
        95 % interval, where one is known.
    status : str
        ``"measured"``, ``"derived"`` or ``"assumed"`` (spec 07).
    source : str
        The fit (data, law, interval) or the rule that produced the value.
    """

    name: str
    value: float
    status: str
    source: str
    ci_low: float | None = None
    ci_high: float | None = None


@dataclass(frozen=True, kw_only=True, slots=True)
class RatioRule:
    """``target = (added_mass[numerator] / added_mass[denominator]) source`` (spec 01).

    Attributes
    ----------
    target, source : str
        Coefficient names.
    numerator, denominator : str
        Added-mass names (``Y_vdot`` ...).
    """

    target: str
    source: str
    numerator: str
    denominator: str

    def describe(self) -> str:
        """Describe the rule as text, e.g. ``Y_vabsv = (Y_vdot / Z_wdot) Z_wabsw (spec 01 ratio rule)``."""
        return f"{self.target} = ({self.numerator} / {self.denominator}) {self.source} (spec 01 ratio rule)"


def _ratio_rules() -> tuple[RatioRule, ...]:
    """The added-mass ratio rules of :data:`murkit.params.ratio_rules.ADDED_MASS_REFERENCE_AXIS`, by name."""
    rules = []
    for target, reference in rr.ADDED_MASS_REFERENCE_AXIS.items():
        i, j = DOF_NAMES.index(target), DOF_NAMES.index(reference)
        for names in (QUADRATIC_DAMPING_NAMES, LINEAR_DAMPING_NAMES):
            rules.append(
                RatioRule(
                    target=names[i],
                    source=names[j],
                    numerator=ADDED_MASS_NAMES[i],
                    denominator=ADDED_MASS_NAMES[j],
                )
            )
    return tuple(rules)


RATIO_RULES: tuple[RatioRule, ...] = _ratio_rules()
"""The ratio rules of spec 01 (sway from heave, roll and yaw from pitch), in the order spec 01 lists them."""


def extrapolate_unmeasured(
    known: Mapping[str, Coefficient], added_mass: np.ndarray
) -> tuple[dict[str, Coefficient], list[str]]:
    """Apply :data:`RATIO_RULES` to every target not already known whose source is known.

    Parameters
    ----------
    known : mapping of name to Coefficient
        Measured (or otherwise known) coefficients.
    added_mass : (6,) array
        ``[X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot]``, positive magnitudes (kg, kg m^2).

    Returns
    -------
    derived : dict of name to Coefficient
        New coefficients (status ``"derived"``, source the rule and the inputs).
    skipped : list of str
        Targets a rule could not produce, with the reason.
    """
    ma = dict(zip(ADDED_MASS_NAMES, np.asarray(added_mass, dtype=float).reshape(6), strict=True))
    derived: dict[str, Coefficient] = {}
    skipped: list[str] = []
    for rule in RATIO_RULES:
        if rule.target in known:
            continue
        src = known.get(rule.source)
        if src is None:
            skipped.append(f"{rule.target}: {rule.source} is not known")
            continue
        den = ma[rule.denominator]
        if not den > 0.0:
            skipped.append(f"{rule.target}: {rule.denominator} is zero")
            continue
        num = ma[rule.numerator]
        derived[rule.target] = Coefficient(
            name=rule.target,
            value=rr.added_mass_ratio(num, den, src.value),
            ci_low=None if src.ci_low is None else rr.added_mass_ratio(num, den, src.ci_low),
            ci_high=None if src.ci_high is None else rr.added_mass_ratio(num, den, src.ci_high),
            status=DERIVED,
            source=(
                f"{rule.describe()}: ({ma[rule.numerator]:.6g} / {den:.6g}) x {src.value:.6g}"
                f" ({src.status} {rule.source})"
            ),
        )
    return derived, skipped


def linear_from_quadratic(quadratic: float, fraction: float = LINEAR_FRACTION_OF_QUADRATIC) -> float:
    """Return the translational linear drag ``D_L = 0.16 D_Q`` (spec 01; kg/m in, kg/s out).

    :func:`murkit.params.ratio_rules.linear_from_quadratic`.
    """
    return rr.linear_from_quadratic(quadratic, fraction)


def linear_from_damping_ratio(zeta: float, inertia: float, added_inertia: float, stiffness: float) -> float:
    """Rotational linear drag ``D_L = 2 zeta m sqrt(r / (m + m_a))`` (spec 01).

    :func:`murkit.params.ratio_rules.rotational_linear_from_damping_ratio`.

    Parameters
    ----------
    zeta : float
        Damping ratio (the source used 2-10 %).
    inertia : float
        Rigid-body inertia ``m`` of the axis, kg m^2.
    added_inertia : float
        Added inertia ``m_a``, kg m^2.
    stiffness : float
        Restoring stiffness ``r`` of the axis, N m/rad (e.g. ``|BG_z| W``).

    Returns
    -------
    float, kg m^2/s
    """
    return rr.rotational_linear_from_damping_ratio(zeta, inertia, added_inertia, stiffness)


yaw_linear_from_roll = rr.yaw_linear_from_roll
"""Yaw linear drag ``N_r = (K_p / K_|p|p) N_|r|r`` (spec 01), from :mod:`murkit.params.ratio_rules`."""
