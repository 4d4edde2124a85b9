"""Consistent Overhead Byte Stuffing: removes every 0x00 from a frame body so that
0x00 can delimit frames on the wire and a receiver can resynchronise at the next one.

Small enough to own: the framing decoder needs an in-place, allocation-free decode
over its fixed buffer, which no packaged COBS codec offers.
"""

from __future__ import annotations

from .errors import FrameError


def encoded_size(n: int) -> int:
    """Worst-case COBS size of an ``n``-byte body (without the 0x00 delimiter)."""
    return n + n // 254 + 1


#: Each code byte as a bytes object of its own (a block's code, for joining).
_CODE = tuple(bytes((i,)) for i in range(256))
#: Data shorter than this has no block of 254 non-zero bytes: one block per zero.
_SHORT = 254


def encode(data: bytes | bytearray) -> bytes:
    """COBS-encode ``data``; the result contains no 0x00.

    Canonical COBS, byte-identical to the examples of the COBS literature (Wikipedia)
    and to the common codecs (e.g. the ``cobs`` package): a run of 254 non-zero bytes
    gets code 0xFF and starts a new block, except at the very end of the data, where
    no empty trailing block follows (``01..FE`` encodes as ``FF 01..FE``, not
    ``FF 01..FE 01``).  The decoder accepts both forms.
    """
    if len(data) < _SHORT:
        # Every frame of the control tick: each run between zeros is one block, its code
        # its length + 1 (the split and join run in C; the same bytes as the loop below).
        out_short: list[bytes] = []
        for part in bytes(data).split(b"\x00"):
            out_short.append(_CODE[len(part) + 1])
            out_short.append(part)
        return b"".join(out_short)
    out = bytearray()
    start = 0
    n = len(data)
    while True:
        zero = data.find(0, start, start + 254)
        if zero < 0:
            end = min(start + 254, n)
            if end - start == 254:
                out.append(0xFF)
                out += data[start:end]
                start = end
                if start == n:
                    return bytes(out)
                continue
            out.append(end - start + 1)
            out += data[start:end]
            return bytes(out)
        out.append(zero - start + 1)
        out += data[start:zero]
        start = zero + 1


def decode_into(src: bytes | bytearray | memoryview, n: int, dst: bytearray) -> int:
    """Decode the first ``n`` bytes of ``src`` into ``dst``; return the decoded length.

    Raises FrameError on an invalid code byte (a zero, or a block running past the
    end) or when the result would not fit ``dst``.
    """
    i = 0
    out = 0
    cap = len(dst)
    while i < n:
        code = src[i]
        if code == 0:
            raise FrameError("COBS: zero code byte", "bad_cobs")
        end = i + code
        if end > n:
            raise FrameError("COBS: block runs past the end of the frame", "bad_cobs")
        length = code - 1
        if out + length > cap:
            raise FrameError("COBS: decoded frame larger than the buffer", "too_long")
        dst[out:out + length] = src[i + 1:end]
        out += length
        i = end
        if code < 0xFF and i < n:
            if out >= cap:
                raise FrameError("COBS: decoded frame larger than the buffer", "too_long")
            dst[out] = 0
            out += 1
    return out


def decode(data: bytes | bytearray) -> bytes:
    """COBS-decode one whole encoded frame (without its delimiter)."""
    dst = bytearray(len(data))
    n = decode_into(data, len(data), dst)
    return bytes(dst[:n])
