"""The terminal dashboard of a session, live or replayed: a rich panel, or plain lines.

It is driven by log records (``host.logs.writer``), never by the session itself: the live
session feeds it the records its log writes, ``djsm replay`` the records read back
from a file, so both show exactly the same thing.  Only a view: it redraws at most
ten times a second of wall time and changes nothing a run does.
"""

from __future__ import annotations

import collections
import dataclasses
import sys
import time
from collections.abc import Sequence
from typing import Any, TextIO

from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from protocol import Action, Source
from protocol.limits import BITS_PER_BYTE_8N1, DEFAULT_BAUD
from protocol.words import ACTION_HEADER, MEMORY_HEADERS, SENSOR_HEADER
from sim.evaluation import EVALUATION_STARTS

from host.logs.reader import Record

REDRAW_S = 0.1
PLAIN_EVERY_SIM_S = 10.0
#: A sensor mark is lit above this reading: halfway between the firmware's default
#: thresholds (on 600, off 400), so it shows roughly what the firmware sees.
LIT_ADC = 500
#: Rows of each sign the knowledge-base table shows before it says "... n more".
KB_ROWS = 10
#: Link utilisation is measured over this many ticks of robot time.
UTILISATION_TICKS = 100
DEFAULT_CONTROL_PERIOD_MS = 10

_SOURCE = {s.value: s.name.lower().replace("_", " ") for s in Source}
_ACTION = {a.value: a.name for a in Action}


@dataclasses.dataclass
class LinkView:
    frames_tx: int = 0
    frames_rx: int = 0
    bad_frames: int = 0
    bytes_tx: int = 0  # framed bytes of the logged frames
    bytes_rx: int = 0
    crc_errors: int = 0  # from the link counters, which the log carries every second
    dropped_frames: int = 0
    retries: int = 0
    timeouts: int = 0
    nacks: int = 0
    utilisation: float = 0.0  # busier direction, share of the line at the configured baud


