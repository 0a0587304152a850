"""Samples drawn and built on the workers, the local cluster's forked workers, and the aggregate's fast paths
(issue 17, sweeps, session 6; decision 021).

References: the closed-form surge response of :mod:`sweep_cases` for each sample's own drawn mass and damping;
jobs built in the client (:func:`murkit.sweep.sample.sample_job`, run by :func:`run_batch`), which the
worker-built samples must equal to the last bit (the same loader on the same document, only the transport
changed); NumPy's own ``nanpercentile``; :func:`murkit.results.read_csv` file by file; ``copy.deepcopy``.
"""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import numpy as np
import pytest
from sweep_cases import SEED, surge_doc, surge_u, surge_x

from murkit.results import read_csv, write_csv
from murkit.sweep import percentile_bands, plan_from_dict
from murkit.sweep.aggregate import read_sample_tables
from murkit.sweep.plan import _plain_copy
from murkit.sweep.runner import SAMPLES_DIR, sample_stem
from murkit.sweep.sample import plan_payload, run_batch, run_draws, sample_job

#: RK4's error on the surge response at dt / tau ~ 2e-3 over 2 s is ~1e-12 (m, m/s).
SURGE_TOL = 1e-9


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Compiled libraries go to a temporary cache."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "cache"))


def test_worker_built_samples_follow_the_analytic_surge_and_equal_the_client_built_ones():
    """The plan's bytes, unpickled (as on a worker), give each sample the closed-form surge of its own drawn
    mass and X_u, and exactly the rows, metrics and draws that the client-built jobs give."""
    plan = plan_from_dict(surge_doc(duration=2.0, output_every=20), file="surge.yaml")
    payload = plan_payload(plan)
    assert isinstance(pickle.loads(payload), type(plan))  # the standard unpickler reads it
    ks = (0, 3, 5)
    drawn = run_draws(payload, ks)
    client = [sample_job(plan, k) for k in ks]
    built = run_batch(tuple(job for _, job in client))
    grid = np.arange(11) * 0.2
    for k, (outcome, values), (client_values, _), ref in zip(ks, drawn, client, built, strict=True):
        assert outcome.index == k and outcome.status == "done" and values == client_values
        mass, damping = values["A.mass"], values["A.linear_damping[0]"]
        t = outcome.data[:, 0]
        np.testing.assert_allclose(t, grid, atol=1e-12)
        np.testing.assert_allclose(outcome.data[:, outcome.columns.index("A.u")], surge_u(t, mass, damping),
                                   rtol=0, atol=SURGE_TOL)  # fmt: skip
        np.testing.assert_allclose(outcome.data[:, outcome.columns.index("A.x")], surge_x(t, mass, damping),
                                   rtol=0, atol=SURGE_TOL)  # fmt: skip
        assert outcome.columns == ref.columns and np.array_equal(outcome.data, ref.data)
        assert outcome.metrics == ref.metrics and outcome.steps == ref.steps
    # the drawn parameters really differ (else the comparison would prove little)
    assert len({o.metrics["final.A.u"] for o, _ in drawn}) == len(ks)


def test_refused_draws_come_back_from_the_worker_as_failed_samples():
    """X_|u|u = 0 + N(0, 1) kg/m: a sample whose draw is negative is refused by the preset loader on the worker
    and comes back failed with the loader's message and its draws; which ones equals the negative first normal
    variates of NumPy's spawned children (independent reference)."""
    n = 6
    doc = surge_doc(duration=0.1, output_every=5, parameters=[
        {"key": "quadratic_damping[0]", "modules": ["A"], "distribution": "normal", "std": 1.0, "relative": False}
    ])  # fmt: skip
    plan = plan_from_dict(doc, file="surge.yaml")
    children = np.random.SeedSequence(SEED).spawn(n)
    negative = {k for k in range(n) if np.random.default_rng(children[k]).normal(0.0, 1.0) < 0}
    assert 0 < len(negative) < n
    out = run_draws(plan_payload(plan), tuple(range(n)))
    assert {o.index for o, _ in out if o.status == "failed"} == negative
    for outcome, values in out:
        assert (values["A.quadratic_damping[0]"] < 0) == (outcome.index in negative)
        if outcome.status == "failed":
            assert "quadratic_damping" in (outcome.message or "") and outcome.data.shape[0] == 0


