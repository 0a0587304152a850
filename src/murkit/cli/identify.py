"""``murkit identify drag|thruster|free-decay DATA... --out DIR``: tank-test identification (spec 03).

Writes into ``DIR`` (refused if it exists and is not empty, unless ``--force``): the parameters with their
intervals as JSON (``drag_fit.json`` / ``thruster_fit.json`` / ``free_decay_fit.json``), a preset file the
simulator loads (``preset.yaml``), PNG figures with confidence bands and excluded points marked, and
``summary.json``. Everything is computed and rendered before the folder is touched, so nothing is written on
failure.

``DATA`` items are CSV files (columns documented in :mod:`murkit.sysid.data`), written ``KEY=PATH`` or plain
``PATH``: for ``drag`` the key is the axis (``surge=tow_surge.csv``; a plain path takes ``--axis``), for
``thruster`` it is ``bollard`` or ``tow`` (a plain path is ``bollard``); ``free-decay`` takes plain paths
(every run of every file, in order; ``--fit-run`` picks the one fitted, the others are scored).

``free-decay`` fits ``theta = [r_b,y, r_b,z, D_|v|v, D_v]`` of the two hulls of the free-decay rig
(:mod:`murkit.sysid.decay_rig`: a hull preset twice, on a rod, hull B rolled about x) by least squares on
murkit's morphology simulator, from the pendulum-equation guess unless ``--theta0`` is given.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from murkit.cli.common import add_out_arguments
from murkit.errors import DataError, MurkitInputError
from murkit.sysid.defaults import (
    DEFAULT_CUTOFF_HZ,
    DEFAULT_MEAN_WINDOW_S,
    DEFAULT_MIN_DURATION_S,
    DEFAULT_OUTLIER_ALPHA,
    DEFAULT_R2_FLOOR,
    DEFAULT_SETTLE_S,
    ROTATIONAL_AXES,
    TRANSLATIONAL_AXES,
)

# The numerical modules (scipy, matplotlib) are imported inside the commands: building the parser happens
# for every murkit command and must stay light.

AXES = TRANSLATIONAL_AXES + ROTATIONAL_AXES
DEFAULT_DRAG_BASE = "bluerov-tank"
DEFAULT_THRUSTER_BASE_TOW = "bluerov-tank"
DEFAULT_THRUSTER_BASE_BOLLARD = "sphere-thruster"
DEFAULT_DECAY_HULL = "sphere-hull"
DEFAULT_DECAY_ROD_M = 0.596
DEFAULT_DECAY_MOUNT_DEG = 90.0
DEFAULT_DECAY_DT = 0.1
DEFAULT_DECAY_AXES = "surge,sway,heave"
DESCRIPTION = (
    "Identify a vehicle's parameters from tank tests: drag laws from towing runs (drag), PWM-to-thrust maps "
    "from bollard and towed runs (thruster), or buoyancy and drag of two hulls from free-decay runs "
    "(free-decay). Writes the fitted values with their 95 % intervals, a preset file the simulator loads, "
    "figures and summary.json into --out DIR; nothing is written when the fit fails."
)
"""What ``murkit identify --help`` says."""


def register(sub: Any) -> None:
    """Add the ``identify`` subcommand and its ``drag``, ``thruster`` and ``free-decay`` kinds."""
    parser = sub.add_parser(
        "identify",
        help="identify drag, thruster maps or free-decay parameters from tank data",
        description=DESCRIPTION,
    )
    kinds = parser.add_subparsers(dest="kind", metavar="KIND")
    _add_drag(kinds)
    _add_thruster(kinds)
    _add_free_decay(kinds)
    parser.set_defaults(func=_no_kind)


def _add_drag(kinds: Any) -> None:
    """The ``drag`` kind's parser."""
    drag = kinds.add_parser("drag", help="drag law c1|u|u + c2 u per axis from towing-tank runs")
    drag.add_argument("data", nargs="+", metavar="DATA", help="AXIS=FILE.csv or FILE.csv (with --axis)")
    drag.add_argument("--axis", choices=AXES, help="axis of DATA items given without AXIS=")
    drag.add_argument(
        "--exclude-speed",
        action="append",
        default=[],
        metavar="[AXIS=]U",
        help="exclude the fused point at speed U (m/s or rad/s) from the fit; repeatable",
    )
    drag.add_argument(
        "--base-preset",
        default=DEFAULT_DRAG_BASE,
        help=f"preset (name or .yaml) the identified coefficients go into (default {DEFAULT_DRAG_BASE})",
    )
    drag.add_argument(
        "--min-r2",
        type=float,
        default=DEFAULT_R2_FLOOR,
        help=f"R^2 floor of the drag fits (default {DEFAULT_R2_FLOOR})",
    )
    _common_arguments(drag)
    drag.set_defaults(func=run)


