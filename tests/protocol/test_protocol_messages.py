"""decode_payload / encode_payload errors and the NACK codes they carry (DESIGN §3).

Wrong length -> BAD_LENGTH (1), unknown type -> UNKNOWN_TYPE (2), a field beyond its
range -> OUT_OF_RANGE (4).  Payloads are written by hand, field by field.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgData,
    CfgRead,
    Drive,
    FrameDecoder,
    Hello,
    KbItems,
    KbRead,
    KbWrite,
    MessageError,
    NackCode,
    Ping,
    ProtocolError,
    Sensors,
    SetMode,
    Teach,
    catalogue,
    decode_payload,
    encode_frame,
    encode_payload,
    message_class,
)

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=300)


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def nack_of(fn, *args) -> int:
    with pytest.raises(MessageError) as info:
        fn(*args)
    assert isinstance(info.value, ProtocolError)
    return info.value.nack


def test_nack_codes_are_the_documented_numbers():
    assert {c.name: c.value for c in NackCode} == {
        "BAD_LENGTH": 1,
        "UNKNOWN_TYPE": 2,
        "BAD_STATE": 3,
        "OUT_OF_RANGE": 4,
        "BAD_CRC": 5,
        "BAD_IMAGE": 6,
        "MEMORY_FULL": 7,
        "BUSY": 8,
    }


# Fixed payload sizes per DESIGN §3, counted by hand from the table.
FIXED_SIZES = {
    0x01: 4,  # PING nonce u32
    0x81: 4,  # PONG
    0x02: 0,  # HELLO_REQ
    0x80: 1 + 2 + 4 + 2 + 2 + 2 + 2 + 1,  # HELLO
    0x10: 4 + 8,  # SENSORS
    0x90: 4 + 1 + 2 + 2 + 1,  # DRIVE
    0x11: 4 + 8 + 1,  # TEACH
    0x92: 4 + 1,  # HOME
    0x12: 4,  # HOMED
    0x20: 1,  # SET_MODE
    0x30: 2 + 4,  # CFG_BEGIN
    0x32: 0,  # CFG_COMMIT
    0x33: 2 + 1,  # CFG_READ
    0xE0: 2,  # ACK
    0xE1: 3,  # NACK
}


@pytest.mark.parametrize("type_code, size", sorted(FIXED_SIZES.items()), ids=lambda v: f"{v:#04x}" if v > 20 else str(v))
def test_fixed_size_payloads(type_code, size):
    # A payload of the right size decodes (zeros are in range for every field but
    # CFG_READ's length 1..200, HOME's reason and NACK's code, both enums from 1);
    # one byte more or less is BAD_LENGTH.
    valid = {0x33: h("00 00 01"), 0x92: h("00 00 00 00 01"), 0xE1: h("00 00 01")}.get(type_code, bytes(size))
    assert len(valid) == size
    assert decode_payload(type_code, valid).TYPE == type_code
    assert nack_of(decode_payload, type_code, bytes(size + 1)) == NackCode.BAD_LENGTH
    if size:
        assert nack_of(decode_payload, type_code, bytes(size - 1)) == NackCode.BAD_LENGTH
    assert nack_of(decode_payload, type_code, bytes(size + 7)) == NackCode.BAD_LENGTH


@pytest.mark.parametrize(
    "type_code, payload",
    [
        (0x31, h("00")),  # CFG_DATA: half an offset
        (0x31, h("00 00")),  # CFG_DATA: no data (1..200 bytes)
        (0x31, h("00 00") + bytes(201)),  # CFG_DATA: 201 bytes of data
        (0xB3, h("00")),  # CFG_BYTES: half an offset
        (0xC0, h("00 00 00 00")),  # KB_ITEMS: header cut short
        (0xC0, h("00 00 00 00 00 01")),  # KB_ITEMS: half a word
        (0x42, h("00")),  # KB_WRITE: no words
        (0x42, h("00 01 00 02")),  # KB_WRITE: a word and a half
    ],
)
def test_variable_size_payloads_bad_length(type_code, payload):
    assert nack_of(decode_payload, type_code, payload) == NackCode.BAD_LENGTH


def test_variable_size_payloads_good_lengths():
    assert decode_payload(0x31, h("34 12 AA")) == CfgData(offset=0x1234, data=b"\xaa")
    assert decode_payload(0x31, h("00 00") + b"\x01" * 200).data == b"\x01" * 200
    assert decode_payload(0xB3, h("05 00")) == CfgBytes(offset=5, data=b"")
    assert decode_payload(0xC0, h("02 03 00 10 00 02 01 FF 0F")) == KbItems(
        table=2, index=3, total=16, words=(0x102, 0xFFF)
    )
    assert decode_payload(0x42, h("01 02 01")) == KbWrite(table=1, words=(0x102,))


def test_unknown_types_are_nack_2():
    known = set(catalogue())
    unknown = [t for t in range(256) if t not in known]
    assert len(unknown) == 256 - len(known)
    for t in unknown:
        assert nack_of(decode_payload, t, b"") == NackCode.UNKNOWN_TYPE
        assert nack_of(message_class, t) == NackCode.UNKNOWN_TYPE


def test_core_type_codes_are_in_the_catalogue():
    core = {0x01, 0x81, 0x02, 0x80, 0x10, 0x90, 0x11, 0x92, 0x12, 0x20, 0x30, 0x31, 0x32, 0x33, 0xB3, 0xE0, 0xE1}
    assert core <= set(catalogue())
    # Project-defined types stay inside the free ranges of DESIGN §3.
    free = set(range(0x40, 0x50)) | {0x91} | set(range(0x93, 0xA0)) | set(range(0xC0, 0xD0))
    assert set(catalogue()) - core <= free


def test_unknown_type_in_a_good_frame_is_nack_2_at_message():
    frames = FrameDecoder().feed(encode_frame(0x7F, 3, b"\x01\x02"))
    assert len(frames) == 1
    assert nack_of(frames[0].message) == NackCode.UNKNOWN_TYPE


OUT_OF_RANGE_PAYLOADS = [
    # SENSORS t_ms=0, adc 1023, 1023, 1023, 1024
    ("adc 1024", 0x10, h("00 00 00 00  FF 03 FF 03 FF 03 00 04"), "adc[4]"),
    ("adc 0xFFFF", 0x10, h("00 00 00 00  FF FF 00 00 00 00 00 00"), "adc[1]"),
    # TEACH t_ms=0, adc 0 x4, action 5
    ("teach action 5", 0x11, h("00 00 00 00  00 00 00 00 00 00 00 00  05"), "action"),
    ("teach adc 1024", 0x11, h("00 00 00 00  00 00 00 04 00 00 00 00  01"), "adc[2]"),
    # DRIVE t_ms=0, action 5, pwm 0, 0, source 0
    ("drive action 5", 0x90, h("00 00 00 00  05  00 00  00 00  00"), "action"),
    # DRIVE pwm_left 256
    ("pwm 256", 0x90, h("00 00 00 00  01  00 01  00 00  00"), "pwm_left"),
    # DRIVE pwm_right -256 = 0xFF00
    ("pwm -256", 0x90, h("00 00 00 00  01  00 00  00 FF  00"), "pwm_right"),
    # DRIVE source 5
    ("drive source 5", 0x90, h("00 00 00 00  01  00 00  00 00  05"), "source"),
    ("mode 4", 0x20, h("04"), "mode"),
    ("mode 255", 0x20, h("FF"), "mode"),
    # HELLO with mode 4 (last byte)
    ("hello mode 4", 0x80, h("01 01 00 00 00 00 00 00 00 00 00 00 00 00 00 04"), "mode"),
    # CFG_READ offset 0, length 0 / 201
    ("cfg_read length 0", 0x33, h("00 00 00"), "length"),
    ("cfg_read length 201", 0x33, h("00 00 C9"), "length"),
    # KB_READ table 4, index 0, count 1 / table 0, count 0 / count 65
    ("kb_read table 4", 0x40, h("04 00 00 01"), "table"),
    ("kb_read count 0", 0x40, h("00 00 00 00"), "count"),
    ("kb_read count 65", 0x40, h("00 00 00 41"), "count"),
    # KB_WRITE a word 0 (words are 1..0xFFFF: 12 bits, or 16 with memory pairs)
    ("kb_write word 0", 0x42, h("00 00 00"), "word"),
]


@pytest.mark.parametrize(
    "type_code, payload, field", [c[1:] for c in OUT_OF_RANGE_PAYLOADS], ids=[c[0] for c in OUT_OF_RANGE_PAYLOADS]
)
def test_out_of_range_fields_are_nack_4(type_code, payload, field):
    with pytest.raises(MessageError) as info:
        decode_payload(type_code, payload)
    assert info.value.nack == NackCode.OUT_OF_RANGE
    assert field in str(info.value)


def test_boundary_values_decode():
    assert decode_payload(0x10, h("00 00 00 00  FF 03 FF 03 FF 03 FF 03")).adc == (1023,) * 4
    d = decode_payload(0x90, h("00 00 00 00  04  01 FF  FF 00  04"))
    assert (d.action, d.pwm_left, d.pwm_right, d.source) == (4, -255, 255, 4)
    assert decode_payload(0x20, h("03")) == SetMode(mode=3)
    assert decode_payload(0x33, h("00 00 C8")).length == 200


BAD_MESSAGES = [
    ("adc 1024", Sensors(t_ms=0, adc=(0, 0, 1024, 0)), NackCode.OUT_OF_RANGE, "adc[3]"),
    ("adc -1", Sensors(t_ms=0, adc=(-1, 0, 0, 0)), NackCode.OUT_OF_RANGE, "adc[1]"),
    ("three adc values", Sensors(t_ms=0, adc=(0, 0, 0)), NackCode.OUT_OF_RANGE, ""),
    ("t_ms 2**32", Sensors(t_ms=2**32, adc=(0, 0, 0, 0)), NackCode.OUT_OF_RANGE, ""),
    ("action 5", Drive(t_ms=0, action=5, pwm_left=0, pwm_right=0, source=0), NackCode.OUT_OF_RANGE, "action"),
    ("pwm 256", Drive(t_ms=0, action=1, pwm_left=256, pwm_right=0, source=0), NackCode.OUT_OF_RANGE, "pwm_left"),
    ("pwm -256", Drive(t_ms=0, action=1, pwm_left=0, pwm_right=-256, source=0), NackCode.OUT_OF_RANGE, "pwm_right"),
    ("source 5", Drive(t_ms=0, action=1, pwm_left=0, pwm_right=0, source=5), NackCode.OUT_OF_RANGE, "source"),
    ("teach action 5", Teach(t_ms=0, adc=(0, 0, 0, 0), action=5), NackCode.OUT_OF_RANGE, "action"),
    ("mode 4", SetMode(mode=4), NackCode.OUT_OF_RANGE, "mode"),
    ("nonce 2**32", Ping(nonce=2**32), NackCode.OUT_OF_RANGE, ""),
    ("nonce -1", Ping(nonce=-1), NackCode.OUT_OF_RANGE, ""),
    ("size 2**16", CfgBegin(size=2**16, crc32=0), NackCode.OUT_OF_RANGE, ""),
    ("acked_type 256", Ack(acked_type=256, acked_seq=0), NackCode.OUT_OF_RANGE, ""),
    ("cfg_data empty", CfgData(offset=0, data=b""), NackCode.BAD_LENGTH, "CFG_DATA"),
    ("cfg_data 201", CfgData(offset=0, data=bytes(201)), NackCode.BAD_LENGTH, "CFG_DATA"),
    ("cfg_read 0", CfgRead(offset=0, length=0), NackCode.OUT_OF_RANGE, "length"),
    ("kb_read table 9", KbRead(table=9, index=0, count=1), NackCode.OUT_OF_RANGE, "table"),
    ("kb_write no words", KbWrite(table=0, words=()), NackCode.BAD_LENGTH, "KB_WRITE"),
    ("kb_write word 0", KbWrite(table=0, words=(0,)), NackCode.OUT_OF_RANGE, "word"),
    ("hello mode 7", Hello(1, 1, 0, 0, 0, 0, 0, 7), NackCode.OUT_OF_RANGE, "mode"),
]


@pytest.mark.parametrize("msg, nack, field", [c[1:] for c in BAD_MESSAGES], ids=[c[0] for c in BAD_MESSAGES])
def test_encode_rejects_out_of_range(msg, nack, field):
    with pytest.raises(MessageError) as info:
        encode_payload(msg)
    assert info.value.nack == nack
    assert field in str(info.value)


@SETTINGS
@given(type_code=st.sampled_from(sorted(catalogue())), payload=st.binary(max_size=260))
def test_decode_payload_raises_only_message_error(type_code, payload):
    try:
        msg = decode_payload(type_code, payload)
    except MessageError as exc:
        assert exc.nack in (NackCode.BAD_LENGTH, NackCode.OUT_OF_RANGE)
    else:
        # Whatever decodes re-encodes to the very same bytes.
        assert msg.TYPE == type_code
        assert encode_payload(msg) == payload


@SETTINGS
@given(adc=st.tuples(*[st.integers(0, 0xFFFF)] * 4), t=st.integers(0, 0xFFFFFFFF))
def test_sensors_range_check_is_exact(adc, t):
    payload = t.to_bytes(4, "little") + b"".join(v.to_bytes(2, "little") for v in adc)
    if max(adc) <= 1023:
        assert decode_payload(0x10, payload) == Sensors(t_ms=t, adc=adc)
    else:
        assert nack_of(decode_payload, 0x10, payload) == NackCode.OUT_OF_RANGE


@SETTINGS
@given(pwm=st.integers(-(2**15), 2**15 - 1))
def test_drive_pwm_range_check_is_exact(pwm):
    payload = bytes(4) + b"\x01" + pwm.to_bytes(2, "little", signed=True) + bytes(2) + b"\x00"
    if -255 <= pwm <= 255:
        assert decode_payload(0x90, payload).pwm_left == pwm
    else:
        assert nack_of(decode_payload, 0x90, payload) == NackCode.OUT_OF_RANGE
