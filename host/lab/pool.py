"""The one process-pool mapper of sweeps: every item a pure function call, results in order.

A run is a pure function of its spec, so the items can go to any worker in any order
and the results still come back in the order of the items; ``on_done`` sees each
result as it arrives (a progress bar, a store that appends).
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")


def map_ordered(fn: Callable[[T], dict[str, Any]], items: Sequence[T], jobs: int,
                on_done: Callable[[dict[str, Any]], None] | None = None,
                cost: Callable[[T], float] | None = None) -> list[dict[str, Any]]:
    """``[fn(item) for item in items]`` over ``jobs`` worker processes (in this process
    for one); with ``cost`` the dearest items are submitted first, so that no worker is
    left with a long one at the end."""
    results: list[dict[str, Any] | None] = [None] * len(items)
    if jobs <= 1:
        for i, item in enumerate(items):
            results[i] = fn(item)
            if on_done:
                on_done(results[i])  # type: ignore[arg-type]
        return [r for r in results if r is not None]
    order = list(range(len(items)))
    if cost is not None:
        order.sort(key=lambda i: -cost(items[i]))
    with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(fn, items[i]): i for i in order}
        for fut in cf.as_completed(futures):
            results[futures[fut]] = fut.result()
            if on_done:
                on_done(results[futures[fut]])  # type: ignore[arg-type]
    return [r for r in results if r is not None]
