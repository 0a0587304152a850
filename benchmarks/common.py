"""Shared pieces of the benchmark sections: the metric record, timing, the table.

A section is a module of this package with ``run(quick: bool) -> list[Metric]``; ``python -m benchmarks``
calls the sections it finds (``sim_speed``, ``scaling``, ``memory`` and, when present, ``docking_speed``).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    """One row of the benchmark table.

    Attributes
    ----------
    name : str
        What is measured, with its unit (e.g. ``"one BlueROV: real-time factor"``).
    value : float
        The measurement.
    baseline : float or None
        The same measurement of the baseline in the same run (the NumPy reference for speed).
    target : tuple of (str, float) or None
        ``(">=", x)`` or ``("<=", x)``: the issue's target for ``value``.
    note : str
        How it was measured (short).
    """

    name: str
    value: float
    baseline: float | None = None
    target: tuple[str, float] | None = None
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """``value / baseline`` (a speed-up for real-time factors)."""
        if self.baseline is None or self.baseline == 0 or not math.isfinite(self.baseline):
            return None
        return self.value / self.baseline

    @property
    def met(self) -> bool | None:
        """Whether the target is met (None without a target)."""
        if self.target is None:
            return None
        op, x = self.target
        return self.value >= x if op == ">=" else self.value <= x


class Stopwatch:
    """CPU time of this process (the benchmark is pinned to one core) and wall time, in seconds.

    On a dedicated core they agree; on a shared machine the CPU time is what the simulator itself consumed,
    so the speed metrics use it (value and baseline alike) and the notes give the wall-clock figures.
    """

    def __init__(self) -> None:
        self.cpu = self.wall = 0.0
        self._c = self._w = 0.0

    def __enter__(self) -> Stopwatch:
        self._c, self._w = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.cpu = time.process_time() - self._c
        self.wall = time.perf_counter() - self._w


def all_cores() -> None:
    """Undo the benchmark's one-core pinning in a child process (``preexec_fn``): the user's CLI runs on every
    core, and murkit's writer thread and figure process only pay off there."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, range(os.cpu_count() or 1))


def fmt(x: float | None) -> str:
    """Compact number format for the table."""
    if x is None:
        return "-"
    if x == 0:
        return "0"
    a = abs(x)
    if a >= 1e5 or a < 1e-3:
        return f"{x:.2e}"
    if a >= 100:
        return f"{x:.0f}"
    if a >= 10:
        return f"{x:.1f}"
    return f"{x:.3g}"


def table(metrics: list[Metric]) -> str:
    """The Markdown table: metric, value, baseline, ratio, target, met."""
    lines = [
        "| metric | value | baseline | ratio | target | met |",
        "| --- | ---: | ---: | ---: | --- | --- |",
    ]
    for m in metrics:
        target = "-" if m.target is None else f"{m.target[0]} {fmt(m.target[1])}"
        met = {None: "-", True: "yes", False: "**no**"}[m.met]
        ratio = "-" if m.ratio is None else f"{fmt(m.ratio)}x"
        lines.append(f"| {m.name} | {fmt(m.value)} | {fmt(m.baseline)} | {ratio} | {target} | {met} |")
    return "\n".join(lines)
