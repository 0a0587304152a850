"""Aggregating a sweep folder: percentile bands, end-metric table and ``summary.json`` (spec 00, sweeps).

Everything is read back from the per-sample files, so the aggregate of a resumed sweep covers every finished
sample, and it does not depend on the order in which samples finished.

- ``bands.csv``: ``t`` then, per band signal, ``<signal>.p05 .p25 .p50 .p75 .p95``: percentiles (NumPy's
  linear interpolation between order statistics) over the samples that finished ok, on the common output grid
  ``t_j = j * dt * output_every`` of the scenario. Roll and yaw are unwrapped along each sample's time axis
  first, so a band across +-pi stays continuous.
- ``metrics.csv``: one row per sample that finished ok: ``sample``, the end metrics, then the drawn values as
  ``draw.<module>.<key>``.
- ``summary.json``: ``"kind": "sweep"``, counts of samples done, failed and missing, the seeding rule,
  throughput, and the failures with their messages.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit import __version__
from murkit.results import write_csv, write_json
from murkit.sweep.plan import SweepPlan
from murkit.sweep.runner import SAMPLES_DIR, SweepRun, finished_samples, read_sample_table, sample_stem
from murkit.sweep.uncertainty import UncertainParameter

PERCENTILES: tuple[int, ...] = (5, 25, 50, 75, 95)
"""Percentiles written to ``bands.csv``."""
UNWRAPPED_FIELDS: tuple[str, ...] = ("roll", "yaw")
"""Angle fields unwrapped per sample before the percentiles (pitch stays within +-pi/2)."""
MAX_LISTED_FAILURES = 100
"""Failures listed with their messages in ``summary.json`` (the count is always complete)."""
SEEDING = (
    "sample k draws from numpy.random.default_rng(numpy.random.SeedSequence(seed, spawn_key=(k,))), "
    "the same stream as SeedSequence(seed).spawn(N)[k]"
)


def time_grid(plan: SweepPlan) -> np.ndarray:
    """The common output times of every sample (s): ``j * dt * output_every`` up to the recorded end."""
    o = plan.scenario.options
    steps = round(plan.scenario.duration / o.dt)
    return np.arange(steps // o.output_every + 1) * o.dt * o.output_every


def percentile_bands(
    t_grid: np.ndarray,
    samples: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    percentiles: Sequence[float] = PERCENTILES,
    unwrap: bool = False,
) -> np.ndarray:
    """Percentiles over samples of one signal on a common time grid.

    Parameters
    ----------
    t_grid : (T,) array
        Common times, s.
    samples : sequence of ((k_i,) times, (k_i,) values)
        One signal of each sample; interpolated linearly onto ``t_grid`` (held at the ends).
    percentiles : sequence of float
        In [0, 100].
    unwrap : bool
        Unwrap each sample's values (angles, rad) before interpolating.

    Returns
    -------
    (len(percentiles), T) array
        NaN where no sample has a finite value.
    """
    if not samples:
        return np.full((len(percentiles), t_grid.size), np.nan)
    rows = []
    for t, y in samples:
        ok = np.isfinite(y)
        if not np.any(ok):
            rows.append(np.full(t_grid.size, np.nan))
            continue
        ty, yy = t[ok], y[ok]
        if unwrap:
            yy = np.unwrap(yy)
        rows.append(np.interp(t_grid, ty, yy))
    stack = np.vstack(rows)
    if not np.isnan(stack).any():  # the same order statistics and interpolation, without a pass per column
        return np.asarray(np.percentile(stack, list(percentiles), axis=0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns stay NaN
        return np.asarray(np.nanpercentile(stack, list(percentiles), axis=0))


def _unwrap(signal: str) -> bool:
    return signal.rsplit(".", 1)[-1] in UNWRAPPED_FIELDS


def aggregate(
    out: Path,
    plan: SweepPlan,
    n_samples: int,
    *,
    run: SweepRun | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``bands.csv``, ``metrics.csv`` and ``summary.json`` of a sweep folder from its sample files.

    Parameters
    ----------
    out : Path
        The sweep folder.
    plan : SweepPlan
    n_samples : int
        Samples ``0..n_samples-1`` make the sweep.
    run : SweepRun, optional
        The run that just ended (its counts, wall time and throughput go into the summary).
    extra : dict, optional
        More summary keys (scheduler, ...).

    Returns
    -------
    dict
        The summary written. Bands and metrics are written only when at least one sample finished ok.
    """
    records = finished_samples(out, n_samples)
    ok = sorted(k for k, r in records.items() if r["status"] == "done")
    failed = sorted(k for k, r in records.items() if r["status"] == "failed")
    spec = plan.spec
    if ok:
        _write_bands(out, plan, ok)
        _write_metrics(out, plan, records, ok)
    missing = n_samples - len(ok) - len(failed)
    if run is not None and run.status == "interrupted":
        status = "interrupted"
    elif missing:
        status = "incomplete"
    else:
        status = "completed"
    summary: dict[str, Any] = {
        "kind": "sweep",
        "name": plan.name,
        "murkit_version": __version__,
        "scenario_file": str(Path(plan.file).resolve()) if plan.file else None,
        "status": status,
        "samples": n_samples,
        "samples_done": len(ok),
        "samples_failed": len(failed),
        "samples_missing": missing,
        "seed": spec.seed,
        "seeding": SEEDING,
        "parameters": [_parameter_summary(p) for p in spec.parameters],
        "bands": list(spec.bands),
        "percentiles": list(PERCENTILES),
        "metrics": [m.name for m in spec.metrics],
        "duration": plan.scenario.duration,
        "dt": plan.scenario.options.dt,
        "integrator": plan.scenario.options.integrator,
        "closed_loop": (
            {
                "controller": plan.controller.kind,
                "designed_for": "nominal modules",
                "faults": len(plan.faults),
            }
            if plan.controller is not None
            else None
        ),
        "failures": [
            {"sample": k, "message": records[k].get("message", "")} for k in failed[:MAX_LISTED_FAILURES]
        ],
    }
    if ok:
        walls = [float(records[k].get("wall_time", 0.0)) for k in ok]
        summary["sample_wall_time"] = {"mean": float(np.mean(walls)), "max": float(np.max(walls))}
    if run is not None:
        summary["run"] = _run_summary(run)
        summary["throughput_samples_per_min"] = run.throughput_per_min
        summary["wall_time"] = run.wall_time
    if extra:
        summary.update(extra)
    write_json(out / "summary.json", summary)
    return summary


