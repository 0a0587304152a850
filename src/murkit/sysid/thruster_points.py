"""``murkit identify thruster`` on steady-point tables (issue 16): one row per steady operating point.

A manufacturer's bollard table (PWM, thrust in N or kgf, optional RPM, voltage, current) needs no plateau
detection: each row already is a steady mean. From such tables this module fits

- the asymmetric, voltage-dependent power-law map (:mod:`murkit.sysid.power_law_fit`), with current laws
  where the tables have current;
- the source's laws (spec 03) on the points at the nominal voltage: the static PWM map ``K_L dPWM + K_Q
  |dPWM| dPWM`` and, with RPM, the PWM -> RPM map and ``K_T0`` (:mod:`murkit.sysid.thruster_fit`), so the
  source's law stays selectable.

Thrust that looks like kilogram-force in a column named ``thrust`` (N) is refused: with RPM the bollard
coefficient ``K_T0 = tau / (rho n^2 D^4)`` of a propeller lies in 0.1..1 (T200: 0.44); a value below
:data:`KT0_PLAUSIBLE_MIN` is 9.8 times too small, the signature of kgf.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.errors import DataError
from murkit.sysid.data import KGF_TO_N, SteadyPoints
from murkit.sysid.defaults import DEFAULT_OUTLIER_ALPHA, DEFAULT_R2_FLOOR
from murkit.sysid.power_law_fit import PowerLawMapFit, fit_power_law_map
from murkit.sysid.thruster_fit import (
    T200_DIAMETER,
    RpmMapFit,
    StaticMapComparison,
    fit_rpm_map,
    fit_static_maps,
    pwm_offset,
)

KT0_PLAUSIBLE_MIN = 0.1
"""Smallest plausible bollard thrust coefficient ``K_T0`` of a propeller (in kgf it would be 9.8x smaller)."""
POWER_LAW_TYPE = "power-law"
"""The preset ``type`` of :class:`murkit.propulsion.power_law.PowerLawMap`."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ThrusterPointsResult:
    """What :func:`identify_thruster_points` found.

    Attributes
    ----------
    files : tuple of str
    power_law : PowerLawMapFit
    static_maps : StaticMapComparison
        The source's static maps on the points at :attr:`source_voltage_V`.
    rpm_fit : RpmMapFit or None
        PWM -> RPM map at that voltage (tables with RPM).
    source_voltage_V : float
        Voltage of the points the source's laws were fitted on (the one nearest the nominal voltage), V.
    rho, diameter : float
    notes : tuple of str
    """

    files: tuple[str, ...]
    power_law: PowerLawMapFit
    static_maps: StaticMapComparison
    rpm_fit: RpmMapFit | None
    source_voltage_V: float
    rho: float
    diameter: float
    notes: tuple[str, ...] = ()


def _stack(tables: Sequence[SteadyPoints], name: str) -> np.ndarray | None:
    cols = [getattr(t, name) for t in tables]
    if any(c is None for c in cols):
        return None
    return np.concatenate(cols)


