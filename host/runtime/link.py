"""The host's end of the framed serial link: send messages, receive them, count all.

Every received message is handed to the listeners as it arrives (events, telemetry,
HOME, an unasked HELLO); a caller waiting for a particular reply gets it from
:meth:`Link.wait_for`.  :meth:`Link.request` and :meth:`Link.command` add the bounded
retry of the protocol: the same message is sent again until its reply comes, for at
most ``(retries + 1) * reply_timeout`` of waiting, then a LinkError says in one
sentence what failed.

How long each try waits depends on what the link knows of the line.  The first try
of a message waits ``reply_timeout``, so on a clean line every try is as it always
was.  Signs of loss are damaged frames the decoder drops, gaps in the firmware's
``seq``, a reply that only a resend got, and a try that went unanswered.  After one
of them (for ``NOISY_HOLD_S``, or for the rest of the message's tries) a message is
sent again as soon as a damaged frame arrives instead of its reply, and otherwise
after an adaptive timeout: the smoothed round-trip time plus four deviations, as TCP
estimates it, at least ``min_fast_timeout`` (``COMMAND_MIN_TIMEOUT`` for commands).
So a noisy line costs milliseconds a lost frame instead of half a second, and a
silent firmware is still given up on after the same time.  Resending is always safe:
the firmware answers a repeated SENSORS with the same DRIVE and every command is
idempotent (docs/protocol.md).
"""

from __future__ import annotations

from typing import TypeVar

import dataclasses
import time
from collections.abc import Callable, Iterable

from protocol import Ack, Frame, FrameDecoder, Message, MessageError, MsgType, Nack, NackCode, encode_frame, \
    encode_payload

from host.errors import LinkError, NackError
from host.runtime.transports import Port

Listener = Callable[[Message], None]
#: Sees every frame: ("tx" | "rx", the frame, its message or None if it did not decode).
FrameTap = Callable[[str, Frame, Message | None], None]

#: How long after the last sign of loss the link counts the line as lossy, seconds.
NOISY_HOLD_S = 10.0
#: Shortest wait before a resend on a lossy line, seconds.
MIN_FAST_TIMEOUT = 0.005
#: Shortest wait before a command is resent on a lossy line, seconds.
COMMAND_MIN_TIMEOUT = 0.15
#: Hard cap on the tries of one message, whatever the timing.
MAX_TRIES = 1000
#: A jump of the firmware's seq by more than this is a restart or a reordering, not loss.
MAX_SEQ_GAP = 127


#: A message type a reply is asked for.
M = TypeVar("M", bound=Message)


@dataclasses.dataclass(slots=True)  # one per tick: no frozen __init__'s setattr calls
class Pending:
    """A request whose first try is on the wire and whose reply is not yet awaited
    (:meth:`Link.send_request`): several links can each have one out at once."""

    msg: Message
    match: Callable[[Message], bool]
    sent: float  # time.monotonic() of the first try


@dataclasses.dataclass
class LinkStats:
    frames_tx: int = 0
    frames_rx: int = 0
    bytes_tx: int = 0
    bytes_rx: int = 0
    crc_errors: int = 0
    dropped_frames: int = 0
    bad_messages: int = 0  # frames that checked but did not decode as their type
    retries: int = 0
    timeouts: int = 0
    rx_lost: int = 0  # frames the firmware numbered that never arrived intact (gaps in its seq)

    def as_json(self) -> dict[str, int]:
        return dataclasses.asdict(self)

    @classmethod
    def total(cls, stats: Iterable[LinkStats]) -> LinkStats:
        """The counters of several links added up (a run whose starts had robots of their own)."""
        out = cls()
        for one in stats:
            for field in dataclasses.fields(cls):
                setattr(out, field.name, getattr(out, field.name) + getattr(one, field.name))
        return out


