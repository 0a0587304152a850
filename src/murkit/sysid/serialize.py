"""JSON-ready summaries of identification results (what ``murkit identify`` writes).

Also the coefficients and the thruster model those results put into a preset.

Every parameter is written as ``{value, ci_low, ci_high, stderr, at_bound}`` with the interval's confidence
level next to it; units are named in each block.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from murkit.params.vehicle import DOF_NAMES, LINEAR_DAMPING_NAMES, QUADRATIC_DAMPING_NAMES
from murkit.sysid.data import DecayRun
from murkit.sysid.decay_rig import DecayRig, pendulum_terms
from murkit.sysid.defaults import ROTATIONAL_AXES
from murkit.sysid.extrapolate import MEASURED, Coefficient
from murkit.sysid.free_decay import FreeDecayFit
from murkit.sysid.lsq import LsqFit
from murkit.sysid.pipeline import DragAxisResult, SegmentRecord, ThrusterResult
from murkit.sysid.thruster_fit import DEAD_ZONE_US, NEUTRAL_US

CURVE_POINTS = 41
"""Samples of the fitted curves written to JSON."""


def fit_json(fit: LsqFit) -> dict[str, Any]:
    """Parameters with intervals and the fit statistics of an :class:`LsqFit`."""
    return {
        "parameters": fit.as_dict(),
        "names": list(fit.names),
        "covariance": fit.cov,
        "confidence": fit.confidence,
        "dof": fit.dof,
        "residual_variance": fit.s2,
        "r2": fit.r2,
        "n_points": int(fit.y.size),
        "n_included": int(fit.included.sum()),
        "excluded": [
            {"index": e.index, "x": fit.x[e.index], "y": fit.y[e.index], "reason": e.reason}
            for e in fit.exclusions
        ],
    }


def record_json(r: SegmentRecord) -> dict[str, Any]:
    """One run or step: used or skipped (with the reason), its steady segment and statistics."""
    out: dict[str, Any] = {"label": r.label, "used": r.used}
    if not r.used:
        out["reason"] = r.reason
    if r.pwm_us is not None:
        out["pwm_us"] = r.pwm_us
    if r.segment is not None:
        s = r.segment
        out.update(
            t_start=s.t_start,
            t_end=s.t_end,
            n_samples=s.n,
            n_spikes=s.n_spikes,
            mean_raw=s.mean,
            variance_raw=s.variance,
            noise_sigma=s.noise_sigma,
        )
    for key in ("speed", "value", "variance", "rpm", "rpm_variance"):
        v = getattr(r, key)
        if v is not None:
            out[key] = v
    return out


def axis_coefficient_names(axis: str) -> tuple[str, str]:
    """``(quadratic, linear)`` coefficient names of an axis (e.g. ``("X_uabsu", "X_u")`` for surge)."""
    i = DOF_NAMES.index(axis)
    return QUADRATIC_DAMPING_NAMES[i], LINEAR_DAMPING_NAMES[i]


def measured_coefficients(
    results: Sequence[DragAxisResult], files: dict[str, list[str]]
) -> dict[str, Coefficient]:
    """Return the fitted ``c1``, ``c2`` of every axis as measured coefficients with their source text.

    Parameters
    ----------
    results : sequence of DragAxisResult
    files : dict of axis to list of file names
        The data each axis came from (named in the source text).

    Returns
    -------
    dict of coefficient name to Coefficient
    """
    out: dict[str, Coefficient] = {}
    for res in results:
        fit = res.fit.fit
        n_inc = int(fit.included.sum())
        n_runs = sum(1 for r in res.records if r.used)
        excluded = f"; {len(fit.exclusions)} point(s) excluded" if fit.exclusions else ""
        source = (
            f"murkit identify drag, {res.axis}: f = c1 |u| u + c2 u (c >= 0) by bounded least squares on "
            f"{n_inc} fused points of {n_runs} runs from {', '.join(files.get(res.axis, []))}{excluded}"
        )
        for k, name in enumerate(axis_coefficient_names(res.axis)):
            out[name] = Coefficient(
                name=name,
                value=float(fit.params[k]),
                ci_low=float(fit.ci_low[k]),
                ci_high=float(fit.ci_high[k]),
                status=MEASURED,
                source=source,
            )
    return out


def drag_json(
    results: Sequence[DragAxisResult],
    derived: dict[str, Coefficient],
    skipped_rules: Sequence[str],
    files: dict[str, list[str]],
) -> dict[str, Any]:
    """Build the ``drag_fit.json`` document."""
    axes: dict[str, Any] = {}
    for res in results:
        rot = res.axis in ROTATIONAL_AXES
        fit = res.fit.fit
        top = max(float(np.max(np.abs(fit.x))), 1e-9)
        grid = np.linspace(0.0, top, CURVE_POINTS)
        y, lo, hi = res.fit.band(grid)
        q_name, l_name = axis_coefficient_names(res.axis)
        axes[res.axis] = {
            "law": "c1 |q| q + c2 q (torque)" if rot else "c1 |u| u + c2 u (force)",
            "coefficients": {"quadratic": q_name, "linear": l_name},
            "units": {
                "speed": "rad/s" if rot else "m/s",
                "force": "N m" if rot else "N",
                "quadratic": "kg m^2" if rot else "kg/m",
                "linear": "kg m^2/s" if rot else "kg/s",
            },
            "files": files.get(res.axis, []),
            "bracket_subtracted": {"quadratic": res.bracket.quadratic, "linear": res.bracket.linear},
            **fit_json(fit),
            "points": [
                {
                    "speed": p.speed,
                    "drag": p.mean,
                    "variance": p.variance,
                    "runs": list(p.labels),
                    "included": bool(fit.included[i]),
                }
                for i, p in enumerate(res.points)
            ],
            "runs": [record_json(r) for r in res.records],
            "curve": {"speed": grid, "drag": y, "low": lo, "high": hi},
        }
    return {
        "kind": "identify-drag",
        "axes": axes,
        "derived": {
            name: {
                "value": c.value,
                "ci_low": c.ci_low,
                "ci_high": c.ci_high,
                "status": c.status,
                "source": c.source,
            }
            for name, c in derived.items()
        },
        "not_derived": list(skipped_rules),
    }


def thruster_json(result: ThrusterResult) -> dict[str, Any]:
    """Build the ``thruster_fit.json`` document."""
    out: dict[str, Any] = {
        "kind": "identify-thruster",
        "settings": {
            "rho": result.rho,
            "diameter": result.diameter,
            "thruster_count": result.thruster_count,
            "axis_cos": result.axis_cos,
            "neutral_us": NEUTRAL_US,
            "dead_zone_us": DEAD_ZONE_US,
        },
        "notes": list(result.notes),
        "bollard_steps": [record_json(r) for r in result.bollard_records],
        "tow_steps": [record_json(r) for r in result.tow_records],
    }
    if result.rpm_fit is not None:
        out["rpm_map"] = {"law": "|RPM| = a (|PWM - 1500| - 25)^b + c", **fit_json(result.rpm_fit.fit)}
    sm = result.static_maps
    if sm is not None:
        out["static_maps"] = {
            "pwm": {"law": "tau = K_L dPWM + K_Q |dPWM| dPWM, dPWM = PWM - 1500 us", **fit_json(sm.pwm)},
            "quadratic_rpm": None
            if sm.quadratic_rpm is None
            else {"law": "tau = K_T0 rho D^4 |n| n, n = RPM / 60", **fit_json(sm.quadratic_rpm)},
            "r2": {"pwm": sm.r2_pwm, "quadratic_rpm": sm.r2_quadratic_rpm},
            "better": sm.better,
        }
    if result.kt_fit is not None:
        out["kt"] = {
            "law": "K_T = alpha0 + alpha1 J, J = u_a / (n D), K_T = tau / (rho n^2 D^4)",
            **fit_json(result.kt_fit.fit),
            "points": [
                {
                    "label": p.label,
                    "pwm_us": p.pwm_us,
                    "speed": p.speed,
                    "u_a": p.u_a,
                    "rpm": p.rpm,
                    "rpm_measured": p.rpm_measured,
                    "thrust": p.thrust,
                    "J": p.J,
                    "K_T": p.KT,
                    "variance": p.variance,
                }
                for p in result.kt_points
            ],
        }
    lm = result.loss_map
    if lm is not None:
        out["thrust_loss"] = {
            "law": "loss = -alpha1 rho D^3 n(PWM) u_a (N per thruster); relative = -alpha1 J / alpha0",
            "confidence": lm.confidence,
            "pwm_us": lm.pwm_us,
            "u_a": lm.u_a,
            "loss": lm.loss,
            "loss_low": lm.loss_low,
            "loss_high": lm.loss_high,
            "relative": lm.relative,
            "relative_low": lm.relative_low,
            "relative_high": lm.relative_high,
        }
    return out


def thruster_model_entry(
    result: ThrusterResult, files: Sequence[str], reverse_ratio: float
) -> dict[str, Any]:
    """Build the preset ``thrusters.model`` entry of an identified thruster (:mod:`.preset_writer`).

    With a ``K_T(J)`` fit: ``type: t200`` with the fitted RPM map and ``K_T(J)``. Bollard only: the static map
    with the higher ``R^2`` (``pwm-static`` with ``K_L``, ``K_Q``, or ``t200`` with ``K_T0`` and no inflow
    term).

    Parameters
    ----------
    result : ThrusterResult
    files : sequence of str
        Data files, named in the source text.
    reverse_ratio : float
        Kept from the base preset's model (the tows run forward only).

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If nothing that makes a model was fitted.
    """
    where = ", ".join(files)
    common = {"dead_zone_us": DEAD_ZONE_US, "neutral_us": NEUTRAL_US}
    if result.kt_fit is not None and result.rpm_fit is not None:
        a, b, c = (float(v) for v in result.rpm_fit.fit.params)
        a0, a1 = (float(v) for v in result.kt_fit.fit.params)
        k = result.kt_fit.fit
        return {
            "type": "t200",
            **common,
            "rpm_a": a,
            "rpm_b": b,
            "rpm_c": c,
            "kt_alpha0": a0,
            "kt_alpha1": a1,
            "diameter": result.diameter,
            "reverse_ratio": reverse_ratio,
            "status": "measured",
            "source": (
                f"murkit identify thruster on {where}: K_T = {a0:.5g} + ({a1:.5g}) J, 95 % intervals "
                f"[{k.ci_low[0]:.5g}, {k.ci_high[0]:.5g}], [{k.ci_low[1]:.5g}, {k.ci_high[1]:.5g}]; "
                "RPM map fitted; reverse_ratio kept from the base preset"
            ),
        }
    sm = result.static_maps
    if sm is None:
        skipped = [r for r in (*result.bollard_records, *result.tow_records) if not r.used]
        why = ""
        if skipped:
            first = next((r for r in skipped if "plateau" in r.reason), skipped[0])
            why = f": {len(skipped)} steps skipped, e.g. '{first.label}': {first.reason}"
        raise ValueError(f"no thrust model could be fitted (no usable bollard steps and no usable tows){why}")
    if sm.better == "pwm" or sm.quadratic_rpm is None or result.rpm_fit is None:
        kl, kq = (float(v) for v in sm.pwm.params)
        return {
            "type": "pwm-static",
            **common,
            "K_L": kl,
            "K_Q": kq,
            "reverse_ratio": 1.0,
            "status": "measured",
            "source": (
                f"murkit identify thruster on {where}: bollard-pull static map K_L = {kl:.5g} "
                f"[{sm.pwm.ci_low[0]:.5g}, {sm.pwm.ci_high[0]:.5g}] N/us, K_Q = {kq:.5g} "
                f"[{sm.pwm.ci_low[1]:.5g}, {sm.pwm.ci_high[1]:.5g}] N/us^2, R^2 = {sm.r2_pwm:.4f} "
                f"(quadratic-RPM map R^2 = {sm.r2_quadratic_rpm:.4f})"
            ),
        }
    a, b, c = (float(v) for v in result.rpm_fit.fit.params)
    kt0 = float(sm.quadratic_rpm.params[0])
    return {
        "type": "t200",
        **common,
        "rpm_a": a,
        "rpm_b": b,
        "rpm_c": c,
        "kt_alpha0": kt0,
        "kt_alpha1": 0.0,
        "diameter": result.diameter,
        "reverse_ratio": reverse_ratio,
        "status": "measured",
        "source": (
            f"murkit identify thruster on {where}: bollard-pull K_T0 = {kt0:.5g}, "
            f"R^2 = {sm.r2_quadratic_rpm:.4f} (PWM map R^2 = {sm.r2_pwm:.4f}); no inflow data: kt_alpha1 = 0"
        ),
    }


def free_decay_json(
    result: FreeDecayFit,
    *,
    rig: DecayRig | None = None,
    theta0: np.ndarray | None = None,
    runs: Sequence[DecayRun] = (),
) -> dict[str, Any]:
    """Build the ``free_decay_fit.json`` document (with the rig, the start and the runs where given)."""
    doc: dict[str, Any] = {
        "kind": "identify-free-decay",
        "parameters_units": {"r_b_y": "m", "r_b_z": "m", "D_vabsv": "kg/m", "D_v": "kg/s"},
        **fit_json(result.fit),
        "fit_run": result.fit_run,
        "equilibrium_angle": result.equilibrium_angle,
        "equilibrium_angle_deg": float(np.rad2deg(result.equilibrium_angle)),
        "mse_fit_run": result.mse_fit_run,
        "mse_other_runs": result.mse_other_runs,
        "mse_units": "rad^2",
        "solver": {"model_evaluations": result.fit.nfev, "jacobian_evaluations": result.fit.njev},
    }
    if theta0 is not None:
        doc["theta0"] = dict(zip(result.fit.names, np.asarray(theta0, dtype=float).tolist(), strict=True))
    if rig is not None:
        terms = pendulum_terms(rig, result.fit.params)
        doc["rig"] = {
            "hull_preset": rig.hull_name,
            "rod_length_m": rig.rod_length,
            "mount_roll_deg": float(np.rad2deg(rig.mount_roll)),
            "damping_axes": list(rig.damping_axes),
            "theta_applies_to": (
                "both hulls: r_b = [preset r_b,x, r_b_y, r_b_z] in each hull's body frame; quadratic and "
                f"linear damping of {', '.join(rig.damping_axes)}"
            ),
            "max_step_s": rig.dt,
            "simulator": "murkit.sim.Simulation, compiled RK4, body-form weld, no drift control",
        }
        doc["pendulum"] = {
            "combined_cob_offset_m": (0.5 * terms.s).tolist(),
            "combined_cob_offset_note": "(r_b,A + r_b,B) / 2 in hull A's y-z plane (spec 02, case A)",
            "inertia_kg_m2": terms.inertia,
            "stiffness_N_m_per_rad": terms.stiffness,
            "small_angle_period_s": terms.period,
        }
    if runs:
        mse = {result.fit_run: result.mse_fit_run, **result.mse_other_runs}
        doc["runs"] = [
            {
                "label": r.label,
                "fitted": r.label == result.fit_run,
                "release_roll_deg": float(np.rad2deg(r.release_roll)),
                "release_from": "roll0 column" if r.roll0 is not None else "first sample",
                "n_samples": int(r.t.size),
                "duration_s": float(r.t[-1] - r.t[0]),
                "mse": mse.get(r.label),
                "rms_deg": float(np.rad2deg(np.sqrt(mse[r.label]))) if r.label in mse else None,
            }
            for r in runs
        ]
    return doc


def free_decay_coefficients(
    result: FreeDecayFit, rig: DecayRig, files: Sequence[str]
) -> tuple[list[float], str, dict[str, Coefficient]]:
    """CoB and damping entries of the fitted hull for :func:`murkit.sysid.preset_writer.free_decay_preset`.

    Parameters
    ----------
    result : FreeDecayFit
    rig : DecayRig
    files : sequence of str
        Data files (named in the provenance).

    Returns
    -------
    r_b : list of 3 float
        CoB relative to the CoM, m.
    r_b_source : str
    coefficients : dict of name to Coefficient
    """
    fit = result.fit
    p, lo, hi = fit.params, fit.ci_low, fit.ci_high
    level = f"{fit.confidence:.0%}"
    where = f"free decay of run {result.fit_run} ({', '.join(files)}), murkit identify free-decay"
    r_b = [float(rig.hull.r_b[0]), float(p[0]), float(p[1])]
    r_b_source = (
        f"{where}: r_b,y = {p[0]:.6g} m [{lo[0]:.6g}, {hi[0]:.6g}], r_b,z = {p[1]:.6g} m "
        f"[{lo[1]:.6g}, {hi[1]:.6g}] ({level} intervals); r_b,x kept from the base preset"
    )
    out: dict[str, Coefficient] = {}
    for axis in rig.damping_axes:
        i = DOF_NAMES.index(axis)
        for name, k in ((QUADRATIC_DAMPING_NAMES[i], 2), (LINEAR_DAMPING_NAMES[i], 3)):
            out[name] = Coefficient(
                name=name,
                value=float(p[k]),
                ci_low=float(lo[k]),
                ci_high=float(hi[k]),
                status=MEASURED,
                source=f"{where}: {fit.names[k]} of the damping axes {', '.join(rig.damping_axes)}",
            )
    return r_b, r_b_source, out
