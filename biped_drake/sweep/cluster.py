"""Where a sweep's tasks run: ``open_client`` yields a Dask ``Client`` either on a fresh
``LocalCluster`` (one single-threaded worker process per core by default, listening on
127.0.0.1 only, dashboard off, closed on exit) or attached to an existing scheduler by address
(never shut down), with connection failures turned into clear errors. Imports
``dask`` and ``distributed``."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import dask
from distributed import Client, LocalCluster

__all__ = ["ClusterInfo", "connect", "open_client"]


@dataclass(frozen=True)
class ClusterInfo:
    """What a sweep ran on: ``kind`` ("LocalCluster" or "external") and the scheduler address."""

    kind: str
    address: str


def connect(address: str, timeout: float) -> Client:
    """Return a Client attached to the scheduler at ``address``; raise ValueError for a malformed
    address, TimeoutError if nobody answers within ``timeout`` [s], OSError otherwise."""
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as exc:
        _close_failed_client(exc)
        raise _connect_error(address, timeout, exc) from exc


def _connect_error(address: str, timeout: float, exc: Exception) -> Exception:
    """Return the error to raise for a failed connection to ``address`` (see ``connect``)."""
    if isinstance(exc, ValueError):
        return ValueError(f"bad Dask scheduler address {address!r}: {exc}")
    if isinstance(exc, TimeoutError) or (
        isinstance(exc, OSError) and "timed out" in str(exc).lower()
    ):
        return TimeoutError(f"no Dask scheduler answered at {address} within {timeout:g} s ({exc})")
    if isinstance(exc, OSError):
        return OSError(f"could not connect to a Dask scheduler at {address}: {exc}")
    # something answered, but not as a scheduler (e.g. a proxy sending garbage)
    return OSError(f"{address} did not answer as a Dask scheduler ({type(exc).__name__}: {exc})")


def _close_failed_client(exc: BaseException) -> None:
    """Close the half-built Client a failed ``Client(...)`` left in ``exc``'s traceback.

    Left alone, its ``__del__`` may run during garbage collection in the IO-loop thread of the
    next Client and deadlock there (seen with distributed 2026.11: the next Client then fails
    with a bare AssertionError after 10 s).
    """
    tb = exc.__traceback__
    while tb is not None:
        candidate = tb.tb_frame.f_locals.get("self")
        tb = tb.tb_next
        if isinstance(candidate, Client):
            try:
                candidate.close(timeout=2)
            except Exception:  # already broken: closing is best effort
                pass
            return


@contextmanager
def open_client(
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int = 2,
    connect_timeout: float = 10.0,
) -> Iterator[tuple[Client, ClusterInfo]]:
    """Yield ``(client, info)``: on the scheduler at ``scheduler`` if given (left running), else
    on a LocalCluster of ``workers`` processes (default ``os.cpu_count()``) whose scheduler lets
    a task survive ``retries`` worker deaths; the local cluster is closed on exit."""
    if scheduler is not None:
        client = connect(scheduler, connect_timeout)
        try:
            yield client, ClusterInfo("external", client.scheduler.address)
        finally:
            client.close()
        return
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    # One task per worker at a time (no tasks queued on a worker): a worker that dies takes
    # only its running task with it, and costs that task one of its ``retries``.
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
        cluster = _local_cluster(n_workers, retries)
    try:
        with Client(cluster, set_as_default=False) as client:
            yield client, ClusterInfo("LocalCluster", cluster.scheduler_address)
    finally:
        # Workers that imported pydrake take a few seconds to exit: the nanny then kills
        # them and logs a warning per worker, expected here, so it is not shown.
        nanny = logging.getLogger("distributed.nanny")
        level = nanny.level
        nanny.setLevel(logging.ERROR)
        try:
            cluster.close()
        finally:
            nanny.setLevel(level)


def _local_cluster(n_workers: int, retries: int) -> LocalCluster:
    """Return a started LocalCluster of ``n_workers`` single-threaded worker processes."""
    return LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        # dashboard stays off; the scheduler's small HTTP server (health, metrics) takes a
        # free port on 127.0.0.1 rather than the fixed 8787.
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0", "allowed_failures": retries},
        preload=["biped_drake.sweep.worker_setup"],  # workers ignore Ctrl-C; we close them
    )
