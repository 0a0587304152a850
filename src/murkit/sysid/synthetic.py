"""Seeded synthetic tank data with known truth (spec 03, "Identification from tank experiments").

"The toolkit ships small synthetic data sets made by its own simulator with realistic noise (documented
seeds)": here is how murkit's are made.

Towing tank (:func:`towing_dataset`), for surge, heave (table P4 coefficients, P6 bracket) and pitch (a
rotating rig: rate in rad/s, torque in N m, no bracket). Each run:

- carriage speed: at rest for 1 s, a raised-cosine acceleration over 1.5 s to the set speed, held, a
  raised-cosine deceleration over 1.5 s ending 0.5 s before the end; encoder noise on the logged speed;
- true force (drag positive): ``(c1 |u| u + c2 u)(1 + e_run) + (m + m_a) du/dt + f_B(u)``, a start transient
  after reaching speed (wake build-up: a raised-cosine overshoot of 15 % of the steady drag over 1 s), and a
  slow fluctuation (``fluctuation`` x steady drag, 0.6 Hz, random phase) scaled by ``(u / U)^2``; ``e_run`` is
  a run-to-run scatter (relative standard deviation ``run_to_run``);
- split over the rig (translational axes): wire tension ``f_m3 = 5 N + 0.2 |f_D|`` at ``phi = 30 deg``,
  ``f_m1 + f_m2 = f_D + f_m3 cos(phi)`` shared 55 / 45; each sensor gets its own white Gaussian noise
  (load cells 0.25 N, strain gauge 0.4 N). The rotating rig logs the combined torque ``f_total`` with 3 mN m
  noise.

Anomalies (``anomalies=True``): surge has one extra single run at 0.575 m/s with a +4 N tare error on load
cell 1 (the outlier rule excludes its point); heave has a +30 N one-sample spike in a plateau (the despiking
rule removes it); pitch has one aborted run (stopped 1.2 s after reaching speed: no steady segment, skipped).

Bollard pull (:func:`bollard_dataset`): a hull-mounted thruster (table P2 static map
``tau = K_L dPWM + K_Q |dPWM| dPWM``, or the quadratic-RPM map with ``thrust_model="kt"``), RPM from the table
P6 map, PWM staircase 1100 ... 1900 us in 50 us steps outside the dead zone, 4 s per step, raised-cosine
transitions of 0.3 s, noise 0.3 N and 15 rev/min.

Thruster tow (:func:`thruster_tow_dataset`): the BlueROV hull (table P4 surge drag) with its four vectored
horizontal T200s at 45 deg to the tow axis, all at the same PWM, towed at 0 ... 1 m/s; per run a PWM staircase
1600, 1700, 1800, 1900 us (4 s each) after the start; thrust per thruster
``rho D^4 n^2 (0.289 - 0.24 J)``, ``J = u cos45 / (n D)``, RPM from the table P6 map.

Free decay (:func:`decay_dataset`): the sphere pair of table P3 (:mod:`murkit.sysid.decay_rig`: two
``sphere-hull`` presets on a 0.596 m rod, hull B rolled 90 deg) simulated by murkit (compiled RK4 at a
reference step of 0.01 s, ten times finer than the fit's) from ``theta`` = :data:`DECAY_TRUTH`, released at
rest from hull-A rolls :data:`DECAY_RELEASES_DEG`, 30 s each, sampled at 10 Hz; the tracker's roll noise is
white Gaussian, 0.2 deg (a motion-capture system's attitude noise on a small rigid body). The release angle
is logged as ``roll0_deg`` (the angle the rig was held at).

Regenerate the shipped files (``src/murkit/sysid/data``) with::

    python -m murkit.sysid.synthetic --out src/murkit/sysid/data
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from murkit.results import atomic_write_text
from murkit.sysid.bookkeeping import NO_BRACKET, BracketDrag
from murkit.sysid.decay_rig import DecayRig, load_rig
from murkit.sysid.decay_simulation import simulate_decay
from murkit.sysid.profiles import bump, raised_cosine, smooth_levels, staircase

# --- truth (spec 06 tables P2, P4, P6; spec 07 item 1) ------------------------------------------------------
P4_DRAG: dict[str, tuple[float, float]] = {
    "surge": (34.96, 0.0),
    "heave": (74.23, 0.19),
    "pitch": (0.028, 0.287),
}
"""Table P4 (quadratic, linear) of the measured axes: kg/m, kg/s (pitch kg m^2, kg m^2/s)."""
P4_INERTIA: dict[str, float] = {"surge": 11.4 + 2.6, "heave": 11.4 + 13.3, "pitch": 0.245 + 0.0173}
"""Rigid plus added inertia of each axis: mass 11.4 kg and I_yy 0.245 kg m^2 (spec 07, assumed) + table P4."""
P6_BRACKET = BracketDrag()
"""Table P6 bracket drag of the towing rig."""
P2_STATIC_MAP = (3.123e-2, 2.52e-4)
"""Table P2 / spec 03 hull-mounted T200: ``K_L`` N/us, ``K_Q`` N/us^2."""
P6_RPM_MAP = (194.52, 0.4924, 299.98)
"""Table P6 ``RPM = a (PWM - 1525)^b + c``."""
P6_KT = (0.289, -0.24)
"""Table P6 ``K_T = alpha0 + alpha1 J``."""
P6_DIAMETER = 0.076
"""T200 propeller diameter, m."""
BOLLARD_KT0 = 0.289
"""Thrust coefficient of the quadratic-RPM bollard variant (``thrust_model="kt"``)."""
BOLLARD_STEP_S = 4.0
"""Duration of each bollard-pull PWM step, s."""
RHO_FRESH = 1000.0
"""Tank water density, kg/m^3."""
PHI_DEG = 30.0
"""Wire angle of the rig's strain gauge, deg."""
TOW_THRUSTERS = 4
"""Engaged thrusters in the thruster tow (the BlueROV's horizontal ones)."""
TOW_AXIS_COS = math.cos(math.radians(45.0))
"""Cosine between their axes and the tow (surge) axis."""

