"""A session: the simulated robot and the firmware in lockstep over the link.

One control tick is one SENSORS frame (the sim's ADC readings, stamped with sim
time) and the one DRIVE it is answered by; the DRIVE's PWM steps the world.  A HOME
from the firmware (rule 5) puts the robot back at the track's home pose and is
answered by HOMED.  A lost DRIVE is asked for again with the same ``t_ms``, which
the firmware treats as a repeat of the tick, not a new one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from protocol import (
    Drive,
    Event,
    EventKind,
    Hello,
    Home,
    Homed,
    KbItems,
    KbRead,
    KbTable,
    Message,
    Mode,
    Sensors,
    SetMode,
    Sign,
    StatusReq,
    Teach,
    Telemetry,
)
from protocol.limits import MAX_KB_ITEMS
from sim import LineWorld, Observation, Track

from .link import Link

TickHook = Callable[["Session", Observation, Drive], None]


@dataclasses.dataclass
class SessionCounters:
    ticks: int = 0
    homes: int = 0
    examples_pos: int = 0
    examples_neg: int = 0
    duplicates: int = 0
    hypotheses_pos: int = 0
    hypotheses_neg: int = 0
    table_full: int = 0
    reboots: int = 0
    rules: dict[int, int] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class KnowledgeBase:
    """A copy of the firmware's four tables, as read over the link."""

    examples_pos: tuple[int, ...] = ()
    examples_neg: tuple[int, ...] = ()
    hypotheses_pos: tuple[int, ...] = ()
    hypotheses_neg: tuple[int, ...] = ()


class Session:
    def __init__(self, link: Link, world: LineWorld, track: Track) -> None:
        self.link = link
        self.world = world
        self.track = track
        self.counters = SessionCounters()
        self.events: list[Event] = []
        self.telemetry: Telemetry | None = None
        self.home_requested = False
        self.on_tick: TickHook | None = None
        self.last_drive: Drive | None = None
        link.listeners.append(self._on_message)

    def close(self) -> None:
        if self._on_message in self.link.listeners:
            self.link.listeners.remove(self._on_message)

    # --- what the firmware says on its own ------------------------------------------

    def _on_message(self, msg: Message) -> None:
        if isinstance(msg, Event):
            self.events.append(msg)
            c = self.counters
            if msg.kind == EventKind.EXAMPLE:
                if msg.sign == Sign.POS:
                    c.examples_pos += 1
                else:
                    c.examples_neg += 1
                c.rules[msg.rule] = c.rules.get(msg.rule, 0) + 1
            elif msg.kind == EventKind.DUPLICATE:
                c.duplicates += 1
                c.rules[msg.rule] = c.rules.get(msg.rule, 0) + 1
            elif msg.kind == EventKind.HYPOTHESIS:
                if msg.sign == Sign.POS:
                    c.hypotheses_pos += 1
                else:
                    c.hypotheses_neg += 1
            elif msg.kind == EventKind.TABLE_FULL:
                c.table_full += 1
        elif isinstance(msg, Home):
            self.home_requested = True
        elif isinstance(msg, Telemetry):
            self.telemetry = msg
        elif isinstance(msg, Hello):
            self.counters.reboots += 1

    # --- commands ---------------------------------------------------------------------

    def set_mode(self, mode: Mode) -> None:
        self.link.command(SetMode(mode))

    def tick(self, obs: Observation, teach_action: int | None = None) -> Drive:
        """One lockstep control tick; HOME is handled before returning."""
        t_ms = obs.t_ms
        msg: Message = Sensors(t_ms, obs.adc) if teach_action is None else Teach(t_ms, obs.adc, teach_action)
        reply = self.link.request(msg, lambda m: isinstance(m, Drive) and m.t_ms == t_ms, "DRIVE")
        assert isinstance(reply, Drive)
        self.counters.ticks += 1
        self.last_drive = reply
        if self.on_tick is not None:
            self.on_tick(self, obs, reply)
        if self.home_requested:
            self.go_home(t_ms)
        return reply

    def go_home(self, t_ms: int) -> None:
        """Rule 5: put the robot back at the track's home pose and say HOMED."""
        self.home_requested = False
        self.counters.homes += 1
        self.world.teleport(self.track.home)
        self.link.command(Homed(t_ms))
        self.last_drive = None

    def status(self) -> Telemetry:
        reply = self.link.request(StatusReq(), lambda m: isinstance(m, Telemetry), "TELEMETRY")
        assert isinstance(reply, Telemetry)
        return reply

    def read_table(self, table: KbTable) -> tuple[int, ...]:
        words: list[int] = []
        while True:
            index = len(words)
            reply = self.link.request(
                KbRead(table, index, MAX_KB_ITEMS),
                lambda m: isinstance(m, KbItems) and m.table == table and m.index == index,
                "KB_ITEMS",
            )
            assert isinstance(reply, KbItems)
            words.extend(reply.words)
            if len(words) >= reply.total or not reply.words:
                return tuple(words)

    def read_kb(self) -> KnowledgeBase:
        return KnowledgeBase(*(self.read_table(t) for t in KbTable))