def identify_thruster_points(
    tables: Sequence[SteadyPoints],
    *,
    voltage_V: float | None = None,
    nominal_voltage_V: float | None = None,
    rho: float = 1000.0,
    diameter: float = T200_DIAMETER,
    outlier_alpha: float | None = DEFAULT_OUTLIER_ALPHA,
    r2_floor: float = DEFAULT_R2_FLOOR,
) -> ThrusterPointsResult:
    """Fit the power-law map and the source's laws on steady-point tables (module docstring).

    Parameters
    ----------
    tables : sequence of SteadyPoints
    voltage_V : float, optional
        Supply voltage of tables without a ``voltage_V`` column, V (required for them).
    nominal_voltage_V : float, optional
        Centre of the voltage polynomials (default the median of the voltages present).
    rho, diameter : float
        Water density (kg/m^3) and propeller diameter (m) for ``K_T0``.
    outlier_alpha, r2_floor
        As in :func:`murkit.sysid.power_law_fit.fit_direction`.

    Returns
    -------
    ThrusterPointsResult

    Raises
    ------
    DataError
        Thrust that looks like kgf (named with the file and column); no supply voltage.
    ValueError
        A fit that cannot be made or cannot be physical (:class:`murkit.sysid.power_law_fit.PowerLawFitError`).
    """
    files = tuple(t.file for t in tables)
    pwm = np.concatenate([t.pwm_us for t in tables])
    tau = np.concatenate([t.thrust for t in tables])
    volts = _stack(tables, "voltage_V")
    notes: list[str] = []
    if volts is None:
        if voltage_V is None:
            raise DataError(
                "the table gives no supply voltage: add a 'voltage_V' column or give it with --voltage V",
                file=files[0],
                key="voltage_V",
            )
        volts = np.full(pwm.size, float(voltage_V))
    power_law = fit_power_law_map(
        pwm,
        tau,
        voltage_V=volts,
        current_A=_stack(tables, "current_A"),
        nominal_voltage_V=nominal_voltage_V,
        outlier_alpha=outlier_alpha,
        r2_floor=r2_floor,
    )
    present = np.unique(volts)
    v_src = float(present[np.argmin(np.abs(present - power_law.model.nominal_voltage_V))])
    at = np.abs(volts - v_src) <= 1e-6
    if present.size > 1:
        notes.append(f"the source's laws were fitted on the {v_src:g} V points only (they have no voltage)")
    rpm = _stack(tables, "rpm")
    rpm_fit = None
    if rpm is not None and int(np.sum((pwm_offset(pwm[at]) > 0.0) & (rpm[at] != 0.0))) >= 4:
        keep = at & (rpm != 0.0)
        rpm_fit = fit_rpm_map(pwm[keep], np.abs(rpm[keep]), outlier_alpha=None)
    static = fit_static_maps(
        pwm[at],
        tau[at],
        None if rpm is None else np.sign(tau[at]) * np.abs(rpm[at]),
        rho=rho,
        diameter=diameter,
    )
    _refuse_kgf(static, tables)
    return ThrusterPointsResult(
        files=files,
        power_law=power_law,
        static_maps=static,
        rpm_fit=rpm_fit,
        source_voltage_V=v_src,
        rho=rho,
        diameter=diameter,
        notes=tuple(notes),
    )


def _refuse_kgf(static: StaticMapComparison, tables: Sequence[SteadyPoints]) -> None:
    """Refuse thrust in N columns whose ``K_T0`` is kgf-sized (module docstring)."""
    if static.quadratic_rpm is None:
        return
    kt0 = float(static.quadratic_rpm.params[0])
    if kt0 >= KT0_PLAUSIBLE_MIN:
        return
    in_n = [t for t in tables if t.thrust_column == "thrust"]
    where = in_n[0].file if in_n else tables[0].file
    looks = " (x 9.80665 gives a propeller's)" if kt0 * KGF_TO_N >= KT0_PLAUSIBLE_MIN else ""
    raise DataError(
        f"the thrust gives a bollard coefficient K_T0 = {kt0:.3g}, below any propeller's "
        f"{KT0_PLAUSIBLE_MIN:g}{looks}: is the thrust in kgf? name the column 'thrust_kgf' (it is converted) "
        "or give newtons; or check --diameter and the rpm column",
        file=where,
        key=in_n[0].thrust_column if in_n else "thrust_kgf",
    )


def power_law_entry(result: ThrusterPointsResult) -> dict[str, Any]:
    """The preset ``thrusters.model`` mapping of the fitted power-law map (``type: power-law``)."""
    from dataclasses import fields

    model = result.power_law.model
    rms = ", ".join(f"{v:g} V {100.0 * r:.2f} %" for v, r in result.power_law.rms_fraction.items())
    return {
        "type": POWER_LAW_TYPE,
        **{f.name: float(getattr(model, f.name)) for f in fields(model)},
        "status": "measured",
        "source": (
            f"murkit identify thruster on {', '.join(result.files)}: asymmetric power law per direction, "
            f"quadratic in the supply voltage ({model.voltage_min_V:g}..{model.voltage_max_V:g} V); RMS of "
            f"peak thrust: {rms}"
        ),
    }