TOW_SPEEDS: dict[str, tuple[float, ...]] = {
    "surge": (0.2, 0.35, 0.5, 0.65, 0.8),
    "heave": (0.2, 0.35, 0.5, 0.65, 0.8),
    "pitch": (0.2, 0.4, 0.6, 0.8, 1.0),
}
"""Set speeds of the towing data sets (m/s; pitch rad/s)."""
SEEDS: dict[str, int] = {
    "surge": 3101,
    "heave": 3102,
    "pitch": 3103,
    "bollard": 3201,
    "thruster_tow": 3202,
    "free_decay": 3301,
}
"""Seeds of the shipped data sets."""
FILES: dict[str, str] = {
    "surge": "tow_surge.csv",
    "heave": "tow_heave.csv",
    "pitch": "tow_pitch.csv",
    "bollard": "bollard_pull.csv",
    "thruster_tow": "tow_thrusters.csv",
    "free_decay": "free_decay.csv",
}
"""File names of the shipped data sets."""
DECAY_TRUTH = (0.0025, -0.0114, 3.8, 0.67)
"""``theta = [r_b,y m, r_b,z m, D_|v|v kg/m, D_v kg/s]`` of the free-decay set: table P2's CoB height
(``BG_z`` = 11.4 mm, the sphere-hull preset's assumption) with a 2.5 mm lateral offset (ballast off
centre) and table P3's translational damping."""
DECAY_RELEASES_DEG = (0.0, 25.0, -100.0)
"""Release rolls of hull A, deg (the equilibrium is -57.4 deg: swings of 57, 82 and 43 deg)."""
DECAY_DURATION_S = 30.0
"""Length of each free-decay record, s (about 3.5 periods)."""
DECAY_FS = 10.0
"""Tracker sample rate of the free-decay set, Hz."""
DECAY_NOISE_DEG = 0.2
"""Roll noise of the tracker, deg (standard deviation)."""
DECAY_REFERENCE_DT = 0.01
"""Integration step that makes the free-decay set, s (the fit steps at 0.1 s)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class TowNoise:
    """Noise of the towing rig (defaults: low-cost load cells; see the module docstring).

    Attributes
    ----------
    load_cell : float
        White noise of each load cell, N.
    strain_gauge : float
        White noise of the strain gauge, N.
    torque : float
        White noise of the rotating rig's torque, N m.
    speed : float
        Encoder noise of the logged speed, m/s (rad/s).
    run_to_run : float
        Relative standard deviation of the drag from run to run.
    fluctuation : float
        Relative amplitude of the slow force fluctuation.
    rpm : float
        Noise of the logged RPM, rev/min.
    """

    load_cell: float = 0.25
    strain_gauge: float = 0.4
    torque: float = 0.003
    speed: float = 0.0005
    run_to_run: float = 0.01
    fluctuation: float = 0.005
    rpm: float = 15.0


def tow_run(
    *,
    speed: float,
    drag: tuple[float, float],
    inertia: float,
    rotational: bool,
    rng: np.random.Generator | None,
    noise: TowNoise | None = TowNoise(),
    bracket: BracketDrag = P6_BRACKET,
    fs: float = 20.0,
    hold_s: float = 7.5,
    phi_deg: float = PHI_DEG,
    abort_after_s: float | None = None,
) -> dict[str, np.ndarray]:
    """One towing run (module docstring).

    Parameters
    ----------
    speed : float
        Set speed, m/s (rad/s if ``rotational``).
    drag : (float, float)
        True ``(c1, c2)``.
    inertia : float
        Rigid plus added mass (or inertia) of the axis.
    rotational : bool
        A rotating rig: logs ``f_total`` (N m), no bracket.
    rng : numpy Generator or None
        Random source (None with ``noise=None``).
    noise : TowNoise or None
        None: exact data (no noise, no scatter, no fluctuation).
    bracket : BracketDrag
        Added on translational axes.
    fs : float
        Sample rate, Hz.
    hold_s : float
        Time at the set speed, s.
    phi_deg : float
        Wire angle, deg.
    abort_after_s : float, optional
        The carriage stops this long after reaching speed (an aborted run).

    Returns
    -------
    dict of column name to (n,) array
        ``t, speed, f_m1, f_m2, f_m3, phi_deg`` or ``t, speed, f_total``.
    """
    t_acc0, acc_s, dec_s = 1.0, 1.5, 1.5
    t_reach = t_acc0 + acc_s
    hold = hold_s if abort_after_s is None else abort_after_s
    t_dec0 = t_reach + hold
    duration = t_dec0 + dec_s + 0.5
    t = np.arange(0.0, duration, 1.0 / fs)
    up, up_rate = raised_cosine(t, t_acc0, acc_s)
    down, down_rate = raised_cosine(t, t_dec0, dec_s)
    u = speed * (up - down)
    u_dot = speed * (up_rate - down_rate)
    c1, c2 = drag
    steady = c1 * abs(speed) * speed + c2 * speed
    scatter = 1.0
    fluct = np.zeros_like(t)
    if noise is not None:
        assert rng is not None
        scatter = 1.0 + noise.run_to_run * rng.standard_normal()
        phase = rng.uniform(0.0, 2.0 * np.pi)
        fluct = noise.fluctuation * steady * np.sin(2.0 * np.pi * 0.6 * t + phase) * (u / speed) ** 2
    f = (c1 * np.abs(u) * u + c2 * u) * scatter + inertia * u_dot + fluct
    f = f + 0.15 * steady * bump(t, t_reach, 1.0)
    if not rotational:
        f = f + bracket.force(u)
    u_log = u + (noise.speed * rng.standard_normal(t.size) if noise is not None and rng is not None else 0.0)
    if rotational:
        total = f + (
            noise.torque * rng.standard_normal(t.size) if noise is not None and rng is not None else 0.0
        )
        return {"t": t, "speed": u_log, "f_total": total}
    cols = _rig_sensors(f, phi_deg, noise, rng)
    return {"t": t, "speed": u_log, **cols, "phi_deg": np.full(t.size, phi_deg)}


def _rig_sensors(
    f: np.ndarray, phi_deg: float, noise: TowNoise | None, rng: np.random.Generator | None
) -> dict[str, np.ndarray]:
    """The axial force split over the translational rig's sensors, with their noise (module docstring).

    Parameters
    ----------
    f : (n,) array
        Force along the tow axis, N (drag positive).
    phi_deg : float
        Wire angle of the strain gauge, deg.
    noise : TowNoise or None
        Sensor noise; None (or no ``rng``): exact readings.
    rng : numpy Generator or None
        Random source; draws the load cells' then the strain gauge's noise.

    Returns
    -------
    dict with ``f_m1, f_m2, f_m3`` (n,) arrays, N
    """
    f_m3 = 5.0 + 0.2 * np.abs(f)
    pair = f + f_m3 * math.cos(math.radians(phi_deg))
    cols = {"f_m1": 0.55 * pair, "f_m2": 0.45 * pair, "f_m3": f_m3}
    if noise is not None and rng is not None:
        cols["f_m1"] = cols["f_m1"] + noise.load_cell * rng.standard_normal(f.size)
        cols["f_m2"] = cols["f_m2"] + noise.load_cell * rng.standard_normal(f.size)
        cols["f_m3"] = cols["f_m3"] + noise.strain_gauge * rng.standard_normal(f.size)
    return cols


def _stack(runs: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate runs into one table with a ``run`` column (1-based)."""
    out: dict[str, list[np.ndarray]] = {"run": []}
    for k, run in enumerate(runs, start=1):
        out["run"].append(np.full(run["t"].size, float(k)))
        for name, col in run.items():
            out.setdefault(name, []).append(col)
    return {name: np.concatenate(cols) for name, cols in out.items()}


