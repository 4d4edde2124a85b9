"""The push decoder: ``feed(bytes) -> frames``, whatever the chunking.

It never raises on wire data.  Every byte it cannot use is counted, and every frame
it drops is counted by cause, then it resynchronises at the next 0x00.  Its buffers
are allocated once, so the firmware model can count them in its memory map.
"""

from __future__ import annotations

import dataclasses

from . import cobs
from .errors import FrameError
from .frame import Frame, parse_body
from .limits import MAX_ENCODED_SIZE


@dataclasses.dataclass
class DecoderStats:
    """Counters of the decoder; ``dropped_frames`` is the sum of the four causes."""

    frames: int = 0
    bytes_in: int = 0
    dropped_bytes: int = 0
    too_short: int = 0
    too_long: int = 0
    bad_cobs: int = 0
    bad_crc: int = 0

    @property
    def dropped_frames(self) -> int:
        return self.too_short + self.too_long + self.bad_cobs + self.bad_crc


class FrameDecoder:
    """Accumulates wire bytes and yields every frame whose COBS, length and CRC check."""

    #: Bytes of fixed buffer this decoder holds.  COBS is decoded in place: the
    #: decoding is never longer than the encoding and never overtakes the reading.
    BUFFER_BYTES = MAX_ENCODED_SIZE

    def __init__(self) -> None:
        self._buf = bytearray(MAX_ENCODED_SIZE)
        self._len = 0
        self._overflow_bytes = 0  # > 0 while discarding a frame too long for the buffer
        self.stats = DecoderStats()

    def reset(self) -> None:
        """Forget a partial frame (e.g. after a reboot of the other side)."""
        self._len = 0
        self._overflow_bytes = 0

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        """Consume ``data``; return the frames completed by it, in order."""
        if isinstance(data, memoryview):
            data = data.tobytes()
        frames: list[Frame] = []
        self.stats.bytes_in += len(data)
        start = 0
        n = len(data)
        while start < n:
            zero = data.find(0, start)
            if zero < 0:
                self._append(data, start, n)
                break
            if self._len or self._overflow_bytes or not 0 < zero - start <= MAX_ENCODED_SIZE:
                self._append(data, start, zero)
                frame = self._finish()
            else:
                frame = self._whole(data, start, zero)
            if frame is not None:
                frames.append(frame)
            start = zero + 1
        return frames

    def _whole(self, data: bytes | bytearray, start: int, end: int) -> Frame | None:
        """A frame that arrived whole within one chunk (``data[start:end]``, its
        delimiter at ``end``): decoded straight from the chunk, with the checks and
        counters of :meth:`_finish`.  In lockstep every frame arrives so; the buffer
        holds a frame only while its bytes are split across reads."""
        # The body is the chunk without its first code byte, each later code byte read
        # as the zero it stands for: one copy, then a write per block.
        body = bytearray(data[start + 1 : end])
        i = start
        while True:
            code = data[i]  # never 0: the chunk is cut at the zeros
            if code == 0xFF:
                # A block of 254 non-zero bytes, with no zero after it: the general path.
                self._append(data, start, end)
                return self._finish()
            i += code
            if i >= end:
                break
            body[i - start - 1] = 0
        if i > end:
            self._drop("bad_cobs", end - start)  # the last block runs past the delimiter
            return None
        try:
            frame = parse_body(body)
        except FrameError as exc:
            self._drop(exc.cause or "bad_cobs", end - start)
            return None
        self.stats.frames += 1
        return frame

    def _append(self, data: bytes | bytearray, start: int, end: int) -> None:
        count = end - start
        if count <= 0:
            return
        if self._overflow_bytes or count > MAX_ENCODED_SIZE - self._len:
            # Longer than any valid frame: keep nothing more, count it at the delimiter.
            self._overflow_bytes += self._len + count
            self._len = 0
            return
        self._buf[self._len : self._len + count] = data[start:end]
        self._len += count

    def _drop(self, cause: str, wire_bytes: int) -> None:
        setattr(self.stats, cause, getattr(self.stats, cause) + 1)
        self.stats.dropped_bytes += wire_bytes + 1  # the delimiter goes with the frame

    def _finish(self) -> Frame | None:
        n, self._len = self._len, 0
        if self._overflow_bytes:
            self._drop("too_long", self._overflow_bytes)
            self._overflow_bytes = 0
            return None
        if n == 0:
            return None  # a lone delimiter: an idle line or a sender's resync, not an error
        try:
            size = cobs.decode_into(self._buf, n, self._buf)
            frame = parse_body(memoryview(self._buf)[:size])
        except FrameError as exc:
            self._drop(exc.cause or "bad_cobs", n)
            return None
        self.stats.frames += 1
        return frame
