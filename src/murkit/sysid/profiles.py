"""Time profiles of the synthetic tank experiments (:mod:`murkit.sysid.synthetic`).

Raised-cosine steps and bumps (the carriage's speed ramps, the start transient), PWM staircases and their
smoothed level changes (the thrust and RPM transitions of a bollard pull or a thruster tow).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def raised_cosine(t: np.ndarray, t0: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth step 0 -> 1 over ``[t0, t0 + duration]`` and its time derivative.

    Parameters
    ----------
    t : (n,) array
        Times, s.
    t0 : float
        Start of the step, s.
    duration : float
        Length of the step, s.

    Returns
    -------
    value, rate : (n,) arrays
        ``0.5 (1 - cos(pi s))`` with ``s`` clipped to [0, 1], and its derivative, 1/s.
    """
    s = np.clip((t - t0) / duration, 0.0, 1.0)
    value = 0.5 * (1.0 - np.cos(np.pi * s))
    rate = np.where((s > 0.0) & (s < 1.0), 0.5 * np.pi / duration * np.sin(np.pi * s), 0.0)
    return value, rate


def bump(t: np.ndarray, t0: float, duration: float) -> np.ndarray:
    """Raised-cosine bump, 1 at ``t0`` falling to 0 at ``t0 + duration`` (0 outside).

    Parameters
    ----------
    t : (n,) array
        Times, s.
    t0 : float
        Peak of the bump, s.
    duration : float
        Fall time, s.

    Returns
    -------
    (n,) array
    """
    s = (t - t0) / duration
    return np.where((s >= 0.0) & (s <= 1.0), 0.5 * (1.0 + np.cos(np.pi * s)), 0.0)


def staircase(
    levels: Sequence[float], step_s: float, fs: float, lead_s: float = 1.0
) -> tuple[np.ndarray, ...]:
    """Time and logged PWM (piecewise constant, 1500 us during the lead) of a PWM staircase.

    Parameters
    ----------
    levels : sequence of float
        PWM of each step, us.
    step_s : float
        How long each level is held, s.
    fs : float
        Sample rate, Hz.
    lead_s : float
        Neutral (1500 us) lead before the first step, s.

    Returns
    -------
    t, pwm : (n,) arrays
        Sample times (s) and PWM (us).
    """
    total = lead_s + step_s * len(levels)
    t = np.arange(0.0, total, 1.0 / fs)
    pwm = np.full(t.size, 1500.0)
    for k, level in enumerate(levels):
        pwm[t >= lead_s + k * step_s - 1e-9] = level
    return t, pwm


def smooth_levels(t: np.ndarray, pwm: np.ndarray, values: np.ndarray, ramp_s: float) -> np.ndarray:
    """Return the per-sample ``values`` (constant with ``pwm``) with raised-cosine transitions.

    Parameters
    ----------
    t : (n,) array
        Times, s.
    pwm : (n,) array
        Piecewise-constant PWM, us; a transition starts at every sample where it changes.
    values : (n,) array
        Target value of each sample (constant while ``pwm`` is).
    ramp_s : float
        Length of each transition, s.

    Returns
    -------
    (n,) array
    """
    out = np.full(t.size, values[0])
    change = np.flatnonzero(np.diff(pwm) != 0.0) + 1
    for i in change:
        step, _ = raised_cosine(t, t[i], ramp_s)
        out = out + (values[i] - values[i - 1]) * step
    return out