def towing_dataset(
    axis: str,
    *,
    seed: int | None = None,
    noise: TowNoise | None = TowNoise(),
    anomalies: bool = True,
    speeds: Sequence[float] | None = None,
    repeats: int = 3,
    drag: tuple[float, float] | None = None,
    fs: float = 20.0,
) -> dict[str, np.ndarray]:
    """Repeated towing runs of one axis from table P4 (module docstring).

    Parameters
    ----------
    axis : str
        ``surge``, ``heave`` or ``pitch``.
    seed : int, optional
        Default :data:`SEEDS` of the axis.
    noise : TowNoise or None
        None: exact data.
    anomalies : bool
        Add the axis's anomaly (module docstring).
    speeds : sequence of float, optional
        Default :data:`TOW_SPEEDS`.
    repeats : int
        Runs per speed.
    drag : (c1, c2), optional
        Default table P4.
    fs : float
        Sample rate, Hz.

    Returns
    -------
    dict of column name to (n,) array (a ``run`` column labels the runs)
    """
    if axis not in P4_DRAG:
        raise ValueError(f"no towing data for axis '{axis}' (have: {', '.join(P4_DRAG)})")
    rng = np.random.default_rng(SEEDS[axis] if seed is None else seed)
    truth = P4_DRAG[axis] if drag is None else drag
    rotational = axis == "pitch"
    kw = {
        "drag": truth,
        "inertia": P4_INERTIA[axis],
        "rotational": rotational,
        "noise": noise,
        "bracket": NO_BRACKET if rotational else BracketDrag(),
        "fs": fs,
    }
    runs = []
    for u in TOW_SPEEDS[axis] if speeds is None else speeds:
        for _ in range(repeats):
            runs.append(tow_run(speed=u, rng=rng, **kw))  # type: ignore[arg-type]
    if anomalies:
        if axis == "surge":
            bad = tow_run(speed=0.575, rng=rng, **kw)  # type: ignore[arg-type]
            bad["f_m1"] = bad["f_m1"] + 4.0
            runs.append(bad)
        elif axis == "heave":
            run = runs[len(runs) // 2]
            k = int(np.searchsorted(run["t"], 6.0))
            run["f_m1"] = run["f_m1"].copy()
            run["f_m1"][k] += 30.0
        elif axis == "pitch":
            runs.append(tow_run(speed=0.5, rng=rng, abort_after_s=1.2, **kw))  # type: ignore[arg-type]
    return _stack(runs)


def rpm_of_pwm(pwm_us: np.ndarray) -> np.ndarray:
    """Table P6 map, signed (0 in the dead zone), rev/min."""
    pwm = np.asarray(pwm_us, dtype=float)
    x = np.abs(pwm - 1500.0) - 25.0
    a, b, c = P6_RPM_MAP
    mag = a * np.clip(x, 0.0, None) ** b + c
    return np.asarray(np.where(x > 0.0, np.sign(pwm - 1500.0) * mag, 0.0))


def bollard_dataset(
    *,
    seed: int | None = None,
    noise: TowNoise | None = TowNoise(),
    thrust_model: str = "pwm",
    fs: float = 20.0,
    thrust_sigma: float = 0.3,
    static_map: tuple[float, float] = P2_STATIC_MAP,
    step_s: float = BOLLARD_STEP_S,
) -> dict[str, np.ndarray]:
    """Bollard pull of a hull-mounted thruster, PWM staircase (module docstring).

    Parameters
    ----------
    seed : int, optional
        Default :data:`SEEDS` ``["bollard"]``.
    noise : TowNoise or None
        RPM noise from it; None: exact data.
    thrust_model : str
        ``"pwm"`` (table P2 map) or ``"kt"`` (``tau = 0.289 rho D^4 |n| n``).
    fs : float
        Sample rate, Hz.
    thrust_sigma : float
        Thrust noise, N.
    static_map : (K_L, K_Q)
        The PWM map's coefficients.
    step_s : float
        How long each PWM level is held, s.

    Returns
    -------
    dict with ``t, pwm_us, rpm, thrust``
    """
    rng = np.random.default_rng(SEEDS["bollard"] if seed is None else seed)
    levels = [float(p) for p in range(1100, 1901, 50) if abs(p - 1500) > 25]
    t, pwm = staircase(levels, step_s, fs)
    rpm_target = rpm_of_pwm(pwm)
    if thrust_model == "pwm":
        d = pwm - 1500.0
        k_l, k_q = static_map
        tau_target = np.where(np.abs(d) > 25.0, k_l * d + k_q * np.abs(d) * d, 0.0)
    elif thrust_model == "kt":
        n = rpm_target / 60.0
        tau_target = BOLLARD_KT0 * RHO_FRESH * P6_DIAMETER**4 * np.abs(n) * n
    else:
        raise ValueError(f"thrust_model must be 'pwm' or 'kt', got {thrust_model!r}")
    rpm = smooth_levels(t, pwm, rpm_target, 0.3)
    thrust = smooth_levels(t, pwm, tau_target, 0.3)
    if noise is not None:
        rpm = rpm + noise.rpm * rng.standard_normal(t.size)
        thrust = thrust + thrust_sigma * rng.standard_normal(t.size)
    return {"t": t, "pwm_us": pwm, "rpm": rpm, "thrust": thrust}


def thrust_per_thruster(pwm_us: np.ndarray, u_a: np.ndarray | float) -> np.ndarray:
    """Table P6 propeller law ``rho D^4 n^2 (alpha0 + alpha1 J)``, N, forward PWMs; arrays broadcast."""
    n = rpm_of_pwm(pwm_us) / 60.0
    a0, a1 = P6_KT
    with np.errstate(divide="ignore", invalid="ignore"):
        J = np.where(n > 0.0, np.asarray(u_a) / (n * P6_DIAMETER), 0.0)
    return np.asarray(RHO_FRESH * P6_DIAMETER**4 * n**2 * (a0 + a1 * J))


def thruster_tow_dataset(
    *,
    seed: int | None = None,
    noise: TowNoise | None = TowNoise(),
    speeds: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0),
    levels: Sequence[float] = (1600.0, 1700.0, 1800.0, 1900.0),
    fs: float = 20.0,
) -> dict[str, np.ndarray]:
    """Towing runs with the four horizontal thrusters engaged (module docstring).

    Parameters
    ----------
    seed : int, optional
        Default :data:`SEEDS` ``["thruster_tow"]``.
    noise : TowNoise or None
        None: exact data.
    speeds : sequence of float
        Tow speeds, m/s.
    levels : sequence of float
        PWM staircase, us.
    fs : float
        Sample rate, Hz.

    Returns
    -------
    dict with ``run, t, speed, pwm_us, rpm, f_m1, f_m2, f_m3, phi_deg``
    """
    rng = np.random.default_rng(SEEDS["thruster_tow"] if seed is None else seed)
    c1, c2 = P4_DRAG["surge"]
    bracket = BracketDrag()
    runs = []
    for speed in speeds:
        t_acc0, acc_s, step_s = 1.0, 1.5, 4.0
        lead = t_acc0 + acc_s + 1.5
        t, pwm = staircase(levels, step_s, fs, lead_s=lead)
        t = np.concatenate([t, t[-1] + np.arange(1, round(2.0 * fs) + 1) / fs])
        pwm = np.concatenate([pwm, np.full(t.size - pwm.size, 1500.0)])
        up, up_rate = raised_cosine(t, t_acc0, acc_s)
        down, down_rate = raised_cosine(t, t[-1] - 1.6, 1.5)
        u = speed * (up - down)
        u_dot = speed * (up_rate - down_rate)
        tau_levels = TOW_THRUSTERS * TOW_AXIS_COS * thrust_per_thruster(pwm, speed * TOW_AXIS_COS)
        tau = smooth_levels(t, pwm, tau_levels, 0.3)
        rpm = smooth_levels(t, pwm, rpm_of_pwm(pwm), 0.3)
        f = c1 * np.abs(u) * u + c2 * u + P4_INERTIA["surge"] * u_dot + bracket.force(u) - tau
        cols = _rig_sensors(f, PHI_DEG, noise, rng)
        u_log = u.copy()
        if noise is not None:
            u_log = u_log + noise.speed * rng.standard_normal(t.size)
            rpm = rpm + noise.rpm * rng.standard_normal(t.size)
        runs.append(
            {"t": t, "speed": u_log, "pwm_us": pwm, "rpm": rpm, **cols, "phi_deg": np.full(t.size, PHI_DEG)}
        )
    return _stack(runs)


