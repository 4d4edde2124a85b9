"""An independent CRC-16 for the protocol tests: the textbook bit-at-a-time loop, sharing
no code with ``protocol.crc``, so that a test holding the two against each other can fail."""

from __future__ import annotations


def ref_crc16(data: bytes) -> int:
    """CRC-16/IBM-3740 one bit at a time: poly 0x1021, init 0xFFFF, MSB first, xorout 0."""
    crc = 0xFFFF
    for byte in data:
        for i in range(7, -1, -1):
            feedback = ((crc >> 15) & 1) ^ ((byte >> i) & 1)
            crc = (crc << 1) & 0xFFFF
            if feedback:
                crc ^= 0x1021
    return crc