def _add_thruster(kinds: Any) -> None:
    """The ``thruster`` kind's parser."""
    thr = kinds.add_parser("thruster", help="PWM->RPM map, static maps, K_T(J) and thrust loss")
    thr.add_argument("data", nargs="+", metavar="DATA", help="bollard=FILE.csv and/or tow=FILE.csv")
    thr.add_argument(
        "--hull-drag",
        metavar="DRAG_FIT.json",
        help="drag_fit.json of 'murkit identify drag' giving the hull drag along the tow axis",
    )
    thr.add_argument(
        "--hull-axis", default="surge", choices=AXES, help="axis of --hull-drag to use (default surge)"
    )
    thr.add_argument(
        "--hull-coefficients",
        nargs=2,
        type=float,
        metavar=("C1", "C2"),
        help="hull drag c1 |u| u + c2 u along the tow axis, instead of --hull-drag",
    )
    thr.add_argument("--thrusters", type=int, default=1, help="thrusters engaged in the tows (default 1)")
    thr.add_argument(
        "--thruster-angle-deg",
        type=float,
        default=0.0,
        help="angle between each thruster's axis and the tow axis, degrees (default 0)",
    )
    thr.add_argument("--rho", type=float, default=1000.0, help="water density, kg/m^3 (default 1000)")
    thr.add_argument("--diameter", type=float, default=0.076, help="propeller diameter, m (default 0.076)")
    thr.add_argument(
        "--base-preset",
        default=None,
        help=f"preset the identified model goes into (default {DEFAULT_THRUSTER_BASE_TOW} with tows, "
        f"{DEFAULT_THRUSTER_BASE_BOLLARD} with bollard pull only)",
    )
    thr.add_argument(
        "--voltage", type=float, help="supply voltage of steady-point tables without a voltage_V column, V"
    )
    thr.add_argument(
        "--nominal-voltage",
        type=float,
        help="voltage the power-law map is centred on, V (default the median of the voltages present)",
    )
    thr.add_argument(
        "--law",
        choices=("power-law", "source"),
        default="power-law",
        help="thrust law written to the preset from steady-point tables (default power-law; 'source': the "
        "source's static PWM map, odd in PWM about the dead zone)",
    )
    thr.add_argument(
        "--min-r2",
        type=float,
        default=DEFAULT_R2_FLOOR,
        help=f"R^2 floor of the fits (default {DEFAULT_R2_FLOOR})",
    )
    _common_arguments(thr)
    thr.set_defaults(func=run)


def _add_free_decay(kinds: Any) -> None:
    """The ``free-decay`` kind's parser."""
    fd = kinds.add_parser(
        "free-decay",
        help="CoB offset and damping from free-decay roll records (simulation-based least squares)",
        description="Fit theta = [r_b,y, r_b,z, D_|v|v, D_v] of two identical hulls joined by a rod (hull B "
        "rolled about x) to free-decay runs with murkit's simulator; report the equilibrium angle and the "
        "MSE on every other run; write the fitted hull as a preset. With two or more runs every run is fitted "
        "and the values are their mean with a Student-t interval on their scatter.",
    )
    fd.add_argument(
        "data",
        nargs="+",
        metavar="DATA",
        help="free-decay CSV files (repeat, or a quoted glob such as 'runs/*.csv'): t, roll (rad) or roll_deg "
        "of hull A, optional run and roll0/roll0_deg",
    )
    fd.add_argument(
        "--hull",
        default=DEFAULT_DECAY_HULL,
        help="preset (name or .yaml) of both hulls; the fitted preset starts from it "
        f"(default {DEFAULT_DECAY_HULL})",
    )
    fd.add_argument(
        "--rod-length",
        type=float,
        default=DEFAULT_DECAY_ROD_M,
        help=f"CoM-to-CoM distance of the hulls, m (default {DEFAULT_DECAY_ROD_M})",
    )
    fd.add_argument(
        "--mount-deg",
        type=float,
        default=DEFAULT_DECAY_MOUNT_DEG,
        help=f"roll of hull B relative to hull A, deg (default {DEFAULT_DECAY_MOUNT_DEG:g})",
    )
    fd.add_argument(
        "--damping-axes",
        default=DEFAULT_DECAY_AXES,
        help="translational axes of both hulls whose damping theta sets, comma separated "
        f"(default {DEFAULT_DECAY_AXES})",
    )
    fd.add_argument(
        "--fit-run", type=int, default=1, help="which run to fit, 1-based over all runs in order (default 1)"
    )
    fd.add_argument(
        "--theta0",
        nargs=4,
        type=float,
        metavar=("RBY", "RBZ", "DQ", "DL"),
        help="starting point r_b,y (m), r_b,z (m), D_|v|v (kg/m), D_v (kg/s) "
        "(default: the pendulum-equation guess)",
    )
    fd.add_argument(
        "--dt",
        type=float,
        default=DEFAULT_DECAY_DT,
        help=f"largest integration step of the simulation, s (default {DEFAULT_DECAY_DT})",
    )
    add_out_arguments(fd)
    fd.add_argument("--name", help="name of the written preset (default: '<hull>-identified')")
    fd.set_defaults(func=run)