def decay_dataset(
    *,
    seed: int | None = None,
    noise_deg: float | None = DECAY_NOISE_DEG,
    theta: Sequence[float] = DECAY_TRUTH,
    releases_deg: Sequence[float] = DECAY_RELEASES_DEG,
    duration: float = DECAY_DURATION_S,
    fs: float = DECAY_FS,
    dt: float = DECAY_REFERENCE_DT,
    rig: DecayRig | None = None,
) -> dict[str, np.ndarray]:
    """Free decays of the sphere pair simulated by murkit (module docstring).

    Parameters
    ----------
    seed : int, optional
        Default :data:`SEEDS` ``["free_decay"]``.
    noise_deg : float or None
        Tracker noise, deg; None: exact data.
    theta : (4,) sequence
        ``[r_b,y, r_b,z, D_|v|v, D_v]``.
    releases_deg : sequence of float
        Release roll of hull A per run, deg.
    duration : float
        Record length, s.
    fs : float
        Sample rate, Hz.
    dt : float
        Largest integration step, s.
    rig : DecayRig, optional
        Default: two ``sphere-hull`` presets on the P3 rod (:func:`murkit.sysid.decay_rig.load_rig`).

    Returns
    -------
    dict with ``run, t, roll_deg, roll0_deg``
    """
    rng = np.random.default_rng(SEEDS["free_decay"] if seed is None else seed)
    base = load_rig() if rig is None else rig
    base = dataclasses.replace(base, dt=dt)
    t = np.arange(0.0, duration + 0.5 / fs, 1.0 / fs)
    runs = []
    for phi0_deg in releases_deg:
        roll = simulate_decay(base, np.asarray(theta, dtype=float), math.radians(phi0_deg), t)
        roll_deg = np.rad2deg(roll)
        if noise_deg is not None:
            roll_deg = roll_deg + noise_deg * rng.standard_normal(t.size)
        runs.append({"t": t, "roll_deg": roll_deg, "roll0_deg": np.full(t.size, float(phi0_deg))})
    return _stack(runs)


