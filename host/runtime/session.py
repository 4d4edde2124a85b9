"""A session: the simulated robot and the firmware in lockstep over the link.

One control tick is one SENSORS frame (the sim's ADC readings, stamped with sim
time) and the one DRIVE it is answered by; the DRIVE's PWM steps the world.  A HOME
from the firmware (rule 5) puts the robot back at the track's home pose and is
answered by HOMED.  A lost DRIVE is asked for again with the same ``t_ms``, which
the firmware treats as a repeat of the tick, not a new one.

A firmware that reboots in the middle of a session (its unasked HELLO, or a DRIVE
that says it is idle when it should be learning or working) is brought back: the
session checks that it runs the same config, restores the knowledge base it last
read from it when it follows one (:meth:`Session.follow_kb`), sets the mode it had
and sends the pending tick again.  Each recovery is recorded in ``reboots``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from protocol import (
    Drive,
    Event,
    EventKind,
    Hello,
    HelloReq,
    Home,
    Homed,
    KbClear,
    KbItems,
    KbRead,
    KbTable,
    KbWrite,
    Message,
    Mode,
    MsgType,
    Nack,
    NackCode,
    Sensors,
    SetMode,
    Sign,
    Source,
    StatusReq,
    Teach,
    Telemetry,
)
from protocol.limits import MAX_KB_ITEMS
from sim import LineWorld, Observation, Track

from host.errors import LinkError
from host.runtime.link import Link, Pending

TickHook = Callable[["Session", Observation, Drive], None]

#: Recoveries allowed within one tick before the session gives up on the firmware.
MAX_RECOVERIES_PER_TICK = 3
#: Event kinds after which the firmware's tables may differ from the session's copy.
_KB_EVENTS = frozenset({EventKind.EXAMPLE, EventKind.HYPOTHESIS, EventKind.RETRACTED, EventKind.REVISED})
_LEARNING = (Mode.LEARN_RL, Mode.LEARN_TEACHER)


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
    reboots: int = 0  # firmware reboots noticed and recovered from
    rules: dict[int, int] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class KbSnapshot:
    """A copy of the firmware's four tables, as read over the link."""

    examples_pos: tuple[int, ...] = ()
    examples_neg: tuple[int, ...] = ()
    hypotheses_pos: tuple[int, ...] = ()
    hypotheses_neg: tuple[int, ...] = ()

    def tables(self) -> tuple[tuple[int, ...], ...]:
        """The four tables in KbTable order."""
        return (self.examples_pos, self.examples_neg, self.hypotheses_pos, self.hypotheses_neg)


@dataclasses.dataclass(slots=True)  # one per tick: no frozen __init__'s setattr calls
class PendingTick:
    """A tick whose frame is sent and whose DRIVE is not yet awaited (Session.begin_tick)."""

    obs: Observation
    msg: Message
    match: Callable[[Message], bool]
    request: Pending


@dataclasses.dataclass(frozen=True)
class Reboot:
    """One firmware reboot the session noticed and recovered from."""

    t_ms: int  # robot time of the tick during which it was noticed
    sign: str  # "hello" (its unasked HELLO), "idle" (a DRIVE or NACK of an idle robot), "status"
    kb: str  # "restored", "restored, differs" (the firmware's closure made more of it), "not followed"

    def as_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def read_table(link: Link, table: KbTable) -> tuple[int, ...]:
    """One of the firmware's tables, paged with KB_READ until KB_ITEMS says it is all."""
    words: list[int] = []
    while True:
        index = len(words)
        reply = link.ask(KbRead(table, index, MAX_KB_ITEMS), KbItems,
                         lambda m: m.table == table and m.index == index)
        words.extend(reply.words)
        if len(words) >= reply.total or not reply.words:
            return tuple(words)


