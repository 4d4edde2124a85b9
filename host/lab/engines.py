"""Engines picked by a string, as pyserial picks a port by URL: runs on a Dask cluster.

``--dask`` takes one of two addresses:

* ``tcp://HOST:PORT``: a running ``dask scheduler`` with ``dask worker`` processes on
  as many machines as there are, each with the project installed;
* ``local:N``: a cluster of N worker processes on this machine (one thread each: a
  run is CPU-bound Python), started for the command and stopped after it.

Each run is a pure function of its spec, submitted to the scheduler as it is to a
process pool, so the results are the same, run for run, as with ``--jobs``; a run on
a worker that is lost is simply run again on another.  :mod:`distributed` is imported
only when an address is given: a plain ``djsm`` does not pay its import time.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TypeVar

from host.errors import HostError, UsageError
from host.lab.pool import Engine, OnDone, Processes, Result

if TYPE_CHECKING:
    import distributed

T = TypeVar("T")

#: What ``--dask`` allows, for its error messages.
ALLOWED = "tcp://HOST:PORT (a running dask scheduler) or local:N (N worker processes on this machine)"
#: How long to wait for a scheduler to answer, and for its first worker.
CONNECT_TIMEOUT_S = 5.0

_LOCAL = re.compile(r"local:(\d+)")
_TCP = re.compile(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d+)")


class ClusterError(HostError):
    """The Dask cluster failed a run it could not finish (its workers kept dying on it)."""


def parse_address(text: str) -> tuple[str, int | str]:
    """``("local", N)`` or ``("tcp", "tcp://HOST:PORT")``; UsageError naming what is wrong."""
    local = _LOCAL.fullmatch(text)
    if local:
        workers = int(local.group(1))
        if workers < 1:
            raise UsageError(f"--dask {text}: give at least 1 worker process (local:N, N from 1)")
        return "local", workers
    tcp = _TCP.fullmatch(text)
    if tcp:
        port = int(tcp.group(2))
        if not 0 < port < 65536:
            raise UsageError(f"--dask {text}: port {port} is not one of 1..65535; give {ALLOWED}")
        return "tcp", text
    raise UsageError(f"--dask {text!r} is not a Dask address; give {ALLOWED}")


def open_engine(address: str | None, jobs: int) -> Engine:
    """The engine of a command: ``jobs`` worker processes here, or the Dask cluster at
    ``address`` (connected, with at least one worker, before this returns)."""
    if address is None:
        return Processes(jobs)
    return DaskEngine.open(address)


class DaskEngine(Engine):
    """Runs the calls as tasks of a Dask scheduler; results in the order of the items."""

    def __init__(self, client: "distributed.Client", name: str,
                 cluster: "distributed.LocalCluster | None" = None) -> None:
        self.client = client
        self.cluster = cluster
        self.name = name
        self.width = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())

    @classmethod
    def open(cls, address: str, timeout_s: float | None = None) -> "DaskEngine":
        """Start (``local:N``) or connect to (``tcp://``) the cluster; UsageError for an
        address that is malformed, answers not, or has no worker within ``timeout_s``
        (default :data:`CONNECT_TIMEOUT_S`)."""
        kind, value = parse_address(address)  # before the import: a typo needs no package
        timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
        try:
            import distributed
        except ImportError as exc:
            raise UsageError(f"--dask {address}: the package distributed is not installed; "
                             "pip install -e '.[cluster]'") from exc
        if kind == "local":
            cluster = distributed.LocalCluster(n_workers=int(value), threads_per_worker=1, processes=True,
                                               dashboard_address=None, silence_logs=logging.ERROR)
            return cls(distributed.Client(cluster), f"dask {address}", cluster)
        try:
            client = distributed.Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--dask {address}: no Dask scheduler answered there within {timeout_s:g} s; "
                             f"give {ALLOWED}") from exc
        try:
            client.wait_for_workers(1, timeout=timeout_s)
        except TimeoutError as exc:
            client.close()
            raise UsageError(f"--dask {address}: the scheduler has no worker after {timeout_s:g} s; "
                             f"start one with `dask worker {address}`") from exc
        return cls(client, f"dask {address}")

    def map(self, fn: Callable[[T], Result], items: Sequence[T], order: Sequence[int],
            on_done: OnDone | None) -> list[Result]:
        from distributed import KilledWorker, as_completed

        results: list[Result | None] = [None] * len(items)
        # pure=False: two equal items are still two runs (the caller asked for both);
        # the earlier in ``order`` has the higher priority, so the dearest go first.
        futures = {self.client.submit(fn, items[i], pure=False, priority=len(order) - rank): i
                   for rank, i in enumerate(order)}
        try:
            for fut in as_completed(futures):
                try:
                    results[futures[fut]] = result = fut.result()
                except KilledWorker as exc:
                    raise ClusterError(f"{self.name}: the run of {items[futures[fut]]!r} was lost with "
                                       f"every worker that took it ({exc})") from exc
                if on_done:
                    on_done(result)
        finally:
            pending = [f for f in futures if not f.done()]
            if pending:
                self.client.cancel(pending)
        return [r for r in results if r is not None]

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

