"""``murkit identify thruster``: the thruster model from bollard and towed runs (spec 03).

Bollard runs give the PWM-to-RPM and static thrust maps; towed runs, with the hull drag from
``--hull-drag DRAG_FIT.json`` or ``--hull-coefficients C1 C2``, give ``K_T(J)`` and the thrust loss.
Steady-point tables (no ``t`` column) go to :mod:`murkit.cli.identify_points`. Split from
:mod:`murkit.cli.identify` (which builds the parser) to keep each file small.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from murkit.cli.identify import (
    DEFAULT_THRUSTER_BASE_BOLLARD,
    DEFAULT_THRUSTER_BASE_TOW,
    _bracket,
    _fail,
    _outlier_alpha,
    _positive,
    _split_items,
    _steady,
    _write,
)
from murkit.errors import DataError, MurkitInputError


def _hull(args: argparse.Namespace) -> Any:
    import json

    import numpy as np

    from murkit.sysid.pipeline import HullDrag

    if args.hull_coefficients is not None:
        c1, c2 = args.hull_coefficients
        if not (math.isfinite(c1) and math.isfinite(c2) and c1 >= 0.0 and c2 >= 0.0):
            raise MurkitInputError("--hull-coefficients must be two numbers >= 0", key="--hull-coefficients")
        return (c1, c2)
    if args.hull_drag is None:
        return None
    path = args.hull_drag
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        block = doc["axes"][args.hull_axis]
        params = block["parameters"]
        coefficients = np.array([float(params["quadratic"]["value"]), float(params["linear"]["value"])])
        cov = np.array(block["covariance"], dtype=float).reshape(2, 2)
        if not (np.all(np.isfinite(coefficients)) and np.all(np.isfinite(cov))):
            raise ValueError("non-finite values")
        return HullDrag(coefficients=coefficients, cov=cov)
    except FileNotFoundError:
        raise DataError("file not found", file=path) from None
    except (ValueError, KeyError, TypeError):
        raise DataError(
            f"not a drag_fit.json with axis '{args.hull_axis}' (expected axes.{args.hull_axis}.parameters)",
            file=path,
            key=f"axes.{args.hull_axis}",
        ) from None


def _steady_point_tables(groups: dict[str, list[str]]) -> list[str]:
    """Pick the steady-point tables out of the ``bollard`` files, refusing them mixed with other data.

    Parameters
    ----------
    groups : dict of str to list of str
        The ``DATA`` paths by kind (``bollard``, ``tow``).

    Returns
    -------
    list of str
        The bollard paths that are steady-point tables (no ``t`` column); empty when there are none.

    Raises
    ------
    MurkitInputError
        When tables are given together with time series or tows.
    """
    from murkit.sysid.data import is_steady_point_table

    tables = [p for p in groups.get("bollard", []) if Path(p).is_file() and is_steady_point_table(p)]
    if tables and len(tables) != sum(len(v) for v in groups.values()):
        raise MurkitInputError(
            "steady-point tables (no 't' column) cannot be mixed with time series or tows", key="DATA"
        )
    return tables


def _check_thruster_options(args: argparse.Namespace) -> None:
    """Refuse out-of-range thruster options (``--rho``, ``--diameter``, ``--thrusters``, the angle).

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify thruster`` arguments.

    Raises
    ------
    MurkitInputError
        Naming the first option out of range.
    """
    _positive("--rho", args.rho)
    _positive("--diameter", args.diameter)
    if args.thrusters < 1:
        raise MurkitInputError("--thrusters must be >= 1", key="--thrusters")
    if not 0.0 <= args.thruster_angle_deg < 90.0:
        raise MurkitInputError("--thruster-angle-deg must be in [0, 90)", key="--thruster-angle-deg")


def _fit_thruster(
    args: argparse.Namespace,
    groups: dict[str, list[str]],
    steady: Any,
    alpha: float | None,
) -> tuple[Any, str, Any, dict[str, Any], list[str]]:
    """Read the bollard and tow runs, fit the thruster model and build the preset's model entry.

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify thruster`` arguments.
    groups : dict of str to list of str
        The ``DATA`` paths by kind (``bollard``, ``tow``).
    steady : SteadyOptions
        The steady-segment options.
    alpha : float or None
        Outlier rule level; None turns the rule off.

    Returns
    -------
    result : ThrusterResult
        The fits.
    base_name : str
        The base preset named (``--base-preset`` or the default for the data).
    base : Preset
        The base preset loaded.
    model : dict
        The thruster model entry for the preset.
    all_files : list of str
        Every data path, in order.

    Raises
    ------
    MurkitInputError
        When tow data come without the hull drag.
    DataError
        When the fit fails, naming the data files.
    """
    from murkit.sysid import serialize
    from murkit.sysid.data import read_bollard_runs, read_tow_runs
    from murkit.sysid.pipeline import identify_thruster
    from murkit.sysid.preset_writer import load_base

    bollard = [r for p in groups.get("bollard", []) for r in read_bollard_runs(p)]
    tows = [r for p in groups.get("tow", []) for r in read_tow_runs(p, require_pwm=True)]
    hull = _hull(args)
    all_files = [p for paths in groups.values() for p in paths]
    if tows and hull is None:
        raise MurkitInputError(
            "tow data need the hull drag: give --hull-drag DRAG_FIT.json or --hull-coefficients C1 C2"
        )
    try:
        result = identify_thruster(
            bollard,
            tows,
            hull=hull,
            bracket=_bracket(args, "surge"),
            rho=args.rho,
            diameter=args.diameter,
            thruster_count=args.thrusters,
            axis_cos=math.cos(math.radians(args.thruster_angle_deg)),
            steady=steady,
            outlier_alpha=alpha,
        )
        base_name = args.base_preset or (DEFAULT_THRUSTER_BASE_TOW if tows else DEFAULT_THRUSTER_BASE_BOLLARD)
        base, _ = load_base(base_name)
        reverse = float(getattr(base.thrusters[0].model, "reverse_ratio", 1.0)) if base.thrusters else 1.0
        model = serialize.thruster_model_entry(result, all_files, reverse)
    except ValueError as err:
        raise _fail(err, all_files) from None
    return result, base_name, base, model, all_files


def _thruster_figures(result: Any) -> dict[str, bytes]:
    """Render the figures of the fits that were made.

    Parameters
    ----------
    result : ThrusterResult
        The fits.

    Returns
    -------
    dict of str to bytes
        PNG bytes by file name, in the order ``rpm_map``, ``static_maps``, ``kt_fit``, ``thrust_loss``.
    """
    from murkit.sysid import plots

    blobs: dict[str, bytes] = {}
    if result.rpm_fit is not None:
        blobs["rpm_map.png"] = plots.rpm_figure(result)
    if result.static_maps is not None:
        blobs["static_maps.png"] = plots.static_maps_figure(result)
    if result.kt_fit is not None:
        blobs["kt_fit.png"] = plots.kt_figure(result)
    if result.loss_map is not None:
        blobs["thrust_loss.png"] = plots.thrust_loss_figure(result)
    return blobs


def _print_thruster_summary(result: Any, out: Path) -> None:
    """Write the static-map R^2, the ``K_T(J)`` line with its intervals and the result folder to stdout.

    Parameters
    ----------
    result : ThrusterResult
        The fits.
    out : Path
        The result folder written.
    """
    if result.static_maps is not None:
        sm = result.static_maps
        sys.stdout.write(
            f"static maps: R^2 pwm = {sm.r2_pwm:.4f}, quadratic-rpm = {sm.r2_quadratic_rpm:.4f}\n"
        )
    if result.kt_fit is not None:
        k = result.kt_fit.fit
        sys.stdout.write(
            f"K_T = {k.params[0]:.5g} [{k.ci_low[0]:.5g}, {k.ci_high[0]:.5g}] + "
            f"({k.params[1]:.5g} [{k.ci_low[1]:.5g}, {k.ci_high[1]:.5g}]) J\n"
        )
    sys.stdout.write(f"results in {out}\n")


def run_thruster(args: argparse.Namespace) -> int:
    """Run ``murkit identify thruster``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify thruster`` arguments.

    Returns
    -------
    int
        The exit status (0).
    """
    from murkit.sysid import serialize
    from murkit.sysid.preset_writer import preset_text, thruster_preset

    groups = _split_items(args.data, ("bollard", "tow"), "bollard", "kind")
    tables = _steady_point_tables(groups)
    if tables:
        from murkit.cli.identify_points import run_points

        return run_points(args, tables, _outlier_alpha(args), _write)
    steady = _steady(args)
    alpha = _outlier_alpha(args)
    _check_thruster_options(args)
    result, base_name, base, model, all_files = _fit_thruster(args, groups, steady, alpha)
    name = args.name or f"{base.name}-identified"
    preset = thruster_preset(
        base_name,
        model,
        name=name,
        description=f"{base.description} Thruster model identified by murkit identify thruster.",
        source_line=f"murkit identify thruster on {', '.join(all_files)}",
    )
    doc = serialize.thruster_json(result)
    doc["preset"] = "preset.yaml"
    doc["preset_model"] = model
    blobs = _thruster_figures(result)
    summary = {
        "kind": "identify",
        "command": "thruster",
        "files": all_files,
        "outputs": ["thruster_fit.json", "preset.yaml", *blobs],
        "base_preset": base.name,
        "preset_name": name,
    }
    header = [f"murkit preset written by 'murkit identify thruster' (base preset: {base.name})"]
    out = _write(
        args.out,
        args.force,
        {"preset.yaml": preset_text(preset, header)},
        blobs,
        {"thruster_fit.json": doc, "summary.json": summary},
    )
    _print_thruster_summary(result, out)
    return 0
