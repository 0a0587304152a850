"""``murkit compare SIM.csv MEASURED.csv``: score a simulated run against a measured one (spec 00, spec 04).

Prints a table (DTW mean warped distance, Pearson R, MSE, peak-to-peak per signal) and writes
``comparison.json`` and one overlay figure per signal into the output folder (default: ``comparison`` next to
``SIM.csv``). Everything is read and computed before the folder is created, so nothing is written on failure.
The folder is a :class:`murkit.results.RunFolder` (marked as murkit's; ``--force`` clears only murkit's files,
never SIM.csv or MEASURED.csv). Either file may be a Parquet table of the same columns (a run written with
``simulation.output_format: parquet``; a ``.csv`` path whose file is absent reads its ``.parquet`` sibling).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from murkit.cli.common import add_out_arguments
from murkit.errors import MurkitInputError

OUTPUT_FILE: str = "comparison.json"
"""The scores, in the output folder."""

DEFAULT_WINDOW_S: float = 2.0
"""The default DTW window, s: :data:`murkit.validation.compare.DEFAULT_WINDOW_S` (kept here so that building
the parser does not import the validation stack; a test checks the two agree)."""


def register(sub: Any) -> None:
    """Add the ``compare`` subcommand."""
    parser = sub.add_parser(
        "compare",
        help="score a simulated run against a measured one (DTW, Pearson R, MSE)",
        description=(
            "Score a simulated run against a measured one: DTW mean warped distance, Pearson R, "
            "MSE and peak-to-peak per signal, as a table, comparison.json and overlay figures. Measured "
            "velocities "
            "missing from MEASURED.csv are estimated from its x, y, yaw columns (RTS smoother)."
        ),
    )
    parser.add_argument(
        "sim", metavar="SIM.csv", help="simulated trajectory (result-folder columns; .csv or .parquet)"
    )
    parser.add_argument(
        "measured", metavar="MEASURED.csv", help="measured run (same column names; .csv or .parquet)"
    )
    parser.add_argument(
        "--signals", nargs="+", metavar="SIGNAL",
        help="signals <module>.<field> to compare, e.g. A.u A.yaw A.speed A.r (default: attitudes, speeds "
        "and rates present in both runs)",
    )  # fmt: skip
    parser.add_argument("--dt", type=float, help="common grid step, s (default: the coarser run's step)")
    window = parser.add_mutually_exclusive_group()
    window.add_argument(
        "--window-s", type=float, default=DEFAULT_WINDOW_S,
        help=f"DTW warping window, s (default {DEFAULT_WINDOW_S:g} s: linear in the run's length)",
    )  # fmt: skip
    window.add_argument(
        "--no-window", action="store_true",
        help="unconstrained DTW (time quadratic in the run's length, memory bounded; progress on a terminal)",
    )  # fmt: skip
    parser.add_argument(
        "--align-start", action="store_true", help="shift the measured time so that both runs start together"
    )
    parser.add_argument(
        "--marker", nargs=4, action="append", metavar=("MODULE", "X", "Y", "Z"), default=[],
        help="move the simulated MODULE to its tracker marker at body offset X Y Z (m) before comparing",
    )  # fmt: skip
    parser.add_argument(
        "--pos-std", type=float,
        help="tracker position noise, m, for velocities estimated from measured poses (default 0.001)",
    )  # fmt: skip
    parser.add_argument(
        "--yaw-std-deg", type=float,
        help="tracker heading noise, deg, for the yaw rate estimated from measured poses (default 0.3)",
    )  # fmt: skip
    add_out_arguments(parser)
    parser.set_defaults(func=run)


def _markers(items: list[list[str]]) -> dict[str, tuple[float, float, float]]:
    out: dict[str, tuple[float, float, float]] = {}
    for module, *xyz in items:
        try:
            vals = tuple(float(v) for v in xyz)
        except ValueError:
            raise MurkitInputError(
                f"--marker {module}: offsets must be numbers, got {' '.join(xyz)}"
            ) from None
        if not all(math.isfinite(v) for v in vals):
            raise MurkitInputError(f"--marker {module}: offsets must be finite")
        out[module] = (vals[0], vals[1], vals[2])
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``murkit compare``; returns the exit status (bad input raises ``MurkitInputError``)."""
    # imported here: filterpy, dtaidistance and matplotlib would slow down every other murkit command
    from murkit.results import RunFolder, atomic_write_bytes, check_out_dir, write_json
    from murkit.validation.compare import compare_runs, format_table
    from murkit.validation.kalman import HEADING_NOISE, POSITION_NOISE, KinematicNoise
    from murkit.validation.plots import figure_name, overlay_png
    from murkit.validation.readers import read_run_csv

    out = Path(args.out) if args.out else Path(args.sim).parent / "comparison"
    check_out_dir(out, force=args.force)
    sim = read_run_csv(args.sim)
    measured = read_run_csv(args.measured)
    shift = float(sim["t"][0] - measured["t"][0]) if args.align_start else 0.0
    noise_pos, noise_yaw = POSITION_NOISE, HEADING_NOISE
    if args.pos_std is not None:
        noise_pos = KinematicNoise(measurement_std=args.pos_std, accel_psd=POSITION_NOISE.accel_psd)
    if args.yaw_std_deg is not None:
        noise_yaw = KinematicNoise(
            measurement_std=math.radians(args.yaw_std_deg), accel_psd=HEADING_NOISE.accel_psd
        )
    comparison = compare_runs(
        sim,
        measured,
        args.signals,
        dt=args.dt,
        window_s=None if args.no_window else args.window_s,
        measured_time_shift=shift,
        marker_offsets=_markers(args.marker),
        position_noise=noise_pos,
        heading_noise=noise_yaw,
        sim_file=args.sim,
        measured_file=args.measured,
        progress=sys.stderr.isatty(),
    )
    figures = {figure_name(s.signal): overlay_png(comparison, s) for s in comparison.signals}
    document = {
        "kind": "compare",
        "sim": str(args.sim),
        "measured": str(args.measured),
        **comparison.to_dict(),
        "figures": list(figures),
    }
    inputs = [args.sim, args.measured]
    with RunFolder.create(out, command="compare", force=args.force, inputs=inputs) as folder:
        for name, png in figures.items():
            atomic_write_bytes(folder.path / name, png)
        write_json(folder.path / OUTPUT_FILE, document)
        folder.finish("completed", 0, summary=False)
    sys.stdout.write(format_table(comparison) + "\n")
    sys.stdout.write(f"wrote {folder.path / OUTPUT_FILE} and {len(figures)} figure(s)\n")
    return 0
