"""``murkit presets NAME --thrust-map [--voltage V] [--plot FILE]``: a preset's thrust maps as a table.

For each distinct thrust model of the preset's thrusters, :func:`murkit.propulsion.thrust_map_table` at bollard
pull (zero inflow, fresh water): a CSV ``pwm_us,thrust_N`` from 1100 to 1900 us in 4 us steps on stdout. When
the thrusters carry more than one model, each table is preceded by a ``# thrusters: ...`` line and the tables
are separated by a blank line. A voltage outside the fitted range of a map, or given to a model without
voltage dependence, is said on stderr. ``--plot FILE`` also draws the maps (PNG, SVG or PDF by the suffix);
an existing file is refused.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from murkit.params.preset import Preset

TABLE_RHO = 1000.0
"""Water density of the tables, kg/m^3 (fresh water; only a propeller-law model depends on it)."""
PLOT_FORMATS: tuple[str, ...] = (".png", ".svg", ".pdf")
"""Suffixes ``--plot`` writes."""


def add_thrust_map_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--thrust-map``, ``--voltage`` and ``--plot`` to ``murkit presets``."""
    parser.add_argument(
        "--thrust-map",
        action="store_true",
        help="print the thrust map of each thruster model of NAME as CSV pwm_us,thrust_N (1100 to 1900 us in "
        "4 us steps, at bollard pull in fresh water)",
    )
    parser.add_argument(
        "--voltage",
        type=float,
        metavar="V",
        help="with --thrust-map: supply voltage, V (default: the map's nominal voltage)",
    )
    parser.add_argument(
        "--plot",
        metavar="FILE",
        help="with --thrust-map: also draw the maps into FILE (.png, .svg or .pdf; an existing file is refused)",
    )


def wants_thrust_map(args: argparse.Namespace) -> bool:
    """Whether ``murkit presets`` was asked for thrust maps (checking the options that need it).

    Raises
    ------
    MurkitInputError
        ``--voltage`` or ``--plot`` without ``--thrust-map``, or ``--thrust-map`` without a preset.
    """
    from murkit.errors import MurkitInputError

    for option, value in (("--voltage", args.voltage), ("--plot", args.plot)):
        if value is not None and not args.thrust_map:
            raise MurkitInputError(f"{option} goes with --thrust-map", key=option)
    if args.thrust_map and args.name is None:
        raise MurkitInputError("--thrust-map needs a preset: murkit presets NAME --thrust-map", key="NAME")
    return bool(args.thrust_map)


def thrust_maps(preset: Preset) -> list[tuple[list[str], Any]]:
    """The preset's distinct thrust models, each with the names of the thrusters that carry it, in order.

    Parameters
    ----------
    preset : Preset

    Returns
    -------
    list of (list of str, ThrustModel)
    """
    groups: list[tuple[list[str], Any]] = []
    for thr in preset.thrusters:
        for names, model in groups:
            if model == thr.model:
                names.append(thr.name)
                break
        else:
            groups.append(([thr.name], thr.model))
    return groups


def _check_plot_path(text: str) -> Path:
    from murkit.errors import MurkitInputError

    path = Path(text)
    if path.suffix.lower() not in PLOT_FORMATS:
        raise MurkitInputError(f"'{path}': give a file ending in {', '.join(PLOT_FORMATS)}", key="--plot")
    if path.exists() or path.is_symlink():
        raise MurkitInputError(f"'{path}' exists; it is not overwritten: choose another file", key="--plot")
    if not path.parent.is_dir():
        raise MurkitInputError(f"the folder of '{path}' does not exist", key="--plot")
    return path


def _plot(path: Path, curves: list[tuple[str, Any, Any]], title: str) -> None:
    """Draw the maps (one curve per model) and write the figure; refuses an existing file."""
    from matplotlib.figure import Figure

    from murkit.results import atomic_write_bytes

    fig = Figure(figsize=(6.5, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for label, pwm, thrust in curves:
        ax.plot(pwm, thrust, label=label)
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel("PWM (us)")
    ax.set_ylabel("thrust at bollard pull (N)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lower()[1:], dpi=150)
    _check_plot_path(str(path))  # not created meanwhile
    atomic_write_bytes(path, buffer.getvalue())


def run_thrust_map(args: argparse.Namespace) -> int:
    """Print the preset's thrust maps (and draw them with ``--plot``); returns the exit status."""
    import math

    from murkit.errors import MurkitInputError
    from murkit.params.preset import load_preset
    from murkit.propulsion import thrust_map_table

    if args.voltage is not None and not (math.isfinite(args.voltage) and args.voltage > 0.0):
        raise MurkitInputError(
            f"--voltage must be a positive number of volts, got {args.voltage}", key="--voltage"
        )
    plot = _check_plot_path(args.plot) if args.plot is not None else None
    preset = load_preset(args.name)
    groups = thrust_maps(preset)
    if not groups:
        raise MurkitInputError(f"preset '{preset.name}' has no thrusters (passive): no thrust map to show")
    curves = []
    blocks = []
    for names, model in groups:
        pwm, thrust, note = thrust_map_table(model, voltage_V=args.voltage, rho=TABLE_RHO)
        label = f"{type(model).__name__} ({', '.join(names)})"
        if note is not None:
            sys.stderr.write(f"murkit presets: {label}: {note}\n")
        rows = [f"# thrusters: {', '.join(names)}"] if len(groups) > 1 else []
        rows.append("pwm_us,thrust_N")
        rows.extend(f"{p:.0f},{t:.6g}" for p, t in zip(pwm, thrust, strict=True))
        blocks.append("\n".join(rows) + "\n")
        curves.append((label, pwm, thrust))
    sys.stdout.write("\n".join(blocks))
    if plot is not None:
        at = "nominal voltage" if args.voltage is None else f"{args.voltage:g} V"
        _plot(plot, curves, f"{preset.name}: thrust maps at {at}")
        sys.stderr.write(f"murkit presets: figure written to {plot}\n")
    return 0