def source_law_entry(result: ThrusterPointsResult) -> dict[str, Any]:
    """The preset mapping of the source's static map at the source voltage, reverse ratio from the power law."""
    sm = result.static_maps
    kl, kq = (float(v) for v in sm.pwm.params)
    ratio = float(result.power_law.reverse_ratio_fit[result.source_voltage_V])
    return {
        "type": "pwm-static",
        "K_L": kl,
        "K_Q": kq,
        "dead_zone_us": 25.0,
        "neutral_us": 1500.0,
        "reverse_ratio": min(ratio, 1.5),
        "status": "measured",
        "source": (
            f"murkit identify thruster on {', '.join(result.files)}: static map K_L = {kl:.5g} N/us, "
            f"K_Q = {kq:.5g} N/us^2 (R^2 = {sm.r2_pwm:.4f}) at {result.source_voltage_V:g} V; "
            f"reverse_ratio {ratio:.4f} from the power-law fit at full command"
        ),
    }


def points_json(result: ThrusterPointsResult) -> dict[str, Any]:
    """The ``thruster_fit.json`` document of a steady-point identification."""
    from murkit.sysid.serialize import fit_json

    pl = result.power_law
    out: dict[str, Any] = {
        "kind": "identify-thruster",
        "input": "steady-point tables",
        "files": list(result.files),
        "notes": list(result.notes),
        "power_law": {
            "law": "tau = s k(V) (max(|PWM - neutral| - e(V), 0) / 100 us)^n(V); log k, e, n quadratic in V - V_nom",
            "model": power_law_entry(result),
            "voltages": list(pl.voltages),
            "rms_fraction_of_peak": {f"{v:g}": r for v, r in pl.rms_fraction.items()},
            "reverse_ratio": {
                f"{v:g}": {"fit": pl.reverse_ratio_fit[v], "data": pl.reverse_ratio_data.get(v)}
                for v in pl.voltages
            },
            "thrust": {d.direction: fit_json(d.fit) for d in pl.thrust_fits},
            "current": {d.direction: fit_json(d.fit) for d in pl.current_fits},
        },
        "source_laws": {
            "voltage_V": result.source_voltage_V,
            "pwm": {
                "law": "tau = K_L dPWM + K_Q |dPWM| dPWM, dPWM = PWM - 1500 us",
                **fit_json(result.static_maps.pwm),
            },
        },
    }
    if result.static_maps.quadratic_rpm is not None:
        out["source_laws"]["quadratic_rpm"] = {
            "law": "tau = K_T0 rho D^4 |n| n, n = RPM / 60",
            **fit_json(result.static_maps.quadratic_rpm),
        }
    if result.rpm_fit is not None:
        out["source_laws"]["rpm_map"] = {
            "law": "|RPM| = a (|PWM - 1500| - 25)^b + c",
            **fit_json(result.rpm_fit.fit),
        }
    return out


def power_law_figure(result: ThrusterPointsResult) -> bytes:
    """Plot the data and the fitted map per voltage and direction, with the residuals below (PNG bytes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from murkit.backend import NUMPY
    from murkit.propulsion.power_law import power_law_thrust

    pl = result.power_law
    fig = Figure(figsize=(6.4, 6.4))
    ax, res = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    grid = np.linspace(1100.0, 1900.0, 401)
    for i, v in enumerate(pl.voltages):
        color = f"C{i % 10}"
        for d in pl.thrust_fits:
            f = d.fit
            sign = 1.0 if d.direction == "forward" else -1.0
            pwm = 1500.0 + sign * f.x[:, 0]
            m = np.abs(f.x[:, 1] - (v - pl.model.nominal_voltage_V)) <= 1e-6
            ax.plot(pwm[m], sign * f.y[m], ".", ms=3, color=color)
            resid = sign * f.y[m] - power_law_thrust(NUMPY, pwm[m], pl.model, v)
            res.plot(pwm[m], resid, ".", ms=3, color=color)
        label = f"{v:g} V (RMS {100.0 * pl.rms_fraction[v]:.2f} % of peak)"
        ax.plot(grid, power_law_thrust(NUMPY, grid, pl.model, v), "-", color=color, lw=1, label=label)
    ax.set_ylabel("thrust (N)")
    ax.set_title("thrust map: data (dots) and power-law fit per voltage and direction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    res.set_xlabel("PWM (us)")
    res.set_ylabel("residual (N)")
    res.grid(alpha=0.3)
    fig.tight_layout()
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
