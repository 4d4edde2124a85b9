"""Fixed numbers of wire protocol version 1 (DESIGN section 3).

Everything that sizes a buffer on either side of the link is named here once.
"""

from __future__ import annotations

from . import cobs

PROTO_VERSION = 1

#: A frame body is ``type u8 | seq u8 | payload | crc u16``.
BODY_HEADER_SIZE = 2
BODY_CRC_SIZE = 2
MIN_BODY_SIZE = BODY_HEADER_SIZE + BODY_CRC_SIZE  # 4: an empty payload
MAX_BODY_SIZE = 255
MAX_PAYLOAD_SIZE = MAX_BODY_SIZE - MIN_BODY_SIZE  # 251

#: COBS-encoded body without its 0x00 delimiter, worst case.
MAX_ENCODED_SIZE = cobs.encoded_size(MAX_BODY_SIZE)  # 257
#: On the wire, with the delimiter.
MAX_WIRE_FRAME_SIZE = MAX_ENCODED_SIZE + 1

#: CFG_DATA carries 1..200 bytes of image.
MAX_CFG_CHUNK = 200
#: CFG_READ asks for at most this many bytes (a u8 length).
MAX_CFG_READ = 200
#: KB_ITEMS carries at most this many 16-bit words per frame.
MAX_KB_ITEMS = 64

ADC_MAX = 1023
PWM_MAX = 255

#: The link of DESIGN section 2: 115200 baud, 8N1 = 10 bits a byte.
DEFAULT_BAUD = 115200
BITS_PER_BYTE_8N1 = 10
