"""Golden byte vectors of wire protocol version 1, written out by hand from DESIGN §3.

Nothing here is produced by the encoder under test: every payload is laid out field by
field (little-endian) in the table below, every COBS encoding was worked out by hand,
and the CRC-16 bytes were computed with the bit-by-bit CRC of this file.  The vectors
check themselves against that reference before they are used against ``protocol``.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    CfgRead,
    Drive,
    FrameDecoder,
    Hello,
    HelloReq,
    Home,
    Homed,
    Nack,
    Ping,
    Pong,
    Sensors,
    SetMode,
    Teach,
    cobs,
    crc16,
    crc32,
    decode_payload,
    encode_message,
    encode_payload,
)
from protocol.frame import build_body, parse_body
from crc_reference import ref_crc16

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=200)


# --- independent references -------------------------------------------------------


def ref_cobs_decode(enc: bytes) -> bytes:
    """Plain COBS decoding, used only to check the hand-written vectors."""
    out = bytearray()
    i = 0
    while i < len(enc):
        code = enc[i]
        assert code != 0 and i + code <= len(enc), "hand-written vector is not valid COBS"
        out += enc[i + 1 : i + code]
        i += code
        if code != 0xFF and i < len(enc):
            out.append(0)
    return bytes(out)


def h(text: str) -> bytes:
    return bytes.fromhex(text)


# --- checksums ----------------------------------------------------------------------


def test_reference_crc16_check_value():
    assert ref_crc16(b"123456789") == 0x29B1


def test_crc16_check_value():
    assert crc16(b"123456789") == 0x29B1


def test_crc16_known_values():
    assert crc16(b"") == 0xFFFF  # init, no reflection, xorout 0
    assert crc16(b"A") == 0xB915
    assert crc16(b"\x00") == 0xE1F0


def test_crc16_is_incremental():
    assert crc16(b"56789", crc16(b"1234")) == 0x29B1


@SETTINGS
@given(st.binary(max_size=300))
def test_crc16_matches_bitwise_reference(data):
    assert crc16(data) == ref_crc16(data)


@SETTINGS
@given(st.binary(max_size=300))
def test_crc16_residue_is_zero(data):
    # Non-reflected, xorout 0: appending the CRC big-endian leaves a remainder of 0.
    assert crc16(data + crc16(data).to_bytes(2, "big")) == 0


def test_crc32_check_value():
    assert crc32(b"123456789") == 0xCBF43926
    assert crc32(b"") == 0x00000000
    assert crc32(b"a") == 0xE8B7BE43


# --- COBS ---------------------------------------------------------------------------

RUN_01_FE = bytes(range(0x01, 0xFF))  # the 254 non-zero bytes 01..FE
assert len(RUN_01_FE) == 254

COBS_VECTORS = [
    # (raw, encoded without the 0x00 delimiter)
    ("empty", b"", h("01")),
    ("single zero", h("00"), h("01 01")),
    ("two zeros", h("00 00"), h("01 01 01")),
    ("zero, byte, zero", h("00 11 00"), h("01 02 11 01")),
    ("zero inside", h("11 22 00 33"), h("03 11 22 02 33")),
    ("no zero", h("11 22 33 44"), h("05 11 22 33 44")),
    ("trailing zeros", h("11 00 00 00"), h("02 11 01 01 01")),
    ("254 non-zero", RUN_01_FE, h("FF") + RUN_01_FE),
    ("zero then 254 non-zero", h("00") + RUN_01_FE, h("01 FF") + RUN_01_FE),
    ("255 non-zero", RUN_01_FE + h("FF"), h("FF") + RUN_01_FE + h("02 FF")),
    (
        "254 non-zero then zero",
        bytes(range(0x02, 0x100)) + h("00"),
        h("FF") + bytes(range(0x02, 0x100)) + h("01 01"),
    ),
    (
        "253 non-zero, zero, one",
        bytes(range(0x03, 0x100)) + h("00 01"),
        h("FE") + bytes(range(0x03, 0x100)) + h("02 01"),
    ),
    ("255 zeros", bytes(255), bytes([1]) * 256),
    ("508 non-zero", b"\x07" * 508, h("FF") + b"\x07" * 254 + h("FF") + b"\x07" * 254),
]


@pytest.mark.parametrize("raw, enc", [v[1:] for v in COBS_VECTORS], ids=[v[0] for v in COBS_VECTORS])
def test_cobs_known_vectors(raw, enc):
    assert ref_cobs_decode(enc) == raw  # the vector itself is consistent
    assert cobs.encode(raw) == enc
    assert cobs.decode(enc) == raw


def test_cobs_decoder_accepts_the_empty_trailing_block_form():
    # Some encoders (the 1997 reference code) add a 01 after a final 0xFF block.
    assert cobs.decode(h("FF") + RUN_01_FE + h("01")) == RUN_01_FE


@SETTINGS
@given(st.binary(max_size=700))
def test_cobs_round_trip_and_bounds(data):
    enc = cobs.encode(data)
    assert 0 not in enc
    assert ref_cobs_decode(enc) == data
    assert cobs.decode(enc) == data
    assert len(enc) <= cobs.encoded_size(len(data))


# --- one complete wire frame per core message ---------------------------------------
#
# Each row: the message, its seq, the payload laid out field by field, and the whole
# wire frame COBS(type | seq | payload | crc16-LE) 0x00 worked out by hand.

GOLDEN = [
    (
        "PING",
        Ping(nonce=0xDEADBEEF),
        0x00,
        "EF BE AD DE",  # nonce u32
        "02 01 07 EF BE AD DE DB BF 00",
    ),
    (
        "PONG",
        Pong(nonce=1),
        0x7F,
        "01 00 00 00",  # nonce u32
        "04 81 7F 01 01 01 03 5B 91 00",
    ),
    (
        "HELLO_REQ",
        HelloReq(),
        0x01,
        "",
        "05 02 01 4C 6B 00",
    ),
    (
        "HELLO",
        Hello(
            proto_version=1,
            fw_version=0x0102,
            config_crc=0x1D39A23A,
            ram_used=1900,
            ram_total=2048,
            eeprom_used=300,
            eeprom_total=1024,
            mode=3,
        ),
        0xFF,
        "01"  # proto_version u8
        " 02 01"  # fw_version u16 0x0102
        " 3A A2 39 1D"  # config_crc u32
        " 6C 07"  # ram_used 1900
        " 00 08"  # ram_total 2048
        " 2C 01"  # eeprom_used 300
        " 00 04"  # eeprom_total 1024
        " 03",  # mode 3 (work)
        "0C 80 FF 01 02 01 3A A2 39 1D 6C 07 04 08 2C 01 05 04 03 FC 0C 00",
    ),
    (
        "SENSORS",
        Sensors(t_ms=1000, adc=(0, 1023, 512, 17)),
        0x02,
        "E8 03 00 00"  # t_ms 1000
        " 00 00 FF 03 00 02 11 00",  # adc 0, 1023, 512, 17
        "05 10 02 E8 03 01 01 01 03 FF 03 03 02 11 03 07 7B 00",
    ),
    (
        "DRIVE",
        Drive(t_ms=0x01020304, action=3, pwm_left=-255, pwm_right=255, source=1),
        0x03,
        "04 03 02 01"  # t_ms
        " 03"  # action L
        " 01 FF"  # pwm_left -255 = 0xFF01
        " FF 00"  # pwm_right 255
        " 01",  # source hypothesis
        "0B 90 03 04 03 02 01 03 01 FF FF 04 01 14 26 00",
    ),
    (
        "TEACH",
        Teach(t_ms=5, adc=(1023, 0, 0, 1023), action=1),
        0x04,
        "05 00 00 00"  # t_ms 5
        " FF 03 00 00 00 00 FF 03"  # adc 1023, 0, 0, 1023
        " 01",  # action F
        "04 11 04 05 01 01 03 FF 03 01 01 01 06 FF 03 01 87 DD 00",
    ),
    (
        "HOME",
        Home(t_ms=0xFFFFFFFF, reason=1),
        0x09,
        "FF FF FF FF 01",  # t_ms, reason timeout
        "0A 92 09 FF FF FF FF 01 FC 88 00",
    ),
    (
        "HOMED",
        Homed(t_ms=0x00010000),
        0x0A,
        "00 00 01 00",  # t_ms 65536
        "03 12 0A 01 02 01 03 4B EA 00",
    ),
    (
        "SET_MODE",
        SetMode(mode=1),
        0x80,
        "01",  # mode learn by reinforcement
        "06 20 80 01 E3 41 00",
    ),
    (
        "CFG_BEGIN",
        CfgBegin(size=105, crc32=0xCBF43926),
        0x0B,
        "69 00 26 39 F4 CB",  # size u16, crc32 u32
        "04 30 0B 69 07 26 39 F4 CB F6 D7 00",
    ),
    (
        "CFG_DATA",
        CfgData(offset=0x0100, data=b"DJCF\x01"),
        0x0C,
        "00 01 44 4A 43 46 01",  # offset 256, data
        "03 31 0C 09 01 44 4A 43 46 01 AB 3E 00",
    ),
    (
        "CFG_COMMIT",
        CfgCommit(),
        0x0D,
        "",
        "05 32 0D 55 AF 00",
    ),
    (
        "CFG_READ",
        CfgRead(offset=200, length=105),
        0x0E,
        "C8 00 69",  # offset 200, length 105
        "04 33 0E C8 04 69 B3 23 00",
    ),
    (
        "CFG_BYTES",
        CfgBytes(offset=0, data=b"\x00\xff"),
        0x0F,
        "00 00 00 FF",  # offset 0, data 00 FF
        "03 B3 0F 01 01 04 FF 55 40 00",
    ),
    (
        "ACK",
        Ack(acked_type=0x30, acked_seq=11),
        0x10,
        "30 0B",
        "07 E0 10 30 0B B7 F7 00",
    ),
    (
        "NACK",
        Nack(acked_type=0x31, acked_seq=12, code=3),
        0x11,
        "31 0C 03",  # CFG_DATA seq 12: bad state
        "08 E1 11 31 0C 03 D9 6A 00",
    ),
]

TYPE_CODES = {
    "PING": 0x01,
    "PONG": 0x81,
    "HELLO_REQ": 0x02,
    "HELLO": 0x80,
    "SENSORS": 0x10,
    "DRIVE": 0x90,
    "TEACH": 0x11,
    "HOME": 0x92,
    "HOMED": 0x12,
    "SET_MODE": 0x20,
    "CFG_BEGIN": 0x30,
    "CFG_DATA": 0x31,
    "CFG_COMMIT": 0x32,
    "CFG_READ": 0x33,
    "CFG_BYTES": 0xB3,
    "ACK": 0xE0,
    "NACK": 0xE1,
}

IDS = [g[0] for g in GOLDEN]


def test_every_core_message_has_a_golden_frame():
    assert sorted(IDS) == sorted(TYPE_CODES)


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_vector_is_self_consistent(name, msg, seq, payload_hex, wire_hex):
    wire = h(wire_hex)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    body = ref_cobs_decode(wire[:-1])
    head = bytes([TYPE_CODES[name], seq]) + h(payload_hex)
    assert body == head + ref_crc16(head).to_bytes(2, "little")


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_type_codes(name, msg, seq, payload_hex, wire_hex):
    assert msg.TYPE == TYPE_CODES[name]
    assert msg.name == name


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_payload_both_directions(name, msg, seq, payload_hex, wire_hex):
    assert encode_payload(msg) == h(payload_hex)
    assert decode_payload(TYPE_CODES[name], h(payload_hex)) == msg


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_encode(name, msg, seq, payload_hex, wire_hex):
    assert encode_message(msg, seq) == h(wire_hex)


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_decode(name, msg, seq, payload_hex, wire_hex):
    dec = FrameDecoder()
    frames = dec.feed(h(wire_hex))
    assert len(frames) == 1
    frame = frames[0]
    assert (frame.type, frame.seq, frame.payload) == (TYPE_CODES[name], seq, h(payload_hex))
    assert frame.message() == msg
    assert dec.stats.frames == 1 and dec.stats.dropped_frames == 0


@pytest.mark.parametrize("name, msg, seq, payload_hex, wire_hex", GOLDEN, ids=IDS)
def test_golden_body_functions(name, msg, seq, payload_hex, wire_hex):
    body = ref_cobs_decode(h(wire_hex)[:-1])
    assert build_body(TYPE_CODES[name], seq, h(payload_hex)) == body
    frame = parse_body(body)
    assert (frame.type, frame.seq, frame.payload) == (TYPE_CODES[name], seq, h(payload_hex))


def test_golden_stream_of_all_frames_decodes_in_order():
    stream = b"".join(h(g[4]) for g in GOLDEN)
    dec = FrameDecoder()
    frames = dec.feed(stream)
    assert [(f.seq, f.message()) for f in frames] == [(g[2], g[1]) for g in GOLDEN]
    assert dec.stats.bytes_in == len(stream)
    assert dec.stats.dropped_bytes == 0


def test_max_size_body_frame_by_hand():
    # A 255-byte body: CFG_BYTES with 249 data bytes of 0x5A (payload 251 bytes).
    head = h("B3 2A 00 00") + b"\x5a" * 249
    body = head + ref_crc16(head).to_bytes(2, "little")
    assert len(body) == 255
    # COBS by hand: 03 B3 2A | 01 | then the run 5A*249 + crc (251 bytes, no zero
    # if the CRC holds none) closes the frame.
    crc_bytes = body[-2:]
    assert 0 not in crc_bytes
    wire = h("03 B3 2A 01") + bytes([252]) + b"\x5a" * 249 + crc_bytes + b"\x00"
    msg = CfgBytes(offset=0, data=b"\x5a" * 249)
    assert encode_message(msg, 0x2A) == wire
    frames = FrameDecoder().feed(wire)
    assert len(frames) == 1 and frames[0].message() == msg and frames[0].seq == 0x2A
