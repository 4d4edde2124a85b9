"""Replay a session log through the dashboard, at the pace it was recorded (or faster).

The records carry the host time they were written at; ``speed`` X shows X seconds of
the session per second of wall time, 0 as fast as the terminal takes it.  Since the
dashboard is driven by records, a replay ends in exactly the state the live session
ended in.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from host.errors import UsageError
from host.logs.reader import iter_records
from host.ui.dashboard import Dashboard, DashboardState

#: Waits shorter than this are not slept: a sleep per record would cost more than it shows.
MIN_SLEEP_S = 0.002


def replay(path: str | Path, dashboard: Dashboard, speed: float = 1.0,
           sleep: Callable[[float], None] = time.sleep,
           clock: Callable[[], float] = time.monotonic) -> DashboardState:
    """Feed every record of the log at ``path`` to ``dashboard``; its final state."""
    if not speed >= 0:
        raise UsageError(f"--speed {speed}: give 0 (as fast as possible) or more")
    start = clock()
    for record in iter_records(path):
        if speed > 0:
            wait = record["t"] / speed - (clock() - start)
            if wait >= MIN_SLEEP_S:
                sleep(wait)
        dashboard.apply(record)
    return dashboard.state
