"""Sweeps on real Dask clusters: the CLI on its own two-worker LocalCluster, and on a two-worker LocalCluster
started by the tests (``--scheduler``) where a worker is killed or the sweep is interrupted mid-run.

Physics reference: every sample is the decoupled surge of one Table-P1 module (``sweep_cases``), whose speed
and position are known in closed form for the sample's drawn mass and damping."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sweep_cases import SAMPLES, SEED, murkit, surge_doc, surge_u, surge_x, write_doc

from murkit.errors import MurkitInputError
from murkit.results import read_csv
from murkit.sweep import aggregate, plan_from_dict, resume_folder, run_sweep, start_folder

# CSV files keep 10 significant digits (|u| < 0.3 m/s, |x| < 3 m) and RK4's error at dt/tau ~ 2e-3 is ~1e-11:
TRAJECTORY_TOL = 1e-8
WAIT_S = 90.0  # generous bound for a loaded 2-core machine; the runs take a few seconds


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """A two-worker LocalCluster (processes, one thread each, 127.0.0.1). ``allowed_failures=0`` makes the
    scheduler give up on a task whose worker dies instead of silently rerunning it, so that the kill test
    exercises the lost-task path and ``--resume``. Work stealing is off: the sweep sends each worker its first
    batch, and a batch that waits on the blocked worker (:func:`_blocked`) must stay there until the test acts;
    with stealing on, the free worker took it over and finished the whole sweep (a sample takes ~10 ms once the
    library is compiled) before the test could see a task held."""
    dd = pytest.importorskip("dask.distributed")
    dask = pytest.importorskip("dask")
    with dask.config.set({"distributed.scheduler.work-stealing": False}):
        local = dd.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
            scheduler_kwargs={"allowed_failures": 0, "dashboard_address": "127.0.0.1:0"},
        )
    client = dd.Client(local)
    client.wait_for_workers(2, timeout=60)
    yield client
    client.close()
    local.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The base sweep (8 samples of 10 s) run by ``murkit sweep --workers 2`` on its own LocalCluster."""
    folder = tmp_path_factory.mktemp("reference")
    scenario = write_doc(folder / "surge.yaml", surge_doc())
    proc = murkit(
        "sweep", str(scenario), "--samples", str(SAMPLES), "--workers", "2", "--out", "out", cwd=folder
    )
    assert proc.returncode == 0, proc.stderr
    return folder / "out"


def _records(out: Path) -> dict[int, dict[str, Any]]:
    return {
        int(p.stem.removeprefix("sample-")): json.loads(p.read_text())
        for p in (out / "samples").glob("*.json")
    }


def test_local_cluster_sweep_matches_the_analytic_surge(reference: Path) -> None:
    """Per-sample files, bands, metrics and summary of the reference sweep. Each sample's stored surge speed and
    position equal the closed-form response for its own drawn mass and X_u; the percentile bands of A.u equal
    NumPy's percentiles of the closed-form speeds of the 8 samples; sway stays 0; the report is written."""
    out = reference
    records = _records(out)
    assert sorted(records) == list(range(SAMPLES))
    assert {p.name for p in (out / "samples").glob("*.csv")} == {
        f"sample-{k:05d}.csv" for k in range(SAMPLES)
    }
    grid = np.arange(101) * 0.1
    analytic = []
    for k, r in records.items():
        assert r["status"] == "done" and r["seed"] == {"entropy": SEED, "spawn_key": [k]}
        mass, damping = r["draws"]["A.mass"], r["draws"]["A.linear_damping[0]"]
        table = read_csv(out / "samples" / f"sample-{k:05d}.csv")
        np.testing.assert_allclose(table["t"], grid, atol=1e-9)
        np.testing.assert_allclose(table["A.u"], surge_u(grid, mass, damping), rtol=0, atol=TRAJECTORY_TOL)
        np.testing.assert_allclose(table["A.x"], surge_x(grid, mass, damping), rtol=0, atol=TRAJECTORY_TOL)
        np.testing.assert_allclose(table["A.y"], 0.0, atol=1e-12)
        assert r["metrics"]["final.A.u"] == pytest.approx(
            surge_u(grid, mass, damping)[-1], abs=TRAJECTORY_TOL
        )
        analytic.append(surge_u(grid, mass, damping))
    bands = read_csv(out / "bands.csv")
    assert list(bands)[:6] == ["t", "A.x.p05", "A.x.p25", "A.x.p50", "A.x.p75", "A.x.p95"]
    np.testing.assert_allclose(bands["t"], grid, atol=1e-9)
    for p in (5, 25, 50, 75, 95):
        expected = np.percentile(np.vstack(analytic), p, axis=0)
        np.testing.assert_allclose(bands[f"A.u.p{p:02d}"], expected, rtol=0, atol=TRAJECTORY_TOL)
    metrics = read_csv(out / "metrics.csv")
    assert metrics["sample"].tolist() == list(range(SAMPLES))
    assert set(metrics) == {
        "sample",
        "final.A.u",
        "final.A.x",
        "max.A.u",
        "draw.A.linear_damping[0]",
        "draw.A.mass",
    }
    # the speed rises monotonically to F / X_u, so its maximum is its final value
    np.testing.assert_allclose(metrics["max.A.u"], metrics["final.A.u"], rtol=1e-12)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "sweep" and summary["status"] == "completed"
    assert (summary["samples_done"], summary["samples_failed"], summary["samples_missing"]) == (SAMPLES, 0, 0)
    assert summary["seed"] == SEED and summary["scheduler"] == "local, 2 workers"
    assert summary["run"]["workers"] == 2 and summary["throughput_samples_per_min"] > 0
    assert (out / "figures" / "bands.png").is_file() and "Sweep" in (out / "report.html").read_text()


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "murkit.cli", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _snapshot(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in (out / "samples").iterdir() if not p.name.startswith(".")}