class Link:
    """Framed messages over a port.  ``pump`` runs an in-process peer between reads."""

    def __init__(
        self,
        port: Port,
        pump: Callable[[], object] | None = None,
        reply_timeout: float = 0.5,
        retries: int = 3,
        min_fast_timeout: float = MIN_FAST_TIMEOUT,
    ) -> None:
        self.port = port
        self.pump = pump
        self.reply_timeout = reply_timeout
        self.retries = retries
        self.min_fast_timeout = min_fast_timeout
        self.decoder = FrameDecoder()
        self.seq = 0
        self.listeners: list[Listener] = []
        self.taps: list[FrameTap] = []
        self._stats = LinkStats()
        self._pending: list[Message] = []
        self._rx_seq_next: int | None = None
        self._losses = 0  # signs of loss seen: frames dropped, seq gaps, replies only to a resend
        self._lossy_until = -1.0
        self._srtt: float | None = None
        self._rttvar = 0.0

    @property
    def stats(self) -> LinkStats:
        d = self.decoder.stats
        self._stats.crc_errors = d.bad_crc
        self._stats.dropped_frames = d.dropped_frames
        return self._stats

    @property
    def losses(self) -> int:
        """How many signs of loss the link has seen; it only grows."""
        return self._losses

    @property
    def lossy(self) -> bool:
        """Whether the line lost a frame within the last NOISY_HOLD_S."""
        return time.monotonic() < self._lossy_until

    def fast_timeout(self) -> float:
        """The wait before a resend on a lossy line."""
        if self._srtt is None:
            return self.reply_timeout
        return min(self.reply_timeout, max(self.min_fast_timeout, self._srtt + 4.0 * self._rttvar))

    def _note_loss(self, n: int = 1) -> None:
        self._losses += n
        self._lossy_until = time.monotonic() + NOISY_HOLD_S

    def _sample_rtt(self, rtt: float) -> None:
        # RFC 6298's estimator; only replies to a first try are sampled (Karn).
        if self._srtt is None:
            self._srtt, self._rttvar = rtt, rtt / 2.0
        else:
            self._rttvar = 0.75 * self._rttvar + 0.25 * abs(self._srtt - rtt)
            self._srtt = 0.875 * self._srtt + 0.125 * rtt

    # --- sending ------------------------------------------------------------------

    def send(self, msg: Message) -> int:
        """Send one message; return the seq it went with."""
        seq = self.seq
        payload = encode_payload(msg)
        wire = encode_frame(msg.TYPE, seq, payload)
        self.seq = (seq + 1) & 0xFF
        for tap in self.taps:
            tap("tx", Frame(msg.TYPE, seq, payload), msg)
        self.port.write(wire)
        self._stats.frames_tx += 1
        self._stats.bytes_tx += len(wire)
        return seq

    # --- receiving ----------------------------------------------------------------

    def poll(self, wait: bool) -> bool:
        """Read what has arrived (waiting up to the port timeout if ``wait``)."""
        if self.pump is not None:
            self.pump()
        data = self.port.read_available(wait and self.pump is None)
        if not data:
            return False
        self._stats.bytes_rx += len(data)
        dropped = self.decoder.stats.dropped_frames
        for frame in self.decoder.feed(data):
            self._follow_seq(frame)
            try:
                msg = frame.message()
            except MessageError:
                self._stats.bad_messages += 1
                for tap in self.taps:
                    tap("rx", frame, None)
                continue
            for tap in self.taps:
                tap("rx", frame, msg)
            self._stats.frames_rx += 1
            self._pending.append(msg)
            for listener in self.listeners:
                listener(msg)
        if self.decoder.stats.dropped_frames != dropped:
            self._note_loss(self.decoder.stats.dropped_frames - dropped)
        return True

    def _follow_seq(self, frame: Frame) -> None:
        expected, self._rx_seq_next = self._rx_seq_next, (frame.seq + 1) & 0xFF
        if expected is None or frame.type == MsgType.HELLO:
            return  # a boot numbers its frames from scratch
        gap = (frame.seq - expected) & 0xFF
        if 0 < gap <= MAX_SEQ_GAP:
            self._stats.rx_lost += gap
            self._note_loss(gap)

    def _take(self, match: Callable[[Message], bool]) -> Message | None:
        """The first pending message ``match`` accepts (and drop those before it), else
        None with the pending list emptied: listeners have seen them all."""
        pending = self._pending
        for i, msg in enumerate(pending):
            if match(msg):
                del pending[: i + 1]
                return msg
        pending.clear()
        return None

    def _await(self, match: Callable[[Message], bool], timeout: float, on_loss: bool,
               losses: int | None = None) -> tuple[Message | None, str]:
        """Wait for a message ``match`` accepts: (it, "reply"), or (None, "timeout"), or,
        with ``on_loss``, (None, "loss") as soon as a sign of loss arrives instead, or
        has arrived since the count of signs was ``losses`` (default: now)."""
        deadline = time.monotonic() + timeout
        if losses is None:
            losses = self._losses
        while True:
            msg = self._take(match)
            if msg is not None:
                return msg, "reply"
            if on_loss and self._losses != losses:
                return None, "loss"
            # The deadline is checked even while bytes keep coming: a port that streams
            # something else must not keep the host waiting forever.
            if time.monotonic() >= deadline:
                return None, "timeout"
            if not self.poll(wait=True) and self.pump is not None:
                # In process, a peer that answered nothing to a pump never will.
                return None, "timeout"

    def wait_for(self, match: Callable[[Message], bool], timeout: float) -> Message | None:
        """The first message arriving that ``match`` accepts, or None after ``timeout``."""
        return self._await(match, timeout, on_loss=False)[0]

    def drain(self) -> None:
        """Deliver whatever has arrived to the listeners, waiting for nothing."""
        while self.poll(wait=False):
            pass
        self._pending.clear()

    # --- request / reply ------------------------------------------------------------

    def request(self, msg: Message, match: Callable[[Message], bool], what: str, detail: str = "") -> Message:
        """Send ``msg`` and wait for the reply ``match`` accepts, with bounded retries.

        ``what`` names the reply and ``detail`` what it is for, in the sentence of the
        LinkError when the firmware stays silent ("no DRIVE from the firmware for
        t_ms=1230 after 4 tries of 0.5 s each ...")."""
        return self.finish_request(self.send_request(msg, match), what, detail)

    def send_request(self, msg: Message, match: Callable[[Message], bool]) -> Pending:
        """The first try of :meth:`request`, sent now; :meth:`finish_request` waits for
        its reply (and resends as :meth:`request` does).  Between the two the caller may
        serve other links: a host driving several robots sends each its frame, then
        collects the replies, and the robots compute side by side."""
        sent = time.monotonic()
        self.send(msg)
        return Pending(msg, match, sent)

    def finish_request(self, pending: Pending, what: str, detail: str = "") -> Message:
        """The reply to a request begun with :meth:`send_request`; LinkError as for
        :meth:`request` when the firmware stays silent."""
        match = pending.match
        # The short path of every control tick: the reply is pending already or comes
        # with the next read.  Its round trip is sampled as the first try's would be.
        losses = self._losses
        reply = self._take(match)
        if reply is None and self.poll(wait=True):
            reply = self._take(match)
        if reply is not None:
            self._sample_rtt(time.monotonic() - pending.sent)
            return reply
        # Anything else waits as a request does, resends included; a sign of loss that
        # came with the short read (a damaged reply) still makes it resend at once.
        reply, tries, how = self._exchange(pending.msg, lambda _seq: match, self.fast_timeout(), pending.sent,
                                           losses)
        if reply is None:
            raise LinkError(f"no {what} from the firmware{detail} after {tries} tries {how} "
                            "(is it running and on this port?)")
        return reply

    def ask(self, msg: Message, reply: type[M], where: Callable[[M], bool] | None = None, detail: str = "") -> M:
        """Send ``msg`` and wait for a reply of type ``reply`` (that ``where`` accepts),
        with the retries of :meth:`request`: pymavlink's ``recv_match(type=...)``."""

        def match(m: Message) -> bool:
            return isinstance(m, reply) and (where is None or where(m))

        found = self.request(msg, match, reply.__name__.upper(), detail)
        assert isinstance(found, reply)
        return found

    def command(self, msg: Message) -> None:
        """Send a command answered by ACK/NACK; NackError on NACK, LinkError on silence.

        On a lossy line a command is resent no sooner than ``COMMAND_MIN_TIMEOUT``: on
        a real part some commands (a flash write) take that long to be answered."""
        sent: set[int] = set()
        kind = int(msg.TYPE)

        def match(m: Message) -> bool:
            return isinstance(m, (Ack, Nack)) and m.acked_type == kind and m.acked_seq in sent

        def matcher(seq: int) -> Callable[[Message], bool]:
            sent.add(seq)  # an ACK of any copy sent answers the command
            return match

        reply, tries, how = self._exchange(msg, matcher, max(self.fast_timeout(), COMMAND_MIN_TIMEOUT))
        if reply is None:
            raise LinkError(f"no ACK for {msg.TYPE.name} after {tries} tries {how}")
        if isinstance(reply, Nack):
            try:
                name = NackCode(reply.code).name
            except ValueError:
                name = f"code {reply.code}"
            raise NackError(f"firmware refused {msg.TYPE.name}: NACK {reply.code} ({name})", reply.code)

    def _exchange(self, msg: Message, matcher: Callable[[int], Callable[[Message], bool]],
                  lossy_timeout: float, first_sent: float | None = None,
                  first_losses: int | None = None) -> tuple[Message | None, int, str]:
        """Send ``msg`` until a reply matches or the budget is spent: (reply or None,
        tries, how they went, for the sentence of a give-up).  ``matcher(seq)`` gives
        the match for the copy about to go out with ``seq``.  With ``first_sent`` the
        first try went out then (:meth:`send_request`) and is only awaited here, a sign
        of loss since the count was ``first_losses`` ending its wait."""
        budget = (self.retries + 1) * self.reply_timeout
        spent = 0.0
        tries = 0
        uniform = True  # every try waited the full reply_timeout
        start = time.monotonic()
        while True:
            if tries:
                self._stats.retries += 1
            tries += 1
            # The first try is patient unless the line is known to lose frames; once a try
            # has gone unanswered, the silence is itself a sign of loss (or of a dead peer,
            # which the budget settles).
            patient = tries == 1 and not self.lossy
            timeout = self.reply_timeout if patient else min(lossy_timeout, self.reply_timeout)
            if budget - spent < timeout - 1e-9:
                timeout = budget - spent  # the last try ends with the budget
            uniform = uniform and timeout == self.reply_timeout
            if first_sent is not None and tries == 1:
                # Awaited from now, the whole timeout: the time since it went out was the
                # caller's (other robots served), not silence of this one.
                match, sent = matcher(-1), first_sent  # (-1: that copy's seq is not needed)
            else:
                match = matcher(self.seq)
                sent = time.monotonic()
                self.send(msg)
            reply, why = self._await(match, timeout, on_loss=True, losses=first_losses if tries == 1 else None)
            if reply is not None:
                if tries == 1:
                    self._sample_rtt(time.monotonic() - sent)
                else:
                    self._note_loss()  # the first try was lost: only a resend was answered
                return reply, tries, ""
            if why == "timeout":
                self._stats.timeouts += 1
                spent += timeout
            else:
                uniform = False  # a damaged frame came instead of the reply: resent at once
                spent += time.monotonic() - sent
            if spent >= budget - 1e-9 or tries >= MAX_TRIES:
                if uniform:
                    return None, tries, f"of {self.reply_timeout:g} s each"
                return None, tries, f"in {time.monotonic() - start:.1f} s"
