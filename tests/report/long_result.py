"""A long synthetic result folder for the scale tests: known closed-form signals with known peaks.

Each module ``M<k>`` moves on a circle of radius ``1 + k`` m at ``OMEGA`` rad/s (yaw along the circle, unit
quaternions of that yaw), with surge ``u = radius * OMEGA`` and one spike of ``SPIKE`` m/s in ``w`` at a single
row ``spike_row(k, n)``: a peak that any decimation by even sampling would almost surely miss.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from murkit.results import MODULE_FIELDS, format_rows

OMEGA = 0.05  # rad/s
DT = 0.005  # s
SPIKE = 7.5  # m/s, the single-row peak of w
BLOCK = 20_000  # rows written at a time


def spike_row(k: int, n: int) -> int:
    """The row of module ``k``'s spike: for the tables of the tests, never one of the evenly spread rows."""
    return (n // 3 + 7919 * (k + 1) + 2) % n


def states(t: np.ndarray, k: int, n: int, rows: np.ndarray) -> np.ndarray:
    """(len(t), 16) block of module ``k`` in MODULE_FIELDS order at rows ``rows`` of a table of ``n`` rows."""
    radius = 1.0 + k
    theta = OMEGA * t
    psi = theta + math.pi / 2
    zero = np.zeros_like(t)
    w = np.where(rows == spike_row(k, n), SPIKE, 0.0)
    return np.column_stack(
        [
            radius * np.cos(theta), radius * np.sin(theta), np.full_like(t, 1.0),
            np.cos(psi / 2), zero, zero, np.sin(psi / 2),
            zero, zero, np.arctan2(np.sin(psi), np.cos(psi)),
            np.full_like(t, radius * OMEGA), zero, w, zero, zero, np.full_like(t, OMEGA),
        ]
    )  # fmt: skip


def write_long_result(folder: Path, rows: int, modules: int) -> Path:
    """Write ``trajectory.csv`` (``rows`` rows, ``modules`` modules) and a minimal ``summary.json``."""
    folder.mkdir(parents=True)
    names = [f"M{k}" for k in range(modules)]
    header = ["t"] + [f"{m}.{f}" for m in names for f in MODULE_FIELDS]
    with open(folder / "trajectory.csv", "w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for start in range(0, rows, BLOCK):
            r = np.arange(start, min(start + BLOCK, rows))
            t = r * DT
            block = np.column_stack([t] + [states(t, k, rows, r) for k in range(modules)])
            fh.write(format_rows(block))
    summary = {"kind": "simulate", "status": "completed", "duration": (rows - 1) * DT}
    (folder / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    return folder