@dataclasses.dataclass
class DashboardState:
    """Everything the dashboard shows, folded from log records by :meth:`apply`."""

    command: str = ""
    phase: str = ""
    start: int = 0
    mode: str = ""
    robot_ms: int = 0
    adc: tuple[int, ...] = (0, 0, 0, 0)
    action: int | None = None
    source: int | None = None
    laps: float = 0.0
    cross_m: float = 0.0
    ticks: int = 0
    examples_pos: int = 0
    examples_neg: int = 0
    duplicates: int = 0
    hypotheses_pos: int = 0
    hypotheses_neg: int = 0
    retracted: int = 0
    table_full: int = 0
    homes: int = 0
    unknown_states: int = 0
    ram_used: int = 0
    rules: dict[int, int] = dataclasses.field(default_factory=dict)
    kb_pos: list[str] = dataclasses.field(default_factory=list)
    kb_neg: list[str] = dataclasses.field(default_factory=list)
    recent: collections.deque[str] = dataclasses.field(default_factory=lambda: collections.deque(maxlen=5))
    link: LinkView = dataclasses.field(default_factory=LinkView)
    baud: int = DEFAULT_BAUD
    control_period_ms: int = DEFAULT_CONTROL_PERIOD_MS
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    result: dict[str, Any] | None = None
    _last_drive_ms: int | None = None
    _last_sensors_ms: int | None = None
    _robot_s: float = 0.0
    #: Host time (the records' ``t``) of the first and the last record.
    _t0: float | None = None
    _t1: float = 0.0
    #: Robot time and laps of the last pose before the world was reset.
    _before_reset: tuple[int, float] | None = None
    _window: collections.deque[tuple[float, int, int]] = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=UTILISATION_TICKS + 1))

    def apply(self, r: Record) -> None:
        kind = r["rec"]
        if "t" in r:
            if self._t0 is None:
                self._t0 = float(r["t"])
            self._t1 = float(r["t"])
        if kind == "frame":
            self._frame(r)
        elif kind == "pose":
            self.laps = r["laps"]
            self.cross_m = r["cross_m"]
            self.robot_ms = r["robot_ms"]
        elif kind == "event":
            self._event(r)
        elif kind == "meta":
            self.meta.update({k: v for k, v in r.items() if k not in ("rec", "t")})
            self.baud = int(self.meta.get("baud", self.baud))
            self.control_period_ms = int(self.meta.get("control_period_ms", self.control_period_ms))
        elif kind == "header":
            self.command = r.get("command", "")

    def _frame(self, r: Record) -> None:
        link = self.link
        if r["dir"] == "tx":
            link.frames_tx += 1
            link.bytes_tx += r["n"]
        elif r.get("bad"):
            link.bad_frames += 1
            link.bytes_rx += r["n"]
            return
        else:
            link.frames_rx += 1
            link.bytes_rx += r["n"]
        name = r["type"]
        f = r.get("fields")
        if f is None:
            return
        if name == "DRIVE":
            if f["t_ms"] != self._last_drive_ms:  # a repeated DRIVE answers the same tick
                self.ticks += 1
                self._last_drive_ms = f["t_ms"]
            self.action, self.source = f["action"], f["source"]
        elif name in ("SENSORS", "TEACH"):
            self.adc = tuple(f["adc"])
            self._advance_robot_clock(f["t_ms"])
        elif name == "TELEMETRY":
            self.unknown_states = f["unknown_states"]
            self.ram_used = f["ram_used"]
        elif name == "HOME":
            self.homes += 1

    def _advance_robot_clock(self, t_ms: int) -> None:
        last = self._last_sensors_ms
        if last is None or t_ms < last:
            self._robot_s += self.control_period_ms / 1000.0  # a reset of the world's clock
        elif t_ms > last:
            self._robot_s += (t_ms - last) / 1000.0
        else:
            return  # a repeat of the same tick
        self._last_sensors_ms = t_ms
        if t_ms < self.robot_ms:  # the world was reset for a new phase or start
            self._before_reset = (self.robot_ms, self.laps)
        self.robot_ms = t_ms
        link = self.link
        window = self._window
        window.append((self._robot_s, link.bytes_tx, link.bytes_rx))
        span = window[-1][0] - window[0][0]
        if span > 0:
            busier = max(window[-1][1] - window[0][1], window[-1][2] - window[0][2])
            link.utilisation = busier / span / (self.baud / BITS_PER_BYTE_8N1)

    def _event(self, r: Record) -> None:
        name = r["event"]
        if name == "example" or name == "duplicate":
            if name == "example":
                if r["sign"] == "+":
                    self.examples_pos += 1
                else:
                    self.examples_neg += 1
            else:
                self.duplicates += 1
            rule = r["rule"]
            self.rules[rule] = self.rules.get(rule, 0) + 1
            how = "teacher" if rule == 0 else f"rule {rule}"
            self.recent.append(f"{how}: P({r['sign']}) {r['word']}{' (known)' if name == 'duplicate' else ''}")
        elif name == "hypothesis":
            if r["sign"] == "+":
                self.hypotheses_pos += 1
                self.kb_pos.append(r["word"])
            else:
                self.hypotheses_neg += 1
                self.kb_neg.append(r["word"])
        elif name == "retracted":
            self.retracted += 1
            kb = self.kb_pos if r["sign"] == "+" else self.kb_neg
            if r["word"] in kb:
                kb.remove(r["word"])
            self.recent.append(f"retracted ({r['sign']}) {r['word']}")
        elif name == "revised":
            # The example left its base for the other sign's; the EXAMPLE that follows counts it there.
            if r["sign"] == "+":
                self.examples_pos -= 1
            else:
                self.examples_neg -= 1
            self.recent.append(f"revised: P({r['sign']}) {r['word']} gives way to the latest verdict")
        elif name == "table_full":
            self.table_full += 1
            self.recent.append(f"table {r['table']} full, lost {r['word']}")
        elif name == "mode" or name == "hello":
            self.mode = r["mode"]
        elif name == "home":
            self.recent.append(f"HOME at {r['robot_ms'] / 1000:.1f} s (rule 5)")
        elif name == "phase":
            # The pose at the reset for the next phase may come first: report the one before.
            ms, laps = self._before_reset if self._before_reset is not None else (self.robot_ms, self.laps)
            self._before_reset = None
            if self.phase == "evaluation":
                # Evaluation learns nothing: its news is how each start went.
                self.recent.append(f"start {self.start + 1}: {laps:+.2f} laps in {ms / 1000:.1f} s")
            elif self.phase == "training":
                self.recent.append(f"training over at {ms / 1000:.1f} s, {laps:+.2f} laps")
            self.phase, self.start = r["phase"], r["start"]
        elif name == "link":
            link = self.link
            link.crc_errors = r["crc_errors"]
            link.dropped_frames = r["dropped_frames"]
            link.retries = r["retries"]
            link.timeouts = r["timeouts"]
        elif name == "nack":
            self.link.nacks += 1
            self.recent.append(f"NACK {r['code']} for {r['type']}")
        elif name == "error" or name == "bad_frame":
            self.recent.append(f"{r.get('error', 'bad frame')}: {r.get('message', r.get('type', ''))}")
        elif name == "config":
            self.recent.append(f"config now {r['config_crc']}")
        elif name == "result":
            self.result = r["result"]
            self.recent.append(f"result {r['result'].get('result', '?')}")

    @property
    def robot_s(self) -> float:
        """Robot time of the whole session so far (every phase and start), s."""
        return self._robot_s

    def left_s(self) -> float | None:
        """At most this much robot time is left of a run (the training budget, then each
        start's time limit), s; None when the run's budgets are not known."""
        spec, limit = self.meta.get("spec") or {}, self.meta.get("start_limit_s")
        if limit is None or "max_train_s" not in spec or self.phase not in ("training", "evaluation"):
            return None
        now = self.robot_ms / 1000.0
        if self.phase == "training":
            return max(0.0, spec["max_train_s"] - now) + EVALUATION_STARTS * limit
        return max(0.0, limit - now) + (EVALUATION_STARTS - 1 - self.start) * limit

    def wall_left_s(self) -> float | None:
        """:meth:`left_s` in wall time at the pace the session has kept so far."""
        left = self.left_s()
        if left is None or self._t0 is None or self._robot_s <= 0:
            return None
        return left * (self._t1 - self._t0) / self._robot_s