def test_local_cluster_workers_start_with_the_simulator_imported():
    """The local cluster's workers are forked from a server that imported ``murkit.sweep.sample``: the module
    is loaded in a worker before it ran any murkit task (with ``spawn`` it is imported by the first task)."""
    pytest.importorskip("dask.distributed")
    from murkit.sweep.cluster import sweep_client

    with sweep_client(None, 1) as (client, _):
        # ``eval`` is pickled by reference: asking imports nothing of murkit on the worker
        loaded = client.run(eval, "'murkit.sweep.sample' in __import__('sys').modules")
    assert list(loaded.values()) == [True]


def _write_sample_csv(out: Path, k: int, columns: list[str], rows: np.ndarray) -> None:
    write_csv(out / SAMPLES_DIR / f"{sample_stem(k)}.csv", columns, rows)


def test_sample_tables_read_together_equal_each_file_read_alone(tmp_path: Path):
    """Sample CSVs parsed many files per call give the arrays :func:`read_csv` gives for each file, including
    a file with an empty cell (NaN), one with another header and a sample without a file (None)."""
    out = tmp_path
    (out / SAMPLES_DIR).mkdir()
    rng = np.random.default_rng(7)
    columns = ["t", "A.x", "A.u"]
    for k in range(6):
        rows = np.column_stack(
            [np.arange(5 + k) * 0.1, rng.normal(size=(5 + k, 2)) * 10.0 ** rng.integers(-6, 6)]
        )
        if k == 2:
            rows[1, 2] = np.nan
        _write_sample_csv(out, k, columns if k != 4 else ["t", "A.y", "A.u"], rows)
    tables = read_sample_tables(out, [0, 1, 2, 3, 4, 5, 9])
    assert list(tables) == [0, 1, 2, 3, 4, 5, 9] and tables[9] is None
    for k in range(6):
        alone = read_csv(out / SAMPLES_DIR / f"{sample_stem(k)}.csv")
        table = tables[k]
        assert table is not None and list(table) == list(alone)
        for name, values in alone.items():
            np.testing.assert_array_equal(table[name], values)


def test_percentile_bands_equal_numpy_nanpercentile_with_and_without_gaps():
    """Bands over samples on their own grid: equal to NumPy's ``nanpercentile`` of the stacked samples, bit for
    bit, without any NaN (the fast path) and with a sample that has a gap (the NaN-aware path)."""
    rng = np.random.default_rng(3)
    grid = np.linspace(0.0, 1.0, 41)
    samples = [(grid, rng.normal(size=grid.size)) for _ in range(17)]
    stack = np.vstack([y for _, y in samples])
    np.testing.assert_array_equal(
        percentile_bands(grid, samples), np.nanpercentile(stack, [5, 25, 50, 75, 95], axis=0)
    )
    y = samples[4][1].copy()
    y[[0, 40]] = np.nan  # held at the ends by np.interp over the finite values
    samples[4] = (grid, y)
    held = np.interp(grid, grid[1:40], y[1:40])
    stack[4] = held
    np.testing.assert_array_equal(
        percentile_bands(grid, samples), np.nanpercentile(stack, [5, 25, 50, 75, 95], axis=0)
    )


def test_sample_documents_are_copied_as_deepcopy_copies_them():
    """The copy of a parsed document equals ``copy.deepcopy``'s and shares no dict or list with the original."""
    plan = plan_from_dict(surge_doc(), file="surge.yaml")
    doc = dict(plan.document)
    copied = _plain_copy(doc)
    assert copied == copy.deepcopy(doc)
    copied["modules"]["A"]["position"] = [1.0, 2.0, 3.0]
    copied["uncertainties"]["parameters"][0]["std"] = 9.0
    assert "position" not in doc["modules"]["A"] and doc["uncertainties"]["parameters"][0]["std"] != 9.0


def test_the_fork_server_the_cli_starts_early_preloads_what_the_clusters_would():
    """``murkit sweep`` starts the fork server before it imports the sweep stack (so the workers' imports run
    while it plans): it names the cluster's preload modules, and workers forked after it have them loaded."""
    pytest.importorskip("dask.distributed")
    from murkit.cli.sweep import FORK_PRELOAD, _start_fork_server
    from murkit.sweep.cluster import WORKER_PRELOAD, sweep_client

    assert FORK_PRELOAD == WORKER_PRELOAD
    _start_fork_server()
    with sweep_client(None, 1) as (client, _):
        loaded = client.run(eval, "'murkit.sweep.sample' in __import__('sys').modules")
    assert list(loaded.values()) == [True]
