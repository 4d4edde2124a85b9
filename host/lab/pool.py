"""The one mapper of sweeps: every item a pure function call, results in order.

A run is a pure function of its spec, so the items can go to any worker in any order
(and a lost worker's items can simply be run again) and the results still come back in
the order of the items; ``on_done`` sees each result as it arrives (a progress bar, a
store that appends).

What runs the calls is an :class:`Engine`: :class:`Processes` here (worker processes
on this machine, or this process for one), or a Dask cluster
(:class:`host.lab.engines.DaskEngine`, picked by ``--dask``).  Everything that maps
runs, a sweep, a study, the baseline, takes ``jobs`` as an ``int`` (that many worker
processes) or as an open engine, and hands it on unchanged to :func:`map_ordered`.
"""

from __future__ import annotations

import abc
import concurrent.futures as cf
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any, TypeAlias, TypeVar

T = TypeVar("T")
Result = dict[str, Any]
OnDone = Callable[[Result], None]


class Engine(abc.ABC):
    """Runs pure calls somewhere and gives their results back in the order of the items.

    An engine is opened once per command and closed after it (a ``with`` block); what it
    holds open between maps (a cluster, a connection) is its own business.
    """

    #: What ran the calls, for a command's ``timing`` block: ``processes:2``, ``dask local:2``.
    name: str
    #: How many calls it runs at once (when it was opened).
    width: int

    @abc.abstractmethod
    def map(self, fn: Callable[[T], Result], items: Sequence[T], order: Sequence[int],
            on_done: OnDone | None) -> list[Result]:
        """``[fn(item) for item in items]``, submitted in ``order`` (indices into ``items``),
        ``on_done`` called with each result as it finishes."""

    def close(self) -> None:
        """Let go of what the engine holds (nothing for most)."""

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


#: How many worker processes here, or the engine that runs the calls.
Jobs: TypeAlias = "int | Engine"


class Processes(Engine):
    """``jobs`` worker processes on this machine; one runs the calls in this process."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self.width = max(1, jobs)
        self.name = f"processes:{self.width}"

    def map(self, fn: Callable[[T], Result], items: Sequence[T], order: Sequence[int],
            on_done: OnDone | None) -> list[Result]:
        results: list[Result | None] = [None] * len(items)
        if self.jobs <= 1:
            for i, item in enumerate(items):
                results[i] = result = fn(item)
                if on_done:
                    on_done(result)
            return [r for r in results if r is not None]
        with cf.ProcessPoolExecutor(max_workers=self.jobs) as pool:
            futures = {pool.submit(fn, items[i]): i for i in order}
            for fut in cf.as_completed(futures):
                results[futures[fut]] = result = fut.result()
                if on_done:
                    on_done(result)
        return [r for r in results if r is not None]


def engine_of(jobs: Jobs) -> Engine:
    """The engine ``jobs`` stands for: itself, or that many worker processes here."""
    return jobs if isinstance(jobs, Engine) else Processes(jobs)


def map_ordered(fn: Callable[[T], Result], items: Sequence[T], jobs: Jobs,
                on_done: OnDone | None = None,
                cost: Callable[[T], float] | None = None) -> list[Result]:
    """``[fn(item) for item in items]`` on ``jobs`` (a number of worker processes here, in
    this process for one, or an open :class:`Engine`); with ``cost`` the dearest items
    are submitted first, so that no worker is left with a long one at the end."""
    order = list(range(len(items)))
    if cost is not None:
        order.sort(key=lambda i: -cost(items[i]))
    return engine_of(jobs).map(fn, items, order, on_done)