# --- rendering ----------------------------------------------------------------------------


def _sensor_marks(adc: tuple[int, ...]) -> Text:
    text = Text()
    for k, v in enumerate(adc, start=1):
        if k > 1:
            text.append("  ")
        lit = v > LIT_ADC
        text.append("●" if lit else "○", style="bold yellow" if lit else "dim")
        text.append(f"{k}", style="dim")
    text.append(f"   adc {' '.join(f'{v:4d}' for v in adc)}", style="dim")
    return text


def _kb_text(pos: list[str], neg: list[str], memory: Sequence[str] = ()) -> Text:
    """The paper's table: ``11223344 FBLR`` header (``11223344 LL FBLR`` with memory
    pairs), (+) rows then (-) rows."""
    pairs = "".join(MEMORY_HEADERS[m] for m in memory)
    text = Text(f"{'':<12}{SENSOR_HEADER} {pairs + ' ' if pairs else ''}{ACTION_HEADER}\n", style="bold")
    for sign, words in (("(+)", pos), ("(-)", neg)):
        if not words:
            text.append(f"{sign:<12}(none)\n", style="dim")
        for i, word in enumerate(words[:KB_ROWS]):
            label = sign if i == 0 else ("hypotheses" if i == 1 else "")
            text.append(f"{label:<12}{word}\n")
        if len(words) > KB_ROWS:
            text.append(f"{'':<12}... {len(words) - KB_ROWS} more\n", style="dim")
    text.rstrip()
    return text


def _where(s: DashboardState) -> str:
    """The phase, and for an evaluation which start of how many (e.g. ``evaluation start 2/4``)."""
    if s.phase == "evaluation":
        return f"evaluation start {s.start + 1}/{EVALUATION_STARTS}"
    return s.phase


