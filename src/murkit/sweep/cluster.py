"""The Dask cluster of a sweep: a client on a given scheduler, or a private LocalCluster over TLS.

Issue 15, item 10.
The local cluster binds to 127.0.0.1 and speaks TLS with credentials made for the run
(``distributed.security.Security.temporary()``), so a local process without them is refused by the scheduler
and cannot run code in the workers; no dashboard is served unless asked for (``murkit sweep --dashboard``).
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
from collections.abc import Iterator
from typing import Any

from murkit.errors import MurkitInputError


def _distributed() -> Any:
    """The ``dask.distributed`` module, imported on first use (it is slow to import and untyped)."""
    return importlib.import_module("dask.distributed")


@contextlib.contextmanager
def sweep_client(
    scheduler: str | None = None, workers: int | None = None, *, dashboard: bool = False
) -> Iterator[tuple[Any, str]]:
    """A Dask client on an existing scheduler, or on a new LocalCluster bound to 127.0.0.1 over TLS.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:port``). Without it a ``LocalCluster`` is started: worker
        processes with one thread each, ``workers`` of them (default: one per core), bound to 127.0.0.1; it is
        closed on exit. Its scheduler and workers speak TLS with credentials made for this run
        (``distributed.security.Security.temporary()``: a fresh certificate authority held in memory, required
        of every connection), so another local process can neither submit work nor run code in the workers;
        its HTTP server serves no pages (no dashboard, no JSON or Prometheus routes) unless ``dashboard``.
    workers : int, optional
        Workers of the local cluster (not allowed with ``scheduler``).
    dashboard : bool
        Serve the Dask dashboard of the local cluster on a free port of 127.0.0.1 (its link is in the
        description).

    Yields
    ------
    (client, description)
        The connected client and a description (``"local, 2 workers"`` or the address).

    Raises
    ------
    MurkitInputError
        The scheduler cannot be reached or has no workers, or ``workers`` is given with ``scheduler``.
    """
    dd = _distributed()
    if scheduler is not None:
        if workers is not None:
            raise MurkitInputError(
                "--workers sets the size of the local cluster; it cannot be used with --scheduler"
            )
        with _remote_client(dd, scheduler) as client:
            yield client, scheduler
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise MurkitInputError(f"--workers must be at least 1, got {n}", key="--workers")
    with _forked_workers():  # for the cluster's whole life: a worker restarted by its nanny is forked too
        cluster, security = _local_cluster(dd, n, dashboard=dashboard)
        try:
            client = dd.Client(cluster, security=security)
            where = f"local, {n} worker{'s' if n != 1 else ''}"
            if dashboard:
                where += f", dashboard {client.dashboard_link}"
            try:
                yield client, where
            finally:
                client.close()
        finally:
            cluster.close()


@contextlib.contextmanager
def _remote_client(dd: Any, scheduler: str) -> Iterator[Any]:
    """A client on the scheduler at ``scheduler`` with at least one worker."""
    try:
        client = dd.Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as err:
        raise MurkitInputError(
            f"cannot connect to the Dask scheduler at '{scheduler}': {err}", key="--scheduler"
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=30)
        except (TimeoutError, OSError) as err:
            raise MurkitInputError(
                f"the Dask scheduler at '{scheduler}' has no workers ({err})", key="--scheduler"
            ) from None
        yield client
    finally:
        client.close()


WORKER_PRELOAD: tuple[str, ...] = ("distributed", "murkit.sweep.sample")
"""Modules the local cluster's fork server imports once, before it forks the worker processes."""


@contextlib.contextmanager
def _forked_workers() -> Iterator[None]:
    """Start the local cluster's worker processes from a fork server that has imported the simulator stack.

    With Dask's default start method (``spawn``) every worker process imports murkit's simulator, CasADi and
    SciPy on its first task (about 3 s each on an idle core, all of them at once on the same cores). Under
    ``forkserver`` one server process imports :data:`WORKER_PRELOAD` once (while the client goes on) and each
    worker is a fork of it, with the modules already loaded; a worker restarted by its nanny comes from the
    same server. Where the platform has no fork server the default is kept.
    """
    import multiprocessing

    import dask

    if "forkserver" not in multiprocessing.get_all_start_methods():
        yield
        return
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        importlib.import_module("distributed.utils").get_mp_context()  # Dask's own preload, set once
        multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
        yield


def _local_cluster(dd: Any, n: int, *, dashboard: bool) -> tuple[Any, Any]:
    """A TLS LocalCluster of ``n`` one-thread worker processes on 127.0.0.1 and its credentials."""
    import dask

    security = importlib.import_module("distributed.security").Security.temporary()
    routes = dask.config.get("distributed.scheduler.http.routes") if dashboard else []
    with dask.config.set({"distributed.scheduler.http.routes": routes}):
        cluster = dd.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            protocol="tls",
            security=security,
            dashboard_address="127.0.0.1:0" if dashboard else None,
            silence_logs=logging.ERROR,
            scheduler_kwargs={"dashboard": dashboard, "dashboard_address": "127.0.0.1:0"},
        )
    return cluster, security
