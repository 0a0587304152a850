"""``murkit identify free-decay``: CoB offset and damping from free-decay roll records (spec 03, step 6).

Fits ``theta = [r_b,y, r_b,z, D_|v|v, D_v]`` of the two hulls of the free-decay rig
(:mod:`murkit.sysid.decay_rig`: a hull preset twice, on a rod, hull B rolled about x) by least squares on
murkit's morphology simulator, from the pendulum-equation guess unless ``--theta0`` is given. Split from
:mod:`murkit.cli.identify` (which builds the parser) to keep each file small.

``DATA`` is one or more files (a quoted glob such as ``'runs/*.csv'`` is expanded here, sorted), each with one
or more runs. With one run the intervals are that fit's own (the noise within the run). With two or more,
every run is fitted from the same start and the reported parameters, their intervals and the preset are the
mean over runs with a Student-t interval on the runs' scatter (:func:`murkit.sysid.free_decay.combine_runs`,
k - 1 degrees of freedom; decision 014); the run of ``--fit-run`` still gives the equilibrium, the MSE on the
other runs and the figure, and its one-run values are kept under ``fit_run_parameters``.
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from murkit.cli.identify import _fail, _positive, _write
from murkit.errors import DataError, MurkitInputError

RunsView = Any
"""A :class:`murkit.sysid.free_decay.RunsEstimate` (imported lazily: the command line starts fast)."""


def _decay_rig(args: argparse.Namespace) -> Any:
    from murkit.sysid.decay_rig import load_rig

    _positive("--rod-length", args.rod_length)
    _positive("--dt", args.dt)
    if not math.isfinite(args.mount_deg):
        raise MurkitInputError("--mount-deg must be a number", key="--mount-deg")
    axes = tuple(a.strip() for a in args.damping_axes.split(",") if a.strip())
    try:
        return load_rig(
            args.hull,
            rod_length=args.rod_length,
            mount_roll=math.radians(args.mount_deg),
            damping_axes=axes,
            dt=args.dt,
        )
    except MurkitInputError as err:
        if err.key in ("rod_length", "mount_roll", "damping_axes", "dt"):
            option = {"mount_roll": "--mount-deg"}.get(err.key, "--" + err.key.replace("_", "-"))
            raise MurkitInputError(err.message, key=option) from None
        raise


def _decay_runs(args: argparse.Namespace) -> list[Any]:
    """Read every run of the ``DATA`` files, in order, and check ``--fit-run`` against them.

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify free-decay`` arguments.

    Returns
    -------
    list of DecayRun
        The runs of all files, in order.

    Raises
    ------
    MurkitInputError
        When a ``DATA`` item is written ``KEY=PATH`` or ``--fit-run`` is not one of the runs.
    """
    from murkit.sysid.data import read_decay_runs

    for item in args.data:
        if "=" in item and not Path(item).exists():
            raise MurkitInputError(f"'{item}': free-decay DATA are plain file paths", key="DATA")
    args.data = _expand(args.data)
    runs = [r for path in args.data for r in read_decay_runs(path)]
    if not 1 <= args.fit_run <= len(runs):
        raise MurkitInputError(
            f"--fit-run {args.fit_run}: the data hold runs 1..{len(runs)}", key="--fit-run"
        )
    return runs


def _expand(items: Sequence[str]) -> list[str]:
    """The ``DATA`` files with every glob pattern that is not itself a file expanded (sorted), in order.

    Raises
    ------
    MurkitInputError
        When a pattern matches no file.
    """
    out: list[str] = []
    for item in items:
        if glob.has_magic(item) and not Path(item).exists():
            found = sorted(glob.glob(item))
            if not found:
                raise MurkitInputError(f"'{item}' matches no file", key="DATA")
            out.extend(found)
        else:
            out.append(item)
    return out


def _theta0(args: argparse.Namespace) -> Any:
    """The start of the fit from ``--theta0``, or None for the pendulum-equation guess.

    Parameters
    ----------
    args : argparse.Namespace
        The ``identify free-decay`` arguments.

    Returns
    -------
    numpy.ndarray or None
        ``[r_b,y, r_b,z, D_|v|v, D_v]`` (m, m, kg/m, kg/s), shape (4,); None when not given.

    Raises
    ------
    MurkitInputError
        When a value is not finite or a damping is negative.
    """
    import numpy as np

    if args.theta0 is None:
        return None
    theta0 = np.asarray(args.theta0, dtype=float)
    if not np.all(np.isfinite(theta0)) or theta0[2] < 0.0 or theta0[3] < 0.0:
        raise MurkitInputError("--theta0 must be finite, with damping >= 0", key="--theta0")
    return theta0


def _pooled(result: Any, runs: RunsView) -> dict[str, Any]:
    """The ``free_decay_fit.json`` entries of an estimate over runs (:class:`RunsEstimate`)."""
    names = result.fit.names
    return {
        "parameters": {
            n: {
                "value": float(runs.params[k]),
                "ci_low": float(runs.ci_low[k]),
                "ci_high": float(runs.ci_high[k]),
                "stderr": float(runs.stderr[k]),
                "at_bound": False,
            }
            for k, n in enumerate(names)
        },
        "intervals": f"over {len(runs.labels)} runs: mean of the runs' estimates, Student t on their scatter "
        f"({runs.dof} degrees of freedom)",
        "runs_combined": {
            "runs": list(runs.labels),
            "dof": runs.dof,
            "confidence": runs.confidence,
            "estimates": {
                label: dict(zip(names, map(float, row), strict=True))
                for label, row in zip(runs.labels, runs.run_params, strict=True)
            },
        },
    }


def _pooled_coefficients(
    runs: RunsView, rig: Any, files: Sequence[str], r_b: list[float], coefficients: dict[str, Any]
) -> tuple[list[float], str, dict[str, Any]]:
    """The preset entries of :func:`murkit.sysid.serialize.free_decay_coefficients` at the estimate over runs.

    Parameters
    ----------
    runs : RunsEstimate
    rig : DecayRig
    files : sequence of str
        Data files (named in the provenance).
    r_b : list of 3 float
        The one-run CoB (its r_b,x, the base preset's, is kept).
    coefficients : dict of name to Coefficient
        The one-run damping entries (their names and status are kept).

    Returns
    -------
    r_b, r_b_source, coefficients
        As :func:`~murkit.sysid.serialize.free_decay_coefficients`, with the mean over runs and its interval.
    """
    from murkit.params.vehicle import DOF_NAMES, LINEAR_DAMPING_NAMES, QUADRATIC_DAMPING_NAMES

    p, lo, hi = runs.params, runs.ci_low, runs.ci_high
    where = (
        f"mean of {len(runs.labels)} free-decay runs ({', '.join(files)}), murkit identify free-decay; "
        f"{runs.confidence:.0%} Student-t intervals on the runs' scatter ({runs.dof} degrees of freedom)"
    )
    source = (
        f"{where}: r_b,y = {p[0]:.6g} m [{lo[0]:.6g}, {hi[0]:.6g}], r_b,z = {p[1]:.6g} m "
        f"[{lo[1]:.6g}, {hi[1]:.6g}]; r_b,x kept from the base preset"
    )
    out = dict(coefficients)
    for axis in rig.damping_axes:
        i = DOF_NAMES.index(axis)
        for name, k in ((QUADRATIC_DAMPING_NAMES[i], 2), (LINEAR_DAMPING_NAMES[i], 3)):
            out[name] = dataclasses.replace(
                out[name], value=float(p[k]), ci_low=float(lo[k]), ci_high=float(hi[k]), source=where
            )
    return [r_b[0], float(p[0]), float(p[1])], source, out


def _print_decay_summary(result: Any, warnings: Sequence[str], out: Path, runs: RunsView | None) -> None:
    """Write the fitted parameters with their intervals and the run errors to stdout, warnings to stderr.

    Parameters
    ----------
    result : FreeDecayFit
        The fit of ``--fit-run``.
    warnings : sequence of str
        The fit's warnings.
    out : Path
        The result folder written.
    runs : RunsEstimate or None
        The estimate over runs (two or more runs), printed instead of the one-run values.
    """
    fit = result.fit
    units = ("m", "m", "kg/m", "kg/s")
    p, lo, hi = (
        (fit.params, fit.ci_low, fit.ci_high) if runs is None else (runs.params, runs.ci_low, runs.ci_high)
    )
    for k, pname in enumerate(fit.names):
        sys.stdout.write(f"{pname} = {p[k]:.5g} [{lo[k]:.5g}, {hi[k]:.5g}] {units[k]}\n")
    if runs is not None:
        sys.stdout.write(
            f"mean of {len(runs.labels)} runs, {runs.confidence:.0%} Student-t intervals on their scatter "
            f"({runs.dof} degrees of freedom)\n"
        )
    sys.stdout.write(
        f"equilibrium roll {math.degrees(result.equilibrium_angle):.3f} deg; fitted run {result.fit_run}: "
        f"RMS {math.degrees(math.sqrt(result.mse_fit_run)):.3g} deg\n"
    )
    for label, mse in result.mse_other_runs.items():
        sys.stdout.write(f"  {label}: MSE {mse:.3g} rad^2 (RMS {math.degrees(math.sqrt(mse)):.3g} deg)\n")
    for warning in warnings:
        sys.stderr.write(f"murkit identify: warning: {warning}\n")
    sys.stdout.write(f"results in {out}\n")


def run_free_decay(args: argparse.Namespace) -> int:
    """Run ``murkit identify free-decay``; returns the exit status."""
    runs = _decay_runs(args)
    theta0 = _theta0(args)
    rig = _decay_rig(args)

    from murkit.errors import SolverError
    from murkit.params.preset import load_preset
    from murkit.sysid import plots, serialize
    from murkit.sysid.decay_simulation import fit_warnings, identify_rig
    from murkit.sysid.free_decay import identify_free_decay_runs
    from murkit.sysid.preset_writer import free_decay_preset, preset_text

    try:
        result, records, start = identify_rig(rig, runs, fit_index=args.fit_run - 1, theta0=theta0)
        pooled = None
        if len(runs) >= 2:
            fitted = {args.fit_run - 1: result.fit.params}
            pooled = identify_free_decay_runs(records, theta0=start, fitted=fitted)
    except ValueError as err:
        raise _fail(err, args.data) from None
    except SolverError as err:
        raise DataError(
            f"the simulation of the rig failed during the fit ({err}); try another start with --theta0 "
            f"(data: {', '.join(args.data)})"
        ) from None
    name = args.name or f"{rig.hull_name}-identified"
    r_b, r_b_source, coefficients = serialize.free_decay_coefficients(result, rig, args.data)
    if pooled is not None:
        r_b, r_b_source, coefficients = _pooled_coefficients(pooled, rig, args.data, r_b, coefficients)
    preset = free_decay_preset(
        args.hull,
        r_b,
        r_b_source,
        coefficients,
        name=name,
        description=f"{load_preset(args.hull).description} CoB and translational damping re-identified by "
        "murkit identify free-decay.",
        source_line=f"murkit identify free-decay on {', '.join(args.data)}",
    )
    doc = serialize.free_decay_json(result, rig=rig, theta0=start, runs=runs)
    if pooled is not None:
        doc["fit_run_parameters"] = doc["parameters"]
        doc.update(_pooled(result, pooled))
    else:
        doc["intervals"] = "one run: from its residuals (the noise within the run)"
    doc["preset"] = "preset.yaml"
    doc["warnings"] = fit_warnings(result, rig, runs)
    blobs = {"free_decay.png": plots.free_decay_figure(result, records)}
    summary = {
        "kind": "identify",
        "command": "free-decay",
        "files": list(args.data),
        "outputs": ["free_decay_fit.json", "preset.yaml", *blobs],
        "base_preset": rig.hull_name,
        "preset_name": name,
    }
    header = [f"murkit preset written by 'murkit identify free-decay' (base preset: {rig.hull_name})"]
    out = _write(
        args.out,
        args.force,
        {"preset.yaml": preset_text(preset, header)},
        blobs,
        {"free_decay_fit.json": doc, "summary.json": summary},
    )
    _print_decay_summary(result, doc["warnings"], out, pooled)
    return 0
