"""Validation against measured motion (spec 04): marker kinematics, velocities, alignment, similarity.

- :mod:`~murkit.validation.markers`: lever-arm transform of simulated output to the tracker's marker.
- :mod:`~murkit.validation.kalman`: constant-velocity Kalman filter (Joseph form) and RTS smoother.
- :mod:`~murkit.validation.align`: timestamps, zero-order hold and linear resampling onto one grid.
- :mod:`~murkit.validation.similarity`: DTW with the mean warped distance, Pearson R, MSE, peak-to-peak.
- :mod:`~murkit.validation.readers`: measured runs from CSV and from ROS 1 / ROS 2 bags.
- :mod:`~murkit.validation.compare`: per-signal scores of a simulated against a measured run.
"""

from murkit.validation.align import align_commands_and_poses, common_grid, resample_linear, resample_zoh
from murkit.validation.compare import Comparison, SignalComparison, compare_runs, format_table
from murkit.validation.kalman import (
    KinematicEstimate,
    KinematicNoise,
    estimate_planar_motion,
    kalman_filter_cv,
    rts_smoother_cv,
)
from murkit.validation.markers import marker_columns, marker_position, marker_velocity
from murkit.validation.readers import bag_run_columns, read_bag_commands, read_bag_poses, read_run_csv
from murkit.validation.similarity import DtwResult, PearsonResult, dtw, mse, peak_to_peak, pearson

__all__ = [
    "Comparison",
    "DtwResult",
    "KinematicEstimate",
    "KinematicNoise",
    "PearsonResult",
    "SignalComparison",
    "align_commands_and_poses",
    "bag_run_columns",
    "common_grid",
    "compare_runs",
    "dtw",
    "estimate_planar_motion",
    "format_table",
    "kalman_filter_cv",
    "marker_columns",
    "marker_position",
    "marker_velocity",
    "mse",
    "peak_to_peak",
    "pearson",
    "read_bag_commands",
    "read_bag_poses",
    "read_run_csv",
    "resample_linear",
    "resample_zoh",
    "rts_smoother_cv",
]
