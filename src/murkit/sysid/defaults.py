"""Default settings of the identification chain.

A module without heavy imports: the CLI reads them when it builds its parser, for every ``murkit`` command.
"""

from __future__ import annotations

DEFAULT_CUTOFF_HZ = 2.0
"""Default low-pass cut-off, Hz (well above a plateau's content, well below load-cell noise)."""
DEFAULT_MEAN_WINDOW_S = 0.25
"""Default moving-mean window, s."""
DEFAULT_MIN_DURATION_S = 1.0
"""A plateau shorter than this is not a steady segment, s."""
DEFAULT_SETTLE_S = 1.0
"""Time dropped after the carriage reaches its set speed before a plateau may start, s (wake build-up)."""
DEFAULT_CONFIDENCE = 0.95
"""Confidence level of every interval (spec 03: 95 %)."""
DEFAULT_OUTLIER_ALPHA = 0.01
"""Family-wise false-exclusion probability of the outlier rule (a point must be clearly wrong)."""
TRANSLATIONAL_AXES: tuple[str, ...] = ("surge", "sway", "heave")
"""Axes whose drag is a force (N) against a speed (m/s); the towing bracket's drag applies."""
ROTATIONAL_AXES: tuple[str, ...] = ("roll", "pitch", "yaw")
"""Axes whose drag is a torque (N m) against a rate (rad/s); a rotating rig, no bracket by default."""
DEFAULT_R2_FLOOR = 0.9
"""Smallest ``R^2`` a fit may have before it is refused as not physical (issue 16)."""
