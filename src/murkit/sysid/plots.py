"""PNG figures of the identification results: fitted curves with confidence bands, excluded points marked.

Each function returns the PNG bytes (matplotlib's object API with the Agg canvas: no global pyplot state), so
the command line can build every figure before it writes anything.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from murkit.sysid.defaults import ROTATIONAL_AXES
from murkit.sysid.free_decay import DecayRecord, FreeDecayFit
from murkit.sysid.pipeline import DragAxisResult, ThrusterResult
from murkit.sysid.thruster_fit import pwm_map_model

DPI = 110
"""Resolution of the figures."""
FIGSIZE = (6.4, 4.4)
"""Figure size, inches."""


def _png(fig: Figure) -> bytes:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def drag_figure(result: DragAxisResult) -> bytes:
    """Plot fused points (95 % error bars), runs, excluded points and the fit with its band."""
    fit = result.fit.fit
    rot = result.axis in ROTATIONAL_AXES
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    runs = [r for r in result.records if r.used and r.speed is not None and r.value is not None]
    run_u = np.array([float(r.speed) for r in runs if r.speed is not None])
    run_f = np.array([float(r.value) for r in runs if r.value is not None])
    ax.plot(run_u, run_f, ".", color="0.6", ms=4, label="runs (steady means)")
    u = np.array([p.speed for p in result.points])
    f = np.array([p.mean for p in result.points])
    err = 1.96 * np.sqrt(np.array([p.variance for p in result.points]))
    inc = fit.included
    ax.errorbar(u[inc], f[inc], yerr=err[inc], fmt="o", color="C0", ms=5, capsize=3, label="fused points")
    if (~inc).any():
        ax.plot(u[~inc], f[~inc], "x", color="C3", ms=9, mew=2, label="excluded")
    top = max(float(np.max(np.abs(u))), 1e-6) * 1.05
    grid = np.linspace(0.0, top, 200) * (1.0 if float(np.mean(u)) >= 0.0 else -1.0)
    y, lo, hi = result.fit.band(grid)
    c1, c2 = fit.params
    ax.plot(grid, y, "-", color="C1", label=f"fit {c1:.4g}|u|u + {c2:.4g}u")
    ax.fill_between(grid, lo, hi, color="C1", alpha=0.25, lw=0, label=f"{fit.confidence:.0%} band")
    ax.set_xlabel("rate q (rad/s)" if rot else "speed u (m/s)")
    ax.set_ylabel("torque (N m)" if rot else "hull drag (N)")
    ax.set_title(f"{result.axis} drag")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def rpm_figure(result: ThrusterResult) -> bytes:
    """Steady ``|RPM|`` vs PWM with the fitted map and its band (forward and mirrored reverse)."""
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    recs = [r for r in (*result.bollard_records, *result.tow_records) if r.used and r.rpm is not None]
    pwm_pts = np.array([float(r.pwm_us) for r in recs if r.pwm_us is not None and r.rpm is not None])
    rpm_pts = np.array([abs(float(r.rpm)) for r in recs if r.pwm_us is not None and r.rpm is not None])
    ax.plot(pwm_pts, rpm_pts, "o", ms=4, label="steady steps")
    fit = result.rpm_fit
    if fit is not None:
        inc = fit.fit.included
        for side in (-1.0, 1.0):
            pwm = fit.neutral_us + side * (fit.dead_zone_us + np.linspace(0.0, 400.0, 150))
            y, lo, hi = fit.band(pwm)
            ax.plot(pwm, y, "-", color="C1", label="fit" if side > 0 else None)
            ax.fill_between(
                pwm,
                lo,
                hi,
                color="C1",
                alpha=0.25,
                lw=0,
                label=f"{fit.fit.confidence:.0%} band" if side > 0 else None,
            )
        if (~inc).any():
            x_exc = fit.fit.x[~inc]
            ax.plot(
                fit.neutral_us + fit.dead_zone_us + x_exc,
                fit.fit.y[~inc],
                "x",
                color="C3",
                ms=9,
                mew=2,
                label="excluded",
            )
        a, b, c = fit.fit.params
        ax.set_title(f"PWM -> RPM: {a:.4g} x^{b:.4g} + {c:.4g}")
    ax.set_xlabel("PWM (us)")
    ax.set_ylabel("|RPM| (rev/min)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def static_maps_figure(result: ThrusterResult) -> bytes:
    """Bollard-pull thrust vs PWM with both static maps and the PWM map's band."""
    sm = result.static_maps
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    recs = [r for r in result.bollard_records if r.used]
    pwm = np.array([r.pwm_us for r in recs], dtype=float)
    tau = np.array([r.value for r in recs], dtype=float)
    ax.plot(pwm, tau, "o", ms=4, label="steady steps")
    if sm is not None:
        order = np.argsort(pwm)
        d = pwm[order] - 1500.0
        ax.plot(
            pwm[order],
            pwm_map_model(sm.pwm.params, d),
            "-",
            color="C1",
            label=f"K_L dPWM + K_Q |dPWM| dPWM (R^2 = {sm.r2_pwm:.4f})",
        )
        g = np.column_stack([d, np.abs(d) * d])
        half = sm.pwm.t_crit * np.sqrt(np.clip(np.einsum("ij,jk,ik->i", g, sm.pwm.cov, g), 0.0, None))
        y = pwm_map_model(sm.pwm.params, d)
        ax.fill_between(pwm[order], y - half, y + half, color="C1", alpha=0.25, lw=0)
        if sm.quadratic_rpm is not None:
            rpm = np.array([r.rpm for r in recs], dtype=float)[order]
            n = rpm / 60.0
            ax.plot(
                pwm[order],
                sm.quadratic_rpm.params[0] * sm.rho * sm.diameter**4 * np.abs(n) * n,
                "--",
                color="C2",
                label=f"K_T rho D^4 |n| n (R^2 = {sm.r2_quadratic_rpm:.4f})",
            )
    ax.set_xlabel("PWM (us)")
    ax.set_ylabel("thrust (N)")
    ax.set_title("static thrust maps (bollard pull)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def kt_figure(result: ThrusterResult) -> bytes:
    """``K_T`` vs ``J`` of the tow steps with the linear fit, its band and excluded points."""
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    kt = result.kt_fit
    if kt is not None:
        J = kt.fit.x
        inc = kt.fit.included
        ax.plot(J[inc], kt.fit.y[inc], "o", ms=4, label="tow steps")
        if (~inc).any():
            ax.plot(J[~inc], kt.fit.y[~inc], "x", color="C3", ms=9, mew=2, label="excluded")
        grid = np.linspace(0.0, max(float(J.max()), 1e-3) * 1.05, 100)
        y, lo, hi = kt.band(grid)
        a0, a1 = kt.fit.params
        ax.plot(grid, y, "-", color="C1", label=f"K_T = {a0:.4g} + ({a1:.4g}) J")
        ax.fill_between(grid, lo, hi, color="C1", alpha=0.25, lw=0, label=f"{kt.fit.confidence:.0%} band")
    ax.set_xlabel("advance ratio J")
    ax.set_ylabel("K_T")
    ax.set_title("thrust coefficient")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def thrust_loss_figure(result: ThrusterResult) -> bytes:
    """Thrust loss vs inflow, one curve with its band per PWM."""
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    lm = result.loss_map
    if lm is not None:
        for k, pwm in enumerate(lm.pwm_us):
            ax.plot(lm.u_a, lm.loss[k], "-o", ms=3, color=f"C{k % 10}", label=f"{pwm:g} us")
            ax.fill_between(lm.u_a, lm.loss_low[k], lm.loss_high[k], color=f"C{k % 10}", alpha=0.2, lw=0)
    ax.set_xlabel("inflow u_a (m/s)")
    ax.set_ylabel("thrust loss per thruster (N)")
    ax.set_title("thrust loss vs (PWM, inflow), 95 % bands")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def free_decay_figure(result: FreeDecayFit, records: Sequence[DecayRecord]) -> bytes:
    """Measured and simulated roll of every run with the fitted parameters, and the residuals.

    The residual panel marks the fitted run's ``confidence`` band of a single residual
    (``+- t s``, ``s^2`` the fit's residual variance): the other runs' residuals should stay inside it too.
    """
    fig = Figure(figsize=(FIGSIZE[0], FIGSIZE[1] * 1.5))
    ax, ax_r = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    theta = result.fit.params
    for k, rec in enumerate(records):
        color = f"C{k % 10}"
        sim = np.asarray(rec.simulate_roll(theta, rec.t))
        tag = " (fitted)" if rec.label == result.fit_run else ""
        short = rec.label.replace("\\", "/").rsplit("/", 1)[-1]
        ax.plot(rec.t, np.rad2deg(rec.roll), ".", ms=2, color=color, label=f"{short}{tag} measured")
        ax.plot(rec.t, np.rad2deg(sim), "-", color=color, lw=1, label="simulated")
        ax_r.plot(rec.t, np.rad2deg(rec.roll - sim), ".", ms=2, color=color)
    ax.axhline(np.rad2deg(result.equilibrium_angle), color="0.4", ls=":", label="equilibrium")
    half = np.rad2deg(result.fit.t_crit * np.sqrt(result.fit.s2))
    ax_r.axhspan(
        -half, half, color="0.5", alpha=0.2, lw=0, label=f"{result.fit.confidence:.0%} of a residual"
    )
    ax.set_ylabel("roll (deg)")
    ax.set_title(
        f"free decay: {', '.join(f'{n} = {v:.4g}' for n, v in zip(result.fit.names, theta, strict=True))}"
    )
    ax.title.set_fontsize(8)
    ax_r.set_xlabel("t (s)")
    ax_r.set_ylabel("residual (deg)")
    for a in (ax, ax_r):
        a.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    ax_r.legend(fontsize=6)
    fig.tight_layout()
    return _png(fig)