def _common_arguments(p: argparse.ArgumentParser) -> None:
    add_out_arguments(p)
    p.add_argument("--name", help="name of the written preset (default: '<base>-identified')")
    p.add_argument("--no-outlier-rule", action="store_true", help="keep every point (no outlier rule)")
    p.add_argument(
        "--outlier-alpha",
        type=float,
        default=DEFAULT_OUTLIER_ALPHA,
        help=f"family-wise level of the outlier rule (default {DEFAULT_OUTLIER_ALPHA})",
    )
    p.add_argument(
        "--bracket",
        nargs=2,
        type=float,
        metavar=("QUAD", "LIN"),
        help="bracket drag QUAD |u| u + LIN u, N (default 25.06 4 on translational axes, none on rotational)",
    )
    p.add_argument("--no-bracket", action="store_true", help="subtract no bracket drag")
    p.add_argument("--cutoff-hz", type=float, default=DEFAULT_CUTOFF_HZ, help="low-pass cut-off, Hz")
    p.add_argument("--mean-window-s", type=float, default=DEFAULT_MEAN_WINDOW_S, help="moving mean, s")
    p.add_argument("--min-duration-s", type=float, default=DEFAULT_MIN_DURATION_S, help="shortest plateau, s")
    p.add_argument(
        "--settle-s",
        type=float,
        default=DEFAULT_SETTLE_S,
        help="time dropped after the carriage reaches its speed, s",
    )


def _no_kind(args: argparse.Namespace) -> int:
    sys.stderr.write("murkit identify: give a kind: drag, thruster or free-decay (see murkit identify -h)\n")
    return 2


def _split_items(
    items: Sequence[str], keys: Sequence[str], default: str | None, what: str
) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for item in items:
        key, sep, path = item.partition("=")
        if sep and key in keys:
            out.setdefault(key, []).append(path)
        elif sep and not Path(item).exists():
            raise MurkitInputError(
                f"unknown {what} '{key}' in '{item}' (allowed: {', '.join(keys)})", key="DATA"
            )
        elif default is None:
            raise MurkitInputError(
                f"'{item}': write {what}=FILE (allowed: {', '.join(keys)}) or give --axis", key="DATA"
            )
        else:
            out.setdefault(default, []).append(item)
    return out


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise MurkitInputError(f"{name} must be a positive number, got {value}", key=name)


def _steady(args: argparse.Namespace) -> Any:
    from murkit.sysid.pipeline import SteadyOptions

    for name in ("cutoff_hz", "mean_window_s", "min_duration_s"):
        _positive("--" + name.replace("_", "-"), getattr(args, name))
    if args.settle_s < 0.0:
        raise MurkitInputError("--settle-s must be >= 0", key="--settle-s")
    return SteadyOptions(
        cutoff_hz=args.cutoff_hz,
        mean_window_s=args.mean_window_s,
        min_duration_s=args.min_duration_s,
        settle_s=args.settle_s,
    )


def _bracket(args: argparse.Namespace, axis: str) -> Any:
    from murkit.sysid.bookkeeping import BracketDrag
    from murkit.sysid.pipeline import default_bracket

    if args.no_bracket:
        return BracketDrag(quadratic=0.0, linear=0.0)
    if args.bracket is not None:
        return BracketDrag(quadratic=args.bracket[0], linear=args.bracket[1])
    return default_bracket(axis)


def _outlier_alpha(args: argparse.Namespace) -> float | None:
    if args.no_outlier_rule:
        return None
    if not 0.0 < args.outlier_alpha < 1.0:
        raise MurkitInputError("--outlier-alpha must be in (0, 1)", key="--outlier-alpha")
    return float(args.outlier_alpha)


def _fail(err: ValueError, files: Sequence[str]) -> MurkitInputError:
    return DataError(f"{err} (data: {', '.join(files)})")


