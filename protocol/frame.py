"""Frames: the body layout of DESIGN section 3 and its wire form.

=========  ======  =====================================================
offset     size    field
=========  ======  =====================================================
0          1       type (u8, see :class:`protocol.enums.MsgType`)
1          1       seq (u8, each side numbers its own frames, wrapping)
2          n       payload (0..251 bytes, the message's format)
2+n        2       crc: CRC-16/IBM-3740 of bytes 0..2+n-1, little-endian
=========  ======  =====================================================

On the wire a frame is ``COBS(body) 0x00``.
"""

from __future__ import annotations

import dataclasses

from . import cobs
from .crc import crc16
from .errors import FrameError
from .limits import MAX_BODY_SIZE, MIN_BODY_SIZE
from .messages import Message, decode_payload, encode_payload
from .records import quick_init


@quick_init
@dataclasses.dataclass(frozen=True, slots=True)
class Frame:
    """One checked frame body: its type, sequence number and raw payload."""

    type: int
    seq: int
    payload: bytes

    def message(self) -> Message:
        """Decode the payload (raises MessageError with its NACK code)."""
        return decode_payload(self.type, self.payload)


def build_body(type_code: int, seq: int, payload: bytes) -> bytes:
    """``type | seq | payload | crc`` with the length limits checked."""
    if not 0 <= type_code <= 0xFF or not 0 <= seq <= 0xFF:
        raise FrameError(f"type {type_code} and seq {seq} must both be 0..255")
    size = len(payload) + MIN_BODY_SIZE
    if size > MAX_BODY_SIZE:
        raise FrameError(f"frame body of {size} bytes; allowed {MIN_BODY_SIZE}..{MAX_BODY_SIZE}")
    head = bytes((type_code, seq)) + payload
    return head + crc16(head).to_bytes(2, "little")


def encode_frame(type_code: int, seq: int, payload: bytes = b"") -> bytes:
    """The wire bytes ``COBS(body) 0x00`` of one frame."""
    return cobs.encode(build_body(type_code, seq, payload)) + b"\x00"


def encode_message(msg: Message, seq: int) -> bytes:
    """The wire bytes of one message."""
    return encode_frame(msg.TYPE, seq, encode_payload(msg))


def parse_body(body: bytes | bytearray | memoryview) -> Frame:
    """Check a decoded body's length and CRC and split it into a Frame."""
    n = len(body)
    if n < MIN_BODY_SIZE:
        raise FrameError(f"frame body of {n} bytes is shorter than {MIN_BODY_SIZE}", "too_short")
    if n > MAX_BODY_SIZE:
        raise FrameError(f"frame body of {n} bytes is longer than {MAX_BODY_SIZE}", "too_long")
    want = body[n - 2] | (body[n - 1] << 8)
    if crc16(body[: n - 2]) != want:
        raise FrameError("frame CRC mismatch", "bad_crc")
    return Frame(body[0], body[1], bytes(body[2 : n - 2]))