def _resume_and_compare(
    out: Path, scenario: Path, address: str, reference: Path, kept: dict[str, bytes]
) -> None:
    proc = murkit(
        "sweep",
        str(scenario),
        "--scheduler",
        address,
        "--out",
        str(out),
        "--resume",
        "--no-report",
        cwd=out.parent,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["samples_done"] == SAMPLES
    assert summary["run"]["finished_before"] + summary["run"]["done"] == SAMPLES
    for name, data in kept.items():  # nothing finished before was rewritten
        assert (out / "samples" / name).read_bytes() == data, name
    # same seeds, same aggregate, whatever the cluster, the interruption and the completion order
    assert (out / "bands.csv").read_bytes() == (reference / "bands.csv").read_bytes()
    assert (out / "metrics.csv").read_bytes() == (reference / "metrics.csv").read_bytes()


@contextlib.contextmanager
def _blocked(client: Any, worker: str) -> Iterator[None]:
    """Keep one worker busy with a task that waits on a Dask Event until the block is lifted: the sweep task the
    scheduler gives that worker (it has one free slot) then stays on it, unfinished, whatever the speed of the
    simulator, so the test acts while the sweep is certainly mid-run."""
    dd = pytest.importorskip("dask.distributed")
    name = f"unblock-{uuid.uuid4().hex}"
    future = client.submit(
        lambda n: __import__("distributed").Event(n).wait(WAIT_S), name, workers=[worker], allow_other_workers=False,
        pure=False,
    )  # fmt: skip
    _until(lambda: future.key in client.processing([worker]).get(worker, ()))
    try:
        yield
    finally:
        dd.Event(name, client=client).set()
        future.release()


def _until(ready: Callable[[], bool], proc: subprocess.Popen[str] | None = None) -> None:
    deadline = time.monotonic() + WAIT_S
    while not ready():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"sweep ended before the test could act: {proc.communicate()}")
        if time.monotonic() > deadline:
            raise AssertionError("no progress")
        time.sleep(0.02)


def _mid_run(client: Any, worker: str, out: Path, proc: subprocess.Popen[str]) -> None:
    """Wait until a sample is finished and a sweep task sits on the blocked worker."""

    def ready() -> bool:
        stuck = any(str(k).startswith("murkit-sweep-") for k in client.processing([worker]).get(worker, ()))
        return stuck and (out / "samples").is_dir() and any((out / "samples").glob("*.json"))

    _until(ready, proc)