def _write_bands(out: Path, plan: SweepPlan, ok: Sequence[int]) -> None:
    """Write ``bands.csv``: the percentile bands of every band signal over the samples that finished ok.

    Parameters
    ----------
    out : Path
        The sweep folder.
    plan : SweepPlan
    ok : sequence of int
        Samples that finished ok, ascending.
    """
    tables = read_sample_tables(out, list(ok))
    grid = time_grid(plan)
    columns = ["t"]
    blocks = [grid[None, :]]
    for signal in plan.spec.bands:
        series = [
            (table["t"], table[signal]) for table in tables.values() if table is not None and signal in table
        ]
        blocks.append(percentile_bands(grid, series, unwrap=_unwrap(signal)))
        columns.extend(f"{signal}.p{p:02d}" for p in PERCENTILES)
    write_csv(out / "bands.csv", columns, np.vstack(blocks).T)


def _write_metrics(out: Path, plan: SweepPlan, records: dict[int, dict[str, Any]], ok: Sequence[int]) -> None:
    """Write ``metrics.csv``: per sample that finished ok, its end metrics and drawn values.

    Parameters
    ----------
    out : Path
        The sweep folder.
    plan : SweepPlan
    records : dict of int to dict
        The samples' JSON records (:func:`murkit.sweep.runner.finished_samples`).
    ok : sequence of int
        Samples that finished ok, ascending.
    """
    spec = plan.spec
    metric_names = [m.name for m in spec.metrics]
    labels = list(spec.labels())
    rows = []
    for k in ok:
        r = records[k]
        m, d = r.get("metrics") or {}, r.get("draws") or {}
        rows.append(
            [float(k)] + [_num(m.get(n)) for n in metric_names] + [_num(d.get(label)) for label in labels]
        )
    write_csv(
        out / "metrics.csv",
        ["sample", *metric_names, *(f"draw.{label}" for label in labels)],
        np.asarray(rows, dtype=float).reshape(len(rows), 1 + len(metric_names) + len(labels)),
    )


