"""Steady segments of tank runs: the settings of their search and what became of each run (spec 03, step 1).

Shared by the drag chain (:mod:`murkit.sysid.drag_pipeline`) and the thruster chain
(:mod:`murkit.sysid.thruster_pipeline`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from murkit.sysid.defaults import (
    DEFAULT_CUTOFF_HZ,
    DEFAULT_MEAN_WINDOW_S,
    DEFAULT_MIN_DURATION_S,
    DEFAULT_SETTLE_S,
)
from murkit.sysid.steady import (
    DEFAULT_N_SIGMA,
    DEFAULT_REL_TOL,
    DEFAULT_SPIKE_SIGMA,
    SteadySegment,
    find_steady_segment,
)


@dataclass(frozen=True, kw_only=True, slots=True)
class SteadyOptions:
    """Settings of :func:`murkit.sysid.steady.find_steady_segment` (see there), plus ``settle_s``.

    ``settle_s`` is dropped after the carriage reaches its set speed
    (:func:`murkit.sysid.steady.drop_settling`).
    """

    cutoff_hz: float = DEFAULT_CUTOFF_HZ
    mean_window_s: float = DEFAULT_MEAN_WINDOW_S
    min_duration_s: float = DEFAULT_MIN_DURATION_S
    n_sigma: float = DEFAULT_N_SIGMA
    rel_tol: float = DEFAULT_REL_TOL
    spike_sigma: float = DEFAULT_SPIKE_SIGMA
    settle_s: float = DEFAULT_SETTLE_S

    def find(self, t: np.ndarray, y: np.ndarray, where: np.ndarray | None) -> SteadySegment:
        """Run :func:`find_steady_segment` with these settings."""
        return find_steady_segment(
            t,
            y,
            where=where,
            cutoff_hz=self.cutoff_hz,
            mean_window_s=self.mean_window_s,
            min_duration_s=self.min_duration_s,
            n_sigma=self.n_sigma,
            rel_tol=self.rel_tol,
            spike_sigma=self.spike_sigma,
        )


DEFAULT_STEADY = SteadyOptions()
"""The default steady-segment settings (the defaults of :mod:`murkit.sysid.defaults`)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class SegmentRecord:
    """What became of one run (or one PWM step of a run).

    Attributes
    ----------
    label : str
        ``file#run`` (``@PWM`` appended for a step).
    used : bool
        False if skipped.
    reason : str
        Why it was skipped ("" when used).
    segment : SteadySegment or None
    speed : float or None
        Mean speed over the segment.
    value : float or None
        Steady mean after bookkeeping (hull drag, or thrust, or the raw force).
    variance : float or None
        Its variance (of the mean).
    pwm_us : float or None
        The step's PWM.
    rpm : float or None
        Mean RPM over the segment.
    rpm_variance : float or None
        Variance of that mean.
    """

    label: str
    used: bool
    reason: str = ""
    segment: SteadySegment | None = None
    speed: float | None = None
    value: float | None = None
    variance: float | None = None
    pwm_us: float | None = None
    rpm: float | None = None
    rpm_variance: float | None = None
