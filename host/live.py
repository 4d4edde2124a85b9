"""Live progress of a session in the terminal: a rich panel on a TTY, plain lines elsewhere.

Only a view: it reads the session's counters on each tick and redraws at most ten
times a second of wall time, so it never changes what a run does.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from rich.console import Console
from rich.live import Live
from rich.table import Table

from protocol import Action, Drive, Source
from sim import Observation

from .session import Session

_SOURCE = {s.value: s.name.lower().replace("_", " ") for s in Source}
REDRAW_S = 0.1
PLAIN_EVERY_SIM_S = 10.0


def _sensor_marks(adc: tuple[int, ...]) -> str:
    return " ".join("#" if v > 500 else "." for v in adc)


class LiveProgress:
    """Callback for :func:`host.experiment.run_experiment` ``on_tick``."""

    def __init__(self, stream: TextIO | None = None, force_plain: bool = False) -> None:
        self.stream = stream or sys.stdout
        self.console = Console(file=self.stream)
        self.plain = force_plain or not self.stream.isatty()
        self._live: Live | None = None
        self._last_draw = 0.0
        self._next_plain_ms = 0
        self._phase = ""

    def __enter__(self) -> "LiveProgress":
        if not self.plain:
            self._live = Live(console=self.console, refresh_per_second=10, transient=True)
            self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.__exit__(None, None, None)
            self._live = None

    def __call__(self, phase: str, session: Session, obs: Observation, drive: Drive) -> None:
        if phase != self._phase:
            self._phase = phase
            self._next_plain_ms = 0
        if self.plain:
            if obs.t_ms >= self._next_plain_ms:
                self._next_plain_ms = obs.t_ms + int(PLAIN_EVERY_SIM_S * 1000)
                c = session.counters
                print(
                    f"{phase:<10} t={obs.t_ms / 1000:7.1f}s laps={obs.progress_m / session.track.length:+6.2f} "
                    f"examples +{c.examples_pos}/-{c.examples_neg} hypotheses +{c.hypotheses_pos}/-{c.hypotheses_neg} "
                    f"homes {c.homes}",
                    file=self.stream,
                    flush=True,
                )
            return
        now = time.monotonic()
        if now - self._last_draw < REDRAW_S or self._live is None:
            return
        self._last_draw = now
        self._live.update(self._panel(phase, session, obs, drive))

    def _panel(self, phase: str, session: Session, obs: Observation, drive: Drive) -> Table:
        c = session.counters
        stats = session.link.stats
        t = Table.grid(padding=(0, 2))
        t.add_column(style="bold")
        t.add_column()
        t.add_row("phase", phase)
        t.add_row("sim time", f"{obs.t_ms / 1000:.1f} s")
        t.add_row("laps", f"{obs.progress_m / session.track.length:+.2f}")
        t.add_row("sensors", _sensor_marks(obs.adc))
        t.add_row("action", f"{Action(drive.action).name} ({_SOURCE.get(drive.source, '?')})")
        t.add_row("examples", f"+{c.examples_pos}  -{c.examples_neg}")
        t.add_row("hypotheses", f"+{c.hypotheses_pos}  -{c.hypotheses_neg}")
        t.add_row("homes", str(c.homes))
        t.add_row("link", f"{stats.frames_tx} tx / {stats.frames_rx} rx frames, {stats.crc_errors} CRC errors")
        return t
