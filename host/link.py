"""The host's end of the framed serial link: send messages, receive them, count all.

Every received message is handed to the listeners as it arrives (events, telemetry,
HOME, an unasked HELLO); a caller waiting for a particular reply gets it from
:meth:`Link.wait_for`.  :meth:`Link.request` and :meth:`Link.command` add the bounded
retry of the protocol: resend after ``reply_timeout``, give up after ``retries``
with a LinkError that says what failed.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

from protocol import Ack, Frame, FrameDecoder, Message, MessageError, Nack, NackCode, encode_frame, encode_payload

from .errors import LinkError, NackError
from .transports import Port

Listener = Callable[[Message], None]
#: Sees every frame: ("tx" | "rx", the frame, its message or None if it did not decode).
FrameTap = Callable[[str, Frame, Message | None], None]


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

    def as_json(self) -> dict[str, int]:
        return dataclasses.asdict(self)


class Link:
    """Framed messages over a port.  ``pump`` runs an in-process peer between reads."""

    def __init__(
        self,
        port: Port,
        pump: Callable[[], object] | None = None,
        reply_timeout: float = 0.5,
        retries: int = 3,
    ) -> None:
        self.port = port
        self.pump = pump
        self.reply_timeout = reply_timeout
        self.retries = retries
        self.decoder = FrameDecoder()
        self.seq = 0
        self.listeners: list[Listener] = []
        self.taps: list[FrameTap] = []
        self._stats = LinkStats()
        self._pending: list[Message] = []

    @property
    def stats(self) -> LinkStats:
        d = self.decoder.stats
        self._stats.crc_errors = d.bad_crc
        self._stats.dropped_frames = d.dropped_frames
        return self._stats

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
        for frame in self.decoder.feed(data):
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
        return True

    def wait_for(self, match: Callable[[Message], bool], timeout: float) -> Message | None:
        """The first message arriving that ``match`` accepts, or None after ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            pending = self._pending
            for i, msg in enumerate(pending):
                if match(msg):
                    del pending[: i + 1]
                    return msg
            pending.clear()
            if not self.poll(wait=True):
                if self.pump is not None or time.monotonic() >= deadline:
                    # In process, a peer that answered nothing to a pump never will.
                    return None

    def drain(self) -> None:
        """Deliver whatever has arrived to the listeners, waiting for nothing."""
        while self.poll(wait=False):
            pass
        self._pending.clear()

    # --- request / reply ------------------------------------------------------------

    def request(self, msg: Message, match: Callable[[Message], bool], what: str) -> Message:
        """Send ``msg`` and wait for the reply ``match`` accepts, with bounded retries."""
        for attempt in range(self.retries + 1):
            if attempt:
                self._stats.retries += 1
            self.send(msg)
            reply = self.wait_for(match, self.reply_timeout)
            if reply is not None:
                return reply
            self._stats.timeouts += 1
        raise LinkError(
            f"no {what} from the firmware after {self.retries + 1} tries of "
            f"{self.reply_timeout:g} s each (is it running and on this port?)"
        )

    def command(self, msg: Message) -> None:
        """Send a command answered by ACK/NACK; NackError on NACK, LinkError on silence."""
        sent: set[int] = set()
        kind = int(msg.TYPE)

        def match(m: Message) -> bool:
            return isinstance(m, (Ack, Nack)) and m.acked_type == kind and m.acked_seq in sent

        for attempt in range(self.retries + 1):
            if attempt:
                self._stats.retries += 1
            sent.add(self.seq)
            self.send(msg)
            reply = self.wait_for(match, self.reply_timeout)
            if isinstance(reply, Nack):
                try:
                    name = NackCode(reply.code).name
                except ValueError:
                    name = f"code {reply.code}"
                raise NackError(f"firmware refused {msg.TYPE.name}: NACK {reply.code} ({name})", reply.code)
            if reply is not None:
                return
            self._stats.timeouts += 1
        raise LinkError(
            f"no ACK for {msg.TYPE.name} after {self.retries + 1} tries of {self.reply_timeout:g} s each"
        )
