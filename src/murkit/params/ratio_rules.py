"""Damping coefficients from sparse data: the rules of spec 01, "Damping coefficients from sparse data".

Sources that measure only some axes fill the others with these rules (table P4 of spec 06 was produced this
way: surge, heave and pitch measured; sway, roll and yaw derived). All coefficients are positive magnitudes in
the 6-vector order surge, sway, heave, roll, pitch, yaw (spec 06).

Rules, each a pure function below, and the names a preset's ``rule:`` tag uses for them (:data:`RULE_NAMES`):

- ``linear-from-quadratic``: ``D_L = 0.16 D_Q`` on a translational axis (:func:`linear_from_quadratic`);
- ``damping-ratio``: ``D_L = 2 zeta m sqrt(r / (m + m_a))`` on a rotational axis with restoring stiffness r
  (:func:`rotational_linear_from_damping_ratio`, :func:`restoring_stiffness`);
- ``yaw-from-roll``: ``N_r = (K_p / K_|p|p) N_|r|r`` (:func:`yaw_linear_from_roll`);
- ``added-mass-ratio``: ``K_|p|p = (K_pdot / M_qdot) M_|q|q``, ``K_p = (K_pdot / M_qdot) M_q``,
  ``N_|r|r = (N_rdot / M_qdot) M_|q|q``, ``N_r = (N_rdot / M_qdot) M_q``,
  ``Y_|v|v = (Y_vdot / Z_wdot) Z_|w|w``, ``Y_v = (Y_vdot / Z_wdot) Z_w``
  (:func:`added_mass_ratio`, :func:`extrapolate_by_added_mass`).

:func:`value_by_rule` evaluates a named rule for one entry of a parameter set, so a preset's ``derived`` tags
can be checked against the entries they were derived from.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from murkit.params.vehicle import DOF_NAMES, Environment, ModuleParams

#: ``D_L = LINEAR_FROM_QUADRATIC_FRACTION * D_Q`` for translational axes (spec 01).
LINEAR_FROM_QUADRATIC_FRACTION = 0.16

RULE_LINEAR_FROM_QUADRATIC = "linear-from-quadratic"
RULE_DAMPING_RATIO = "damping-ratio"
RULE_YAW_FROM_ROLL = "yaw-from-roll"
RULE_ADDED_MASS_RATIO = "added-mass-ratio"

RULE_NAMES: dict[str, str] = {
    RULE_LINEAR_FROM_QUADRATIC: "D_L = 0.16 D_Q (translational axes; spec 01)",
    RULE_DAMPING_RATIO: "D_L = 2 zeta m sqrt(r / (m + m_a)) (rotational axes, stiffness r; spec 01)",
    RULE_YAW_FROM_ROLL: "N_r = (K_p / K_|p|p) N_|r|r (yaw has no restoring force; spec 01)",
    RULE_ADDED_MASS_RATIO: (
        "unmeasured axis = (its added mass / reference added mass) x the reference axis' coefficient: "
        "roll and yaw from pitch, sway from heave (spec 01)"
    ),
}
"""Rule names a preset's ``rule:`` tag may use for the spec-01 rules, with what each computes."""

#: Reference axis of the added-mass-ratio rule for each extrapolated axis (spec 01): sway from heave, roll and
#: yaw from pitch.
ADDED_MASS_REFERENCE_AXIS: dict[str, str] = {"sway": "heave", "roll": "pitch", "yaw": "pitch"}

DampingKind = Literal["linear_damping", "quadratic_damping"]


def linear_from_quadratic(quadratic: float, fraction: float = LINEAR_FROM_QUADRATIC_FRACTION) -> float:
    """Linear translational drag as a fraction of the quadratic drag, ``D_L = 0.16 D_Q`` (spec 01).

    Parameters
    ----------
    quadratic : float
        Quadratic drag magnitude of the axis, kg/m.
    fraction : float
        The ratio (0.16 in the source).

    Returns
    -------
    float
        Linear drag magnitude, kg/s (numerically ``fraction * quadratic``; the rule is empirical, so the
        units do not follow from each other).
    """
    return float(fraction * quadratic)


def rotational_linear_from_damping_ratio(
    zeta: float, inertia: float, added_inertia: float, stiffness: float
) -> float:
    """Rotational linear drag from a damping ratio, ``D_L = 2 zeta m sqrt(r / (m + m_a))`` (spec 01).

    Implemented exactly as spec 01 writes it: ``m`` is the rigid-body moment of inertia of the axis and
    ``sqrt(r / (m + m_a))`` the undamped natural frequency. (The textbook critical-damping form would use
    ``m + m_a`` in front as well; the source's form is kept.)

    Parameters
    ----------
    zeta : float
        Damping ratio (the source: 2-10 %), dimensionless.
    inertia : float
        Rigid-body moment of inertia of the axis, kg m^2.
    added_inertia : float
        Added inertia of the axis (positive magnitude), kg m^2.
    stiffness : float
        Restoring stiffness r of the axis, N m/rad (see :func:`restoring_stiffness`).

    Returns
    -------
    float
        Linear damping magnitude, kg m^2/s.
    """
    return float(2.0 * zeta * inertia * np.sqrt(stiffness / (inertia + added_inertia)))


