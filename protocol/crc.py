"""Checksums of the wire protocol.

CRC-16/IBM-3740 (also called CCITT-FALSE) guards each frame body; zlib's CRC-32 guards
config images and flash regions.  The CRC-16 runs on every frame in both directions,
so it is the standard library's C implementation (``binascii.crc_hqx`` is this very
CRC: poly 0x1021, no reflection, no final xor, with the init value passed in); the
table below is the portable definition an MCU would carry, kept to test against.
"""

from __future__ import annotations

import binascii
import zlib

CRC16_POLY = 0x1021
CRC16_INIT = 0xFFFF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ CRC16_POLY) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _make_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = CRC16_INIT) -> int:
    """CRC-16/IBM-3740 of ``data`` (check value 0x29B1 for b"123456789")."""
    return binascii.crc_hqx(data, crc)


def crc16_table_driven(data: bytes | bytearray | memoryview, crc: int = CRC16_INIT) -> int:
    """The same CRC, byte by byte with a 256-entry table, as firmware in C would do it."""
    table = _TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc


def crc32(data: bytes | bytearray | memoryview) -> int:
    """zlib CRC-32 (the one `zlib.crc32` computes), as an unsigned 32-bit int."""
    return zlib.crc32(data) & 0xFFFFFFFF
