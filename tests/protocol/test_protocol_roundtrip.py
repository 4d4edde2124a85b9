"""Every message of the catalogue survives encode -> FrameDecoder.feed -> message().

Strategies are built field by field within each field's valid range, and the wire bytes
are fed in random chunkings (including one byte at a time).
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import (
    Ack,
    Action,
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    CfgRead,
    Drive,
    Event,
    EventKind,
    FrameDecoder,
    FrameError,
    Hello,
    HelloReq,
    Home,
    Homed,
    HomeReason,
    KbClear,
    KbItems,
    KbRead,
    KbSave,
    KbTable,
    KbWrite,
    Mode,
    Nack,
    NackCode,
    Ping,
    Pong,
    Sensors,
    SetMode,
    Sign,
    Source,
    StatusReq,
    Teach,
    Telemetry,
    catalogue,
    decode_payload,
    encode_message,
    encode_payload,
)
from protocol.limits import MAX_BODY_SIZE, MAX_CFG_CHUNK, MAX_CFG_READ, MAX_KB_ITEMS, MAX_PAYLOAD_SIZE

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=60)

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
adc = st.tuples(*[st.integers(0, 1023)] * 4)
pwm = st.integers(-255, 255)


def one_of_enum(enum) -> st.SearchStrategy[int]:
    return st.sampled_from([int(m) for m in enum])


STRATEGIES: dict[type, st.SearchStrategy] = {
    Ping: st.builds(Ping, nonce=u32),
    Pong: st.builds(Pong, nonce=u32),
    HelloReq: st.just(HelloReq()),
    Hello: st.builds(
        Hello,
        proto_version=st.just(1),
        fw_version=u16,
        config_crc=u32,
        ram_used=u16,
        ram_total=u16,
        eeprom_used=u16,
        eeprom_total=u16,
        mode=one_of_enum(Mode),
    ),
    Sensors: st.builds(Sensors, t_ms=u32, adc=adc),
    Drive: st.builds(
        Drive,
        t_ms=u32,
        action=one_of_enum(Action),
        pwm_left=pwm,
        pwm_right=pwm,
        source=one_of_enum(Source),
    ),
    Teach: st.builds(Teach, t_ms=u32, adc=adc, action=one_of_enum(Action)),
    Home: st.builds(Home, t_ms=u32, reason=one_of_enum(HomeReason)),
    Homed: st.builds(Homed, t_ms=u32),
    SetMode: st.builds(SetMode, mode=one_of_enum(Mode)),
    CfgBegin: st.builds(CfgBegin, size=u16, crc32=u32),
    CfgData: st.builds(CfgData, offset=u16, data=st.binary(min_size=1, max_size=MAX_CFG_CHUNK)),
    CfgCommit: st.just(CfgCommit()),
    CfgRead: st.builds(CfgRead, offset=u16, length=st.integers(1, MAX_CFG_READ)),
    # CFG_BYTES is not bounded by the chunk size, only by the frame: 251 - 2 bytes.
    CfgBytes: st.builds(CfgBytes, offset=u16, data=st.binary(max_size=MAX_PAYLOAD_SIZE - 2)),
    Ack: st.builds(Ack, acked_type=u8, acked_seq=u8),
    Nack: st.builds(Nack, acked_type=u8, acked_seq=u8, code=one_of_enum(NackCode)),
    KbRead: st.builds(KbRead, table=one_of_enum(KbTable), index=u16, count=st.integers(1, MAX_KB_ITEMS)),
    KbItems: st.builds(
        KbItems,
        table=one_of_enum(KbTable),
        index=u16,
        total=u16,
        words=st.lists(st.integers(1, 0xFFF), max_size=MAX_KB_ITEMS).map(tuple),
    ),
    KbClear: st.just(KbClear()),
    KbWrite: st.builds(
        KbWrite,
        table=one_of_enum(KbTable),
        words=st.lists(st.integers(1, 0xFFF), min_size=1, max_size=MAX_KB_ITEMS).map(tuple),
    ),
    KbSave: st.just(KbSave()),
    StatusReq: st.just(StatusReq()),
    Telemetry: st.builds(
        Telemetry,
        t_ms=u32,
        mode=one_of_enum(Mode),
        examples_pos=u16,
        examples_neg=u16,
        hypotheses_pos=u16,
        hypotheses_neg=u16,
        unknown_states=u32,
        homes=u16,
        table_full=u16,
        rx_bad_frames=u16,
        rx_dropped_bytes=u32,
        rx_overflow=u16,
        tx_overflow=u16,
        nacks=u16,
        flash_status=st.integers(0, 31),
        ram_used=u16,
    ),
    Event: st.builds(
        Event,
        t_ms=u32,
        kind=one_of_enum(EventKind),
        sign=one_of_enum(Sign),
        rule=st.integers(0, 5),
        word=st.integers(0, 0xFFF),
    ),
}

any_message = st.one_of(*STRATEGIES.values())
seqs = st.integers(0, 255)


def chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({c % (len(data) + 1) for c in cuts})
    out, prev = [], 0
    for p in points + [len(data)]:
        out.append(data[prev:p])
        prev = p
    return out


def feed_all(dec: FrameDecoder, chunks) -> list:
    frames = []
    for chunk in chunks:
        frames.extend(dec.feed(chunk))
    return frames


def test_strategies_cover_the_whole_catalogue():
    assert set(STRATEGIES) == set(catalogue().values())
    for type_code, cls in catalogue().items():
        assert cls.TYPE == type_code


@pytest.mark.parametrize("cls", sorted(STRATEGIES, key=lambda c: c.TYPE), ids=lambda c: c.__name__)
@SETTINGS
@given(data=st.data())
def test_round_trip_every_message(cls, data):
    msg = data.draw(STRATEGIES[cls])
    seq = data.draw(seqs)
    wire = encode_message(msg, seq)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert decode_payload(cls.TYPE, encode_payload(msg)) == msg
    cuts = data.draw(st.lists(st.integers(0, 10_000), max_size=8))
    dec = FrameDecoder()
    frames = feed_all(dec, chunked(wire, cuts))
    assert len(frames) == 1
    assert frames[0].type == cls.TYPE
    assert frames[0].seq == seq
    assert frames[0].message() == msg
    assert dec.stats.frames == 1 and dec.stats.dropped_frames == 0 and dec.stats.dropped_bytes == 0


@pytest.mark.parametrize("cls", sorted(STRATEGIES, key=lambda c: c.TYPE), ids=lambda c: c.__name__)
@settings(derandomize=True, database=None, deadline=None, max_examples=10)
@given(data=st.data())
def test_round_trip_one_byte_at_a_time(cls, data):
    msg = data.draw(STRATEGIES[cls])
    seq = data.draw(seqs)
    wire = encode_message(msg, seq)
    dec = FrameDecoder()
    frames = []
    for i in range(len(wire)):
        got = dec.feed(wire[i : i + 1])
        # Nothing completes before the delimiter, exactly one frame at it.
        assert len(got) == (1 if i == len(wire) - 1 else 0)
        frames.extend(got)
    assert frames[0].seq == seq and frames[0].message() == msg


@settings(derandomize=True, database=None, deadline=None, max_examples=150)
@given(
    msgs=st.lists(st.tuples(any_message, seqs), min_size=1, max_size=12),
    cuts=st.lists(st.integers(0, 100_000), max_size=30),
    idle=st.lists(st.integers(0, 3), max_size=12),
)
def test_stream_of_messages_in_random_chunks(msgs, cuts, idle):
    # Extra 0x00 between frames (an idle line) must not matter.
    parts = []
    for i, (msg, seq) in enumerate(msgs):
        parts.append(b"\x00" * (idle[i] if i < len(idle) else 0))
        parts.append(encode_message(msg, seq))
    stream = b"".join(parts)
    dec = FrameDecoder()
    frames = feed_all(dec, chunked(stream, cuts))
    assert [(f.message(), f.seq) for f in frames] == msgs
    assert dec.stats.frames == len(msgs)
    assert dec.stats.dropped_frames == 0
    assert dec.stats.bytes_in == len(stream)


@pytest.mark.parametrize("view", [bytes, bytearray, memoryview])
def test_feed_accepts_any_bytes_like(view):
    wire = encode_message(Ping(nonce=0x01020304), 200)
    frames = FrameDecoder().feed(view(wire))
    assert len(frames) == 1 and frames[0].message() == Ping(nonce=0x01020304)


def test_seq_wraps_through_all_values():
    dec = FrameDecoder()
    stream = b"".join(encode_message(Homed(t_ms=s), s) for s in range(256))
    frames = dec.feed(stream)
    assert [f.seq for f in frames] == list(range(256))
    assert [f.message().t_ms for f in frames] == list(range(256))


@pytest.mark.parametrize("seq", [-1, 256])
def test_encode_rejects_seq_outside_u8(seq):
    with pytest.raises(FrameError):
        encode_message(Ping(nonce=0), seq)


def test_body_length_limit_on_encode():
    # 249 data bytes make a 255-byte body (the limit); 250 do not fit.
    assert len(encode_message(CfgBytes(offset=1, data=b"\x01" * 249), 0)) >= MAX_BODY_SIZE
    with pytest.raises(FrameError):
        encode_message(CfgBytes(offset=1, data=b"\x01" * 250), 0)