def restoring_stiffness(params: ModuleParams, env: Environment) -> tuple[float, float]:
    """Small-angle roll and pitch restoring stiffness ``r = -B r_b[2]`` (spec 01, restoring forces).

    Linearising ``g(eta) = -[R^T (f_g + f_b); r_b x (R^T f_b)]`` about level attitude with the CoB on the z
    axis of {b} gives ``K = -B r_b[2] phi`` and ``M = -B r_b[2] theta``: positive (self-righting) when the
    CoB is above the CoM (``r_b[2] < 0``). The small-angle form of spec 01 writes the same as ``BG_z W``.

    Parameters
    ----------
    params : ModuleParams
        The module (its ``r_b`` in {b}, m; ``r_b[0]``, ``r_b[1]`` are taken as zero).
    env : Environment
        Gravity and water density (for the buoyancy B, N).

    Returns
    -------
    tuple of float
        ``(r_roll, r_pitch)``, N m/rad.
    """
    r = -params.buoyancy(env) * float(params.r_b[2])
    return float(r), float(r)


def yaw_linear_from_roll(K_p: float, K_pabsp: float, N_rabsr: float) -> float:
    """Yaw linear drag from roll's linear-to-quadratic ratio, ``N_r = (K_p / K_|p|p) N_|r|r`` (spec 01).

    Parameters
    ----------
    K_p : float
        Roll linear drag, kg m^2/s.
    K_pabsp : float
        Roll quadratic drag, kg m^2 (> 0).
    N_rabsr : float
        Yaw quadratic drag, kg m^2.

    Returns
    -------
    float
        Yaw linear drag ``N_r``, kg m^2/s.
    """
    return float(K_p / K_pabsp * N_rabsr)


def added_mass_ratio(
    target_added_mass: float, reference_added_mass: float, reference_coefficient: float
) -> float:
    """Extrapolate a coefficient to an unmeasured axis by the ratio of added masses (spec 01).

    ``c_target = (m_a,target / m_a,reference) c_reference``; e.g. ``K_|p|p = (K_pdot / M_qdot) M_|q|q``.

    Parameters
    ----------
    target_added_mass : float
        Added mass of the unmeasured axis (kg or kg m^2).
    reference_added_mass : float
        Added mass of the measured reference axis (same unit, > 0).
    reference_coefficient : float
        The measured damping coefficient of the reference axis.

    Returns
    -------
    float
        The extrapolated coefficient (unit of ``reference_coefficient``).
    """
    return float(target_added_mass / reference_added_mass * reference_coefficient)


def extrapolate_by_added_mass(
    added_mass: np.ndarray, linear_damping: np.ndarray, quadratic_damping: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Fill sway, roll and yaw damping from heave and pitch by the added-mass-ratio rule (spec 01).

    Parameters
    ----------
    added_mass : (6,) array
        Added-mass magnitudes ``[X_udot, ..., N_rdot]`` (kg, kg m^2); heave and pitch entries > 0.
    linear_damping, quadratic_damping : (6,) array
        Damping magnitudes; the heave and pitch entries are the measured references.

    Returns
    -------
    tuple of (6,) array
        ``(linear, quadratic)``: copies with sway (from heave), roll and yaw (from pitch) replaced.
    """
    ma = np.asarray(added_mass, dtype=float)
    out = (np.array(linear_damping, dtype=float), np.array(quadratic_damping, dtype=float))
    for target, reference in ADDED_MASS_REFERENCE_AXIS.items():
        i, j = DOF_NAMES.index(target), DOF_NAMES.index(reference)
        for arr in out:
            arr[i] = added_mass_ratio(float(ma[i]), float(ma[j]), float(arr[j]))
    return out


def value_by_rule(rule: str, key: DampingKind, axis: str, params: ModuleParams) -> float:
    """Evaluate a named spec-01 rule for one damping entry of a parameter set.

    Parameters
    ----------
    rule : str
        One of ``linear-from-quadratic``, ``yaw-from-roll``, ``added-mass-ratio`` (:data:`RULE_NAMES`;
        ``damping-ratio`` needs a damping ratio and an environment: call
        :func:`rotational_linear_from_damping_ratio` directly).
    key : {"linear_damping", "quadratic_damping"}
        Which coefficient vector the entry belongs to.
    axis : str
        ``surge`` ... ``yaw``.
    params : ModuleParams
        The parameter set whose other entries feed the rule.

    Returns
    -------
    float
        The rule's value for ``params.<key>[axis]``.

    Raises
    ------
    ValueError
        If the rule does not apply to that entry (e.g. ``linear-from-quadratic`` on a rotational axis).
    """
    i = DOF_NAMES.index(axis)
    lin, quad, ma = params.linear_damping, params.quadratic_damping, params.added_mass
    if rule == RULE_LINEAR_FROM_QUADRATIC and key == "linear_damping" and i < 3:
        return linear_from_quadratic(float(quad[i]))
    if rule == RULE_YAW_FROM_ROLL and key == "linear_damping" and axis == "yaw":
        return yaw_linear_from_roll(float(lin[3]), float(quad[3]), float(quad[5]))
    if rule == RULE_ADDED_MASS_RATIO and axis in ADDED_MASS_REFERENCE_AXIS:
        j = DOF_NAMES.index(ADDED_MASS_REFERENCE_AXIS[axis])
        ref = lin if key == "linear_damping" else quad
        return added_mass_ratio(float(ma[i]), float(ma[j]), float(ref[j]))
    raise ValueError(f"rule '{rule}' does not give {key}[{axis}]")