def read_kb(link: Link) -> KbSnapshot:
    """The firmware's four tables."""
    return KbSnapshot(*(read_table(link, t) for t in KbTable))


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
        #: The mode last set through :meth:`set_mode`; a rebooted firmware gets it back.
        self.mode: int | None = None
        #: The config the session runs (HELLO's config_crc); a reboot into another is an error.
        self.config_crc: int | None = None
        #: The firmware's knowledge base as last read, when followed (see follow_kb).
        self.kb: KbSnapshot | None = None
        self.reboots: list[Reboot] = []
        self._reboot_sign: str | None = None
        self._kb_changed = False
        self._loss_mark = link.losses
        link.listeners.append(self._on_message)

    def close(self) -> None:
        if self._on_message in self.link.listeners:
            self.link.listeners.remove(self._on_message)

    # --- what the firmware says on its own ------------------------------------------

    def _on_message(self, msg: Message) -> None:
        if type(msg) is Drive:
            return  # most frames: taken as the tick's reply, nothing to note here
        if isinstance(msg, Event):
            self.events.append(msg)
            c = self.counters
            if msg.kind in _KB_EVENTS:
                self._kb_changed = True
            if msg.kind == EventKind.EXAMPLE:
                if msg.sign == Sign.POS:
                    c.examples_pos += 1
                else:
                    c.examples_neg += 1
                c.rules[msg.rule] = c.rules.get(msg.rule, 0) + 1
            elif msg.kind == EventKind.REVISED:
                # The stored examples, as the firmware's tables hold them: the new verdict's
                # EXAMPLE follows and counts on the other side.
                if msg.sign == Sign.POS:
                    c.examples_pos -= 1
                else:
                    c.examples_neg -= 1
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
            # Every HELLO the session did not ask for is a boot: sent unasked at power-on.
            self._reboot_sign = "hello"

    # --- commands ---------------------------------------------------------------------

    def set_mode(self, mode: Mode) -> None:
        self.link.command(SetMode(mode))
        self.mode = int(mode)

    def follow_kb(self, kb: KbSnapshot) -> None:
        """Keep a copy of the firmware's knowledge base, ``kb`` now, re-read after every
        tick that may have changed it, and write it back into a firmware that rebooted."""
        self.kb = kb
        self._kb_changed = False
        self._loss_mark = self.link.losses

    def tick(self, obs: Observation, teach_action: int | None = None) -> Drive:
        """One lockstep control tick; HOME is handled before returning."""
        return self.finish_tick(self.begin_tick(obs, teach_action))

    def begin_tick(self, obs: Observation, teach_action: int | None = None) -> PendingTick:
        """The first half of :meth:`tick`: the SENSORS (or TEACH) of ``obs`` sent, its
        DRIVE not yet awaited.  :meth:`finish_tick` does the rest; in between the host
        may serve other robots (each session has at most one tick begun)."""
        t_ms = obs.t_ms
        teaching = teach_action is not None
        msg: Message = Teach(t_ms, obs.adc, teach_action) if teaching else Sensors(t_ms, obs.adc)  # type: ignore[arg-type]

        def match(m: Message) -> bool:
            if isinstance(m, Drive):
                return m.t_ms == t_ms
            # A boot, or a robot that has forgotten it is being taught, ends the wait at once.
            return isinstance(m, Hello) or (teaching and isinstance(m, Nack) and m.acked_type == MsgType.TEACH
                                            and m.code == NackCode.BAD_STATE)

        if self._reboot_sign is not None:
            self._recover(t_ms)
        return PendingTick(obs, msg, match, self.link.send_request(msg, match))

    def finish_tick(self, pending: PendingTick) -> Drive:
        """The second half of :meth:`tick`: its DRIVE awaited (resent as a request is),
        a reboot recovered from, HOME handled."""
        obs, msg, match = pending.obs, pending.msg, pending.match
        t_ms = obs.t_ms
        detail = f" for t_ms={t_ms}"
        reply = self.link.finish_request(pending.request, "DRIVE", detail)
        for _ in range(MAX_RECOVERIES_PER_TICK):
            if self._answered(reply):
                break
            if self._reboot_sign is None:
                self._reboot_sign = "idle"
            self._recover(t_ms)
            reply = self.link.request(msg, match, "DRIVE", detail)
        else:
            if not self._answered(reply):
                raise LinkError(f"the firmware rebooted {MAX_RECOVERIES_PER_TICK + 1} times during the tick at "
                                f"t_ms={t_ms}; gave up on it")
        assert isinstance(reply, Drive)
        if reply.source == Source.WAITING_HOME:
            self.home_requested = True  # rule 5 even when the HOME frame itself was lost
        self.counters.ticks += 1
        self.last_drive = reply
        if self.on_tick is not None:
            self.on_tick(self, obs, reply)
        if self.home_requested:
            self.go_home(t_ms)
        self._follow(t_ms)
        return reply

    def _answered(self, reply: Message) -> bool:
        """Whether ``reply`` is the tick's DRIVE from the robot of this session: no reboot
        seen, the mode it was given still kept."""
        return isinstance(reply, Drive) and self._reboot_sign is None and not self._forgot_mode(reply)

    def _forgot_mode(self, drive: Drive) -> bool:
        """A DRIVE from an idle robot in a session that has it learning or working."""
        return drive.source == Source.IDLE and self.mode in (Mode.LEARN_RL, Mode.WORK)

    def go_home(self, t_ms: int) -> None:
        """Rule 5: put the robot back at the track's home pose and say HOMED."""
        self.home_requested = False
        self.counters.homes += 1
        self.world.teleport(self.track.home)
        self.link.command(Homed(t_ms))
        self.last_drive = None

    def status(self) -> Telemetry:
        reply = self.link.ask(StatusReq(), Telemetry)
        return reply

    def read_table(self, table: KbTable) -> tuple[int, ...]:
        return read_table(self.link, table)

    def read_kb(self) -> KbSnapshot:
        return read_kb(self.link)

    # --- the knowledge-base copy and reboots --------------------------------------------

    def _follow(self, t_ms: int) -> None:
        """Re-read the knowledge base when this tick may have changed it: an event said
        so, or the line lost a frame that may have been such an event."""
        if self.kb is None or self._reboot_sign is not None:
            return
        lost = self.mode in _LEARNING and self.link.losses != self._loss_mark
        if not (self._kb_changed or lost):
            return
        kb = self.read_kb()
        status = self.status()
        counts = tuple(len(t) for t in kb.tables())
        told = (status.examples_pos, status.examples_neg, status.hypotheses_pos, status.hypotheses_neg)
        if self._reboot_sign is not None or status.mode != self.mode or status.t_ms != t_ms or counts != told:
            # This is not the robot of the last tick: keep the copy from before the reboot.
            self._reboot_sign = self._reboot_sign or "status"
            return
        self.kb = kb
        self._kb_changed = False
        self._loss_mark = self.link.losses

    def _recover(self, t_ms: int) -> None:
        """Bring a firmware that rebooted back to where the session had it."""
        sign = self._reboot_sign or "hello"
        reply = self.link.ask(HelloReq(), Hello, detail=f" for t_ms={t_ms} (it had rebooted)")
        self._reboot_sign = None  # that HELLO was asked for
        if self.config_crc is not None and reply.config_crc != self.config_crc:
            raise LinkError(
                f"the firmware rebooted at t_ms={t_ms} into config 0x{reply.config_crc:08X}, "
                f"not the session's 0x{self.config_crc:08X}"
            )
        # Changes to the knowledge base are refused while learning; a boot may start in any mode.
        self.link.command(SetMode(Mode.IDLE))
        kb_state = "not followed"
        if self.kb is not None:
            kb_state = self._restore_kb(self.kb)
        if self.mode is not None:
            self.link.command(SetMode(self.mode))
        self.home_requested = False
        self.last_drive = None
        self.counters.reboots += 1
        self.reboots.append(Reboot(t_ms, sign, kb_state))
        self._loss_mark = self.link.losses

    def _restore_kb(self, kb: KbSnapshot) -> str:
        """Write ``kb`` into the firmware, hypotheses first so that the closure run for
        each example finds them already in place and the order is kept."""
        self.link.command(KbClear())
        given = kb.tables()
        for table in (KbTable.POS_HYPOTHESES, KbTable.NEG_HYPOTHESES, KbTable.POS_EXAMPLES, KbTable.NEG_EXAMPLES):
            words = given[table]
            for start in range(0, len(words), MAX_KB_ITEMS):
                self.link.command(KbWrite(table, words[start : start + MAX_KB_ITEMS]))
        got = self.read_kb()
        self._kb_changed = False
        if got == kb:
            return "restored"
        self.kb = got
        return "restored, differs"