# --- files --------------------------------------------------------------------------------------------------
_FORMATS: dict[str, str] = {"run": "%d", "t": "%.3f", "pwm_us": "%.0f", "phi_deg": "%g", "roll0_deg": "%g"}
_DEFAULT_FORMAT = "%.6g"


def table_text(columns: dict[str, np.ndarray]) -> str:
    """CSV text of a table (header row; ``%.6g`` except run, time, PWM and angle columns)."""
    names = list(columns)
    lines = [",".join(names)]
    n = columns[names[0]].size
    fmts = [_FORMATS.get(c, _DEFAULT_FORMAT) for c in names]
    cols = [columns[c] for c in names]
    for i in range(n):
        lines.append(
            ",".join(f % (float(c[i]) if f != "%d" else int(c[i])) for f, c in zip(fmts, cols, strict=True))
        )
    return "\n".join(lines) + "\n"


def write_table(path: str | Path, columns: dict[str, np.ndarray]) -> None:
    """Write a table as CSV (atomically)."""
    atomic_write_text(path, table_text(columns))


def write_datasets(out_dir: str | Path) -> list[Path]:
    """Write every shipped data set (default seeds) into ``out_dir``; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for axis in ("surge", "heave", "pitch"):
        path = out / FILES[axis]
        write_table(path, towing_dataset(axis))
        written.append(path)
    tables = (
        ("bollard", bollard_dataset()),
        ("thruster_tow", thruster_tow_dataset()),
        ("free_decay", decay_dataset()),
    )
    for key, table in tables:
        path = out / FILES[key]
        write_table(path, table)
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m murkit.sysid.synthetic --out DIR``: regenerate the shipped data sets."""
    parser = argparse.ArgumentParser(
        prog="python -m murkit.sysid.synthetic", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", required=True, help="folder to write the CSV files into")
    args = parser.parse_args(argv)
    for path in write_datasets(args.out):
        sys.stdout.write(f"{path}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