def _write(
    out_dir: str, force: bool, texts: dict[str, str], blobs: dict[str, bytes], docs: dict[str, Any]
) -> Path:
    from murkit.results import atomic_write_bytes, atomic_write_text, prepare_out_dir, write_json

    out = prepare_out_dir(out_dir, force=force, command="identify")
    for name, text in texts.items():
        atomic_write_text(out / name, text)
    for name, blob in blobs.items():
        atomic_write_bytes(out / name, blob)
    for name, doc in docs.items():
        write_json(out / name, doc)
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``murkit identify <kind>``; returns the exit status."""
    if args.out is None:
        raise MurkitInputError("give the result folder with --out DIR", key="--out")
    out = Path(args.out)
    if not args.force and out.is_dir() and any(out.iterdir()):
        # refuse before the computation (prepare_out_dir checks again when writing)
        raise MurkitInputError(
            f"output folder '{out}' already exists and is not empty; choose another --out or pass --force "
            "to replace its results"
        )
    if args.kind == "drag":
        return _run_drag(args)
    if args.kind == "thruster":
        from murkit.cli.identify_thruster import run_thruster

        return run_thruster(args)
    from murkit.cli.identify_decay import run_free_decay

    return run_free_decay(args)


def _drag_excludes(args: argparse.Namespace, groups: dict[str, list[str]]) -> dict[str, list[float]]:
    """``--exclude-speed [AXIS=]U`` items by axis."""
    excludes: dict[str, list[float]] = {}
    for item in args.exclude_speed:
        key, sep, value = item.rpartition("=")
        axis = key if sep else (args.axis or (next(iter(groups)) if len(groups) == 1 else ""))
        if axis not in groups:
            raise MurkitInputError(
                f"--exclude-speed '{item}': write AXIS=U with one of {', '.join(groups)}",
                key="--exclude-speed",
            )
        try:
            excludes.setdefault(axis, []).append(float(value))
        except ValueError:
            raise MurkitInputError(
                f"--exclude-speed '{item}': '{value}' is not a number", key="--exclude-speed"
            ) from None
    return excludes


def _run_drag(args: argparse.Namespace) -> int:
    from murkit.sysid import plots, serialize
    from murkit.sysid.data import read_tow_runs
    from murkit.sysid.drag_checks import DragFitError
    from murkit.sysid.extrapolate import extrapolate_unmeasured
    from murkit.sysid.pipeline import DragAxisResult, identify_drag
    from murkit.sysid.preset_writer import drag_preset, load_base, preset_text

    groups = _split_items(args.data, AXES, args.axis, "axis")
    steady = _steady(args)
    alpha = _outlier_alpha(args)
    if not (math.isfinite(args.min_r2) and args.min_r2 < 1.0):
        raise MurkitInputError("--min-r2 must be a number below 1", key="--min-r2")
    excludes = _drag_excludes(args, groups)
    results: list[DragAxisResult] = []
    for axis in AXES:
        if axis not in groups:
            continue
        runs = [run for path in groups[axis] for run in read_tow_runs(path)]
        try:
            res = identify_drag(
                runs,
                axis=axis,
                bracket=_bracket(args, axis),
                steady=steady,
                exclude_speeds=excludes.get(axis, ()),
                outlier_alpha=alpha,
                r2_floor=args.min_r2,
            )
        except DragFitError as err:
            raise DataError(
                str(err), file=", ".join(err.files or groups[axis]), key=", ".join(err.columns) or None
            ) from None
        except ValueError as err:
            raise _fail(err, groups[axis]) from None
        results.append(res)

    base, _ = load_base(args.base_preset)
    measured = serialize.measured_coefficients(results, groups)
    derived, skipped = extrapolate_unmeasured(measured, base.params.added_mass)
    all_files = [p for paths in groups.values() for p in paths]
    name = args.name or f"{base.name}-identified"
    preset = drag_preset(
        args.base_preset,
        {**measured, **derived},
        name=name,
        description=f"{base.description} Damping re-identified by murkit identify drag ({', '.join(groups)})",
        source_line=f"murkit identify drag on {', '.join(all_files)}",
    )
    doc = serialize.drag_json(results, derived, skipped, groups)
    doc["preset"] = "preset.yaml"
    blobs = {f"drag_{r.axis}.png": plots.drag_figure(r) for r in results}
    summary = {
        "kind": "identify",
        "command": "drag",
        "files": all_files,
        "axes": [r.axis for r in results],
        "outputs": ["drag_fit.json", "preset.yaml", *blobs],
        "base_preset": base.name,
        "preset_name": name,
    }
    header = [f"murkit preset written by 'murkit identify drag' (base preset: {base.name})"]
    out = _write(
        args.out,
        args.force,
        {"preset.yaml": preset_text(preset, header)},
        blobs,
        {"drag_fit.json": doc, "summary.json": summary},
    )
    for res in results:
        fit = res.fit.fit
        q, lin = serialize.axis_coefficient_names(res.axis)
        sys.stdout.write(
            f"{res.axis}: {q} = {fit.params[0]:.5g} [{fit.ci_low[0]:.5g}, {fit.ci_high[0]:.5g}], "
            f"{lin} = {fit.params[1]:.5g} [{fit.ci_low[1]:.5g}, {fit.ci_high[1]:.5g}] "
            f"({int(fit.included.sum())} points, {len(fit.exclusions)} excluded)\n"
        )
    sys.stdout.write(f"results in {out}\n")
    return 0
