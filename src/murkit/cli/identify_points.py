"""``murkit identify thruster TABLE.csv``: the thruster model from steady-point tables (issue 16).

A table (no ``t`` column: one row per steady point, columns in :func:`murkit.sysid.data.read_steady_points`)
gives the asymmetric, voltage-dependent power-law map and the source's static map
(:mod:`murkit.sysid.thruster_points`). ``--law`` picks the one written to ``preset.yaml`` (both are in
``thruster_fit.json``). Split from :mod:`murkit.cli.identify` (which builds the parser).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from murkit.errors import DataError, MurkitInputError

DEFAULT_POINTS_BASE = "bluerov-tank"
"""Base preset of a steady-point identification (a vehicle with T200-class thrusters)."""


def _check(args: argparse.Namespace) -> None:
    for name in ("voltage", "nominal_voltage", "rho", "diameter"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise MurkitInputError(f"--{name.replace('_', '-')} must be a positive number", key=f"--{name}")
    if not 0.0 <= args.min_r2 < 1.0:
        raise MurkitInputError("--min-r2 must be in [0, 1)", key="--min-r2")


def _preset_model(result: Any, law: str) -> tuple[dict[str, Any], str | None]:
    """The model written to the preset, and a note when the power law cannot be carried by presets yet."""
    from murkit.params.preset import THRUSTER_MODELS
    from murkit.sysid.thruster_points import POWER_LAW_TYPE, power_law_entry, source_law_entry

    if law == "source":
        return source_law_entry(result), None
    if POWER_LAW_TYPE in THRUSTER_MODELS:
        return power_law_entry(result), None
    note = (
        f"the preset format does not know 'type: {POWER_LAW_TYPE}' yet: preset.yaml carries the source's static "
        "map; the power-law model is in thruster_fit.json (power_law.model)"
    )
    return source_law_entry(result), note


def _print_points_summary(result: Any, warnings: Sequence[str], out: Path) -> None:
    """Write the per-voltage fit quality to stdout, the notes and warnings to stderr.

    Parameters
    ----------
    result : ThrusterPointsResult
        The fits.
    warnings : sequence of str
        The warnings written to ``thruster_fit.json``.
    out : Path
        The result folder written.
    """
    pl = result.power_law
    for v in pl.voltages:
        data_ratio = pl.reverse_ratio_data.get(v)
        shown = "" if data_ratio is None else f" (table {data_ratio:.3f})"
        sys.stdout.write(
            f"{v:g} V: RMS {100.0 * pl.rms_fraction[v]:.2f} % of peak thrust, reverse/forward "
            f"{pl.reverse_ratio_fit[v]:.3f}{shown}\n"
        )
    for line in (*result.notes, *warnings):
        sys.stderr.write(f"murkit identify: note: {line}\n")
    sys.stdout.write(f"results in {out}\n")


def run_points(
    args: argparse.Namespace,
    files: Sequence[str],
    outlier_alpha: float | None,
    write: Callable[..., Any],
) -> int:
    """Identify a thruster from steady-point tables and write the result folder; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify thruster`` arguments.
    files : sequence of str
        The tables.
    outlier_alpha : float or None
        Outlier rule level.
    write : callable
        :func:`murkit.cli.identify._write`.

    Returns
    -------
    int
    """
    from murkit.sysid.data import read_steady_points
    from murkit.sysid.preset_writer import load_base, preset_text, thruster_preset
    from murkit.sysid.thruster_points import identify_thruster_points, points_json, power_law_figure

    _check(args)
    tables = [read_steady_points(p) for p in files]
    try:
        result = identify_thruster_points(
            tables,
            voltage_V=args.voltage,
            nominal_voltage_V=args.nominal_voltage,
            rho=args.rho,
            diameter=args.diameter,
            outlier_alpha=outlier_alpha,
            r2_floor=args.min_r2,
        )
    except DataError:
        raise
    except ValueError as err:
        raise DataError(f"{err} (data: {', '.join(files)})") from None
    model, note = _preset_model(result, args.law)
    base_name = args.base_preset or DEFAULT_POINTS_BASE
    base, _ = load_base(base_name)
    name = args.name or f"{base.name}-identified"
    preset = thruster_preset(
        base_name,
        model,
        name=name,
        description=f"{base.description} Thruster model identified by murkit identify thruster.",
        source_line=f"murkit identify thruster on {', '.join(files)}",
    )
    doc = points_json(result)
    doc.update(preset="preset.yaml", preset_model=model, warnings=[note] if note else [])
    blobs = {"thrust_map.png": power_law_figure(result)}
    summary = {
        "kind": "identify",
        "command": "thruster",
        "files": list(files),
        "outputs": ["thruster_fit.json", "preset.yaml", *blobs],
        "base_preset": base.name,
        "preset_name": name,
        "law": model["type"],
    }
    header = [f"murkit preset written by 'murkit identify thruster' (base preset: {base.name})"]
    out = write(
        args.out, args.force, {"preset.yaml": preset_text(preset, header)}, blobs,
        {"thruster_fit.json": doc, "summary.json": summary},
    )  # fmt: skip
    _print_points_summary(result, doc["warnings"], out)
    return 0