def test_killed_worker_loses_no_finished_sample_and_resume_completes(
    cluster: Any, reference: Path, tmp_path: Path
) -> None:
    """SIGKILL a worker of the test's cluster while it holds a sweep task and other samples are finished: the
    sweep reports the sample(s) it held as lost (exit 1, pointing to --resume) and keeps every finished file byte
    for byte; ``--resume`` then runs only the missing ones, and the aggregate equals the reference run's."""
    scenario = write_doc(tmp_path / "surge.yaml", surge_doc())
    out = tmp_path / "out"
    address = cluster.scheduler.address
    pids = cluster.run(os.getpid)
    victim = sorted(pids)[0]
    with _blocked(cluster, victim):
        proc = _start(
            ["sweep", str(scenario), "--samples", str(SAMPLES), "--scheduler", address, "--out", str(out)],
            tmp_path,
        )
        try:
            _mid_run(cluster, victim, out, proc)
            kept = _snapshot(out)
            os.kill(pids[victim], signal.SIGKILL)
            _, err = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 1, err
    assert "sample(s) lost" in err and "--resume" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    lost = summary["run"]["lost"]  # 1 with Dask's default worker saturation (one queued task per free slot)
    assert summary["status"] == "incomplete" and 1 <= lost < SAMPLES
    assert (summary["samples_done"], summary["samples_missing"]) == (SAMPLES - lost, lost)
    for name, data in kept.items():
        assert (out / "samples" / name).read_bytes() == data, name
    cluster.wait_for_workers(2, timeout=WAIT_S)  # the nanny restarts the killed worker
    _resume_and_compare(out, scenario, address, reference, kept)
    assert json.loads((out / "summary.json").read_text())["run"]["done"] == lost


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_sweep_keeps_finished_samples(cluster: Any, tmp_path: Path, sig: signal.Signals) -> None:
    """Ctrl-C (SIGINT) or SIGTERM while a sweep is mid-run: exit 128 + N (130, 143: the shell convention), every
    finished sample kept (a record and its trajectory), the summary saying "interrupted" with the count on disk,
    and a pointer to --resume (which the kill test exercises)."""
    scenario = write_doc(tmp_path / "surge.yaml", surge_doc())
    out = tmp_path / "out"
    address = cluster.scheduler.address
    cluster.wait_for_workers(2, timeout=WAIT_S)
    victim = sorted(cluster.run(os.getpid))[0]
    with _blocked(cluster, victim):
        proc = _start(
            ["sweep", str(scenario), "--samples", str(SAMPLES), "--scheduler", address, "--out", str(out)],
            tmp_path,
        )
        try:
            _mid_run(cluster, victim, out, proc)
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 128 + sig, err
    assert "--resume" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    records = _records(out)
    assert summary["status"] == "interrupted" and summary["samples_done"] == len(records)
    assert 1 <= len(records) < SAMPLES
    assert all((out / "samples" / f"sample-{k:05d}.csv").is_file() for k in records)
    assert summary["samples_missing"] == SAMPLES - len(records)


def test_failed_samples_are_recorded_not_fatal(cluster: Any, tmp_path: Path) -> None:
    """X_|u|u = 0 + N(0, 1) kg/m: samples whose draw is negative are refused by the preset loader (positive
    magnitudes, spec 06) and recorded as failed with the loader's message; the others run. The count of failures
    equals the count of negative first normal variates of NumPy's spawned children (independent reference)."""
    n = 6
    doc = surge_doc(
        duration=0.5,
        dt=0.01,
        output_every=10,
        parameters=[
            {"key": "quadratic_damping[0]", "modules": ["A"], "distribution": "normal", "std": 1.0,
             "relative": False}
        ],
    )  # fmt: skip
    plan = plan_from_dict(doc, file="surge.yaml")
    children = np.random.SeedSequence(SEED).spawn(n)
    negative = {k for k in range(n) if np.random.default_rng(children[k]).normal(0.0, 1.0) < 0}
    assert 0 < len(negative) < n
    out = start_folder(tmp_path / "out", plan, n)
    result = run_sweep(plan, out, n, cluster)
    assert (result.done, result.failed, result.lost, result.status) == (
        n - len(negative),
        len(negative),
        0,
        "completed",
    )
    summary = aggregate(out, plan, n, run=result)
    assert {f["sample"] for f in summary["failures"]} == negative
    assert all("quadratic_damping" in f["message"] for f in summary["failures"])
    assert read_csv(out / "metrics.csv")["sample"].tolist() == sorted(set(range(n)) - negative)


def test_resume_refuses_another_seed_or_a_non_sweep_folder(tmp_path: Path) -> None:
    """--resume on a folder started with seed 31 from a scenario now saying 32 exits 2 naming the scenario file
    and ``uncertainties.seed``; on a folder that is no sweep there is nothing to resume."""
    plan = plan_from_dict(surge_doc(), file="surge.yaml")
    start_folder(tmp_path / "out", plan, SAMPLES)
    changed = write_doc(tmp_path / "surge.yaml", surge_doc(seed=SEED + 1))
    proc = murkit("sweep", str(changed), "--resume", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2 and "uncertainties.seed" in proc.stderr and str(changed) in proc.stderr
    assert "Traceback" not in proc.stderr
    (tmp_path / "other").mkdir()
    with pytest.raises(MurkitInputError, match="nothing to resume"):
        resume_folder(tmp_path / "other", plan, None)


def test_a_parquet_output_format_is_noted_and_the_samples_stay_csv(tmp_path: Path) -> None:
    """``simulation.output_format: parquet`` is for ``murkit simulate``: a sweep of such a file says so and
    writes its sample tables as CSV, no Parquet file anywhere in the folder."""
    pytest.importorskip("pyarrow")
    doc = surge_doc()
    doc["simulation"]["output_format"] = "parquet"
    scenario = write_doc(tmp_path / "surge.yaml", doc)
    proc = murkit("sweep", str(scenario), "--samples", "2", "--workers", "1", "--no-report", "--out", "out",
                  cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "output_format: parquet applies to murkit simulate" in proc.stdout
    assert len(list((tmp_path / "out" / "samples").glob("*.csv"))) == 2
    assert not list((tmp_path / "out").rglob("*.parquet"))
