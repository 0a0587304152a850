"""Writing a morphology run into a result folder (spec 00, "Result folder")."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from murkit import __version__
from murkit.multibody.morphology import Morphology
from murkit.results import write_json
from murkit.sim.trajectory import Trajectory

RUN_STATUSES = ("completed", "interrupted", "failed")


def morphology_summary(morphology: Morphology) -> dict[str, Any]:
    """The report keys of ``summary.json`` that describe the bodies and their connections at t = 0.

    Spec 00, "Result folder": ``"modules"`` (per module its box ``size`` [length, width, height] in m and its
    number of thrusters) and ``"connections"`` (``between`` and the common point in each body frame, m, as
    ``point_<name>`` and as ``point_A`` / ``point_B``).

    Parameters
    ----------
    morphology : Morphology
        The modules and connections to describe (for a run: those at t = 0).

    Returns
    -------
    dict
        ``{"modules": {...}, "connections": [...]}``, JSON-serialisable.
    """
    return {
        "modules": {
            m.name: {"size": [float(v) for v in m.size], "thrusters": len(m.thrusters)}
            for m in morphology.modules
        },
        "connections": [
            {
                "between": [c.a, c.b],
                f"point_{c.a}": c.r_a.tolist(),
                f"point_{c.b}": c.r_b.tolist(),
                "point_A": c.r_a.tolist(),
                "point_B": c.r_b.tolist(),
            }
            for c in morphology.connections
        ],
    }


def write_run(
    out_dir: Path,
    trajectory: Trajectory,
    morphology0: Morphology,
    *,
    kind: str = "simulate",
    status: str = "completed",
    message: str | None = None,
    extra: dict[str, Any] | None = None,
) -> list[Path]:
    """Write ``trajectory.csv``, ``residuals.csv``, ``constraint_forces.csv`` and ``summary.json``.

    Parameters
    ----------
    out_dir : an existing result folder (see :func:`murkit.results.prepare_out_dir`)
    trajectory : the recorded run (complete rows only)
    morphology0 : the morphology at t = 0 (for the report's connections)
    kind : ``"simulate"`` or ``"demo"``
    status : ``"completed"``, ``"interrupted"`` or ``"failed"``
    message : diagnostic for a failed or interrupted run
    extra : more summary keys
    """
    paths = trajectory.write(out_dir)
    summary: dict[str, Any] = {"kind": kind, "status": status, "murkit_version": __version__}
    summary.update(trajectory.summary())
    summary.update(morphology_summary(morphology0))
    if message:
        summary["message"] = message
    if extra:
        summary.update(extra)
    write_json(out_dir / "summary.json", summary)
    return [*paths, out_dir / "summary.json"]