def _parameter_summary(p: UncertainParameter) -> dict[str, Any]:
    """One uncertain parameter as ``summary.json`` lists it (its distribution's own two numbers).

    Parameters
    ----------
    p : UncertainParameter

    Returns
    -------
    dict
    """
    return {
        "key": p.key,
        "modules": list(p.modules),
        "nominal": list(p.nominal),
        "distribution": p.distribution,
        "relative": p.relative,
        "shared": p.shared,
        **({"mean": p.mean, "std": p.std} if p.distribution == "normal" else {"low": p.low, "high": p.high}),
    }


def _run_summary(run: SweepRun) -> dict[str, Any]:
    """The ``run`` entry of ``summary.json``: what the invocation that just ended did.

    Parameters
    ----------
    run : SweepRun

    Returns
    -------
    dict
    """
    entry: dict[str, Any] = {
        "status": run.status,
        "finished_before": run.finished_before,
        "done": run.done,
        "failed": run.failed,
        "lost": run.lost,
        "wall_time": run.wall_time,
        "workers": run.workers,
        "throughput_samples_per_min": run.throughput_per_min,
    }
    if run.lost_messages:
        entry["lost_messages"] = list(run.lost_messages)
    return entry


def _num(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else float("nan")


TABLES_PER_PARSE = 256
"""Sample CSV files whose rows :func:`read_sample_tables` parses in one call."""


def read_sample_tables(out: Path, ks: list[int]) -> dict[int, dict[str, np.ndarray] | None]:
    """The trajectory subsets of samples ``ks`` (:func:`read_sample_table` each), parsed many files at a time.

    The files of a sweep share one header and are written whole (:func:`murkit.sweep.runner.write_sample`):
    the rows of up to :data:`TABLES_PER_PARSE` of them are parsed by one call of the CSV reader that
    :func:`murkit.results.read_csv` uses (:func:`murkit.results.csv_text.parse_block`), then split by file,
    which gives the same numbers as reading them one by one. A file that does not fit that layout (another
    header, a cut last line, an empty cell or a word the reader refuses) is read by :func:`read_sample_table`.

    Parameters
    ----------
    out : Path
        The sweep folder.
    ks : list of int
        Sample indices.

    Returns
    -------
    dict of int to (dict of str to array, or None)
        Per sample its columns, or None when it has no CSV file.
    """
    tables: dict[int, dict[str, np.ndarray] | None] = {}
    for start in range(0, len(ks), TABLES_PER_PARSE):
        chunk = ks[start : start + TABLES_PER_PARSE]
        tables.update(_parse_tables(out, chunk))
    return tables


def _parse_tables(out: Path, ks: list[int]) -> dict[int, dict[str, np.ndarray] | None]:
    """:func:`read_sample_tables` of one chunk: one parse for the files of the common layout."""
    from murkit.results.csv_text import parse_block

    tables: dict[int, dict[str, np.ndarray] | None] = {}
    header: str | None = None
    bodies: list[tuple[int, str, int]] = []
    for k in ks:
        try:
            text = (out / SAMPLES_DIR / f"{sample_stem(k)}.csv").read_text(encoding="utf-8")
        except FileNotFoundError:
            tables[k] = None
            continue
        head, _, body = text.partition("\n")
        header = head if header is None else header
        rows = body.count("\n")
        width = head.count(",") + 1
        plain = head == header and body.endswith("\n") and "\n\n" not in body and not body.startswith("\n")
        if plain and width > 1 and body.count(",") == rows * (width - 1) and ",," not in body:
            bodies.append((k, body, rows))
        else:
            tables[k] = read_sample_table(out, k)
    names = (header or "").split(",")
    parsed = parse_block("".join(b for _, b, _ in bodies), len(names)) if bodies else None
    if parsed is None:
        tables.update({k: read_sample_table(out, k) for k, _, _ in bodies})
    else:
        row = 0
        for k, _, rows in bodies:
            block = parsed[row : row + rows]
            tables[k] = {name: block[:, i] for i, name in enumerate(names)}
            row += rows
    return {k: tables[k] for k in ks}