def render(s: DashboardState, replay: bool = False) -> RenderableType:
    """The dashboard panel for state ``s`` (``replay``: shown from a log by ``djsm replay``)."""
    left = Table.grid(padding=(0, 2))
    left.add_column(style="bold", no_wrap=True)
    left.add_column()
    left.add_row("sensors", _sensor_marks(s.adc))
    action = "-" if s.action is None else _ACTION.get(s.action, str(s.action))
    source = "" if s.source is None else f"  from {_SOURCE.get(s.source, '?')}"
    left.add_row("action", Text(f"{action}{source}"))
    left.add_row("mode", s.mode or "-")
    left.add_row("robot time", f"{s.robot_ms / 1000:.1f} s (session {s.robot_s:.1f} s, {s.ticks} ticks)")
    left.add_row("laps", f"{s.laps:+.2f}   {s.cross_m * 100:.1f} cm off the line")
    left.add_row("left", _left_text(s))
    left.add_row("examples", f"+{s.examples_pos}  -{s.examples_neg}   ({s.duplicates} known again)")
    # What the tables hold now; what was formed and retracted beside it, so the count
    # agrees with the knowledge base shown on the right.
    left.add_row("hypotheses", f"+{len(s.kb_pos)}  -{len(s.kb_neg)}"
                 + (f"   ({s.hypotheses_pos + s.hypotheses_neg} formed, {s.retracted} retracted)"
                    if s.retracted else ""))
    rules = "  ".join(f"{'T' if k == 0 else k}:{n}" for k, n in sorted(s.rules.items())) or "-"
    left.add_row("rules", rules)
    left.add_row("homes", f"{s.homes}   unknown states {s.unknown_states}"
                 + (f"   table full {s.table_full}" if s.table_full else ""))
    link = s.link
    left.add_row("link", f"{link.frames_tx} tx / {link.frames_rx} rx frames, "
                         f"{link.bytes_tx} / {link.bytes_rx} bytes")
    left.add_row("", f"{link.bad_frames} bad, {link.crc_errors} CRC errors, {link.dropped_frames} dropped, "
                     f"{link.retries} retries, {link.nacks} NACKs")
    left.add_row("", f"{link.utilisation * 100:.1f} % of {s.baud} baud (busier direction)")
    right = Group(Text("knowledge base", style="bold"), _kb_text(s.kb_pos, s.kb_neg, s.meta.get("memory", ())),
                  Text("\nrecent", style="bold"), Text("\n".join(s.recent) or "-", style="dim"))
    body = Table.grid(padding=(0, 4))
    body.add_column()
    body.add_column()
    body.add_row(left, right)
    where = _where(s).replace(" start", ", start") if s.phase else "starting"
    session = s.command or "session"
    title = f"djsm replay of a {session} log · {where}" if replay else f"djsm {session} · {where}"
    if s.result is not None:
        title += f" · result {s.result.get('result', '?')}"
    return Panel(body, title=title, title_align="left", expand=False)


def _left_text(s: DashboardState) -> str:
    """What is left of the run, as an upper bound: a start that makes its laps ends early."""
    left, wall = s.left_s(), s.wall_left_s()
    if left is None:
        return "-"
    return f"at most {left:.0f} s of robot time left" + (f" (about {wall:.0f} s here)" if wall is not None else "")


def plain_line(s: DashboardState) -> str:
    """One progress line for output that is not a terminal."""
    left = s.left_s()
    return (f"{_where(s):<10} t={s.robot_ms / 1000:7.1f}s laps={s.laps:+6.2f} "
            f"examples +{s.examples_pos}/-{s.examples_neg} hypotheses +{len(s.kb_pos)}/-{len(s.kb_neg)} "
            f"homes {s.homes}" + (f", {_left_text(s)}" if left is not None else ""))


class Dashboard:
    """Feeds records into a :class:`DashboardState` and shows it.

    On a terminal: a rich panel redrawn at most every :data:`REDRAW_S` of wall time
    (``keep=True`` leaves the last one on screen).  Elsewhere, or with ``plain``: one
    :func:`plain_line` every :data:`PLAIN_EVERY_SIM_S` of robot time of each phase
    and evaluation start.  ``replay`` titles the panel as a replay of a log.
    """

    def __init__(self, stream: TextIO | None = None, plain: bool | None = None,
                 console: Console | None = None, keep: bool = False, replay: bool = False) -> None:
        self.stream = stream or sys.stdout
        self.console = console or Console(file=self.stream)
        self.plain = (not self.console.is_terminal) if plain is None else plain
        self.keep = keep
        self.replay = replay
        self.state = DashboardState()
        self._live: Live | None = None
        self._last_draw = 0.0
        self._next_plain_ms = 0
        self._plain_at = ("", 0)

    def __enter__(self) -> Dashboard:
        if not self.plain:
            self._live = Live(render(self.state, self.replay), console=self.console, auto_refresh=False,
                              transient=not self.keep)
            self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.update(render(self.state, self.replay), refresh=True)
            self._live.__exit__(None, None, None)
            self._live = None

    def apply(self, record: Record) -> None:
        """Take one record (a :class:`host.logs.writer.SessionLog` subscriber)."""
        state = self.state
        state.apply(record)
        if self.plain:
            if record["rec"] == "pose":
                where = (state.phase, state.start)
                if where != self._plain_at:
                    self._plain_at, self._next_plain_ms = where, 0
                if state.robot_ms >= self._next_plain_ms:
                    self._next_plain_ms = state.robot_ms + int(PLAIN_EVERY_SIM_S * 1000)
                    print(plain_line(state), file=self.stream, flush=True)
            return
        now = time.monotonic()
        if self._live is not None and now - self._last_draw >= REDRAW_S:
            self._last_draw = now
            self._live.update(render(state, self.replay), refresh=True)
