"""FrameDecoder robustness: garbage, truncation, bit flips, overlong and short frames.

The decoder must never raise, never yield a frame whose CRC is wrong, count every
dropped frame by its cause (``dropped_frames`` being the sum of the four causes) and
resynchronise at the next 0x00.  Streams are checked against a small reference model
of DESIGN §3 written here, and hand-made cases against exact counter values.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import FrameDecoder, Homed, Ping, SetMode, encode_message
from protocol.limits import MAX_BODY_SIZE, MAX_ENCODED_SIZE, MIN_BODY_SIZE
from crc_reference import ref_crc16

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=200)

CAUSES = ("too_short", "too_long", "bad_cobs", "bad_crc")


# --- independent reference ------------------------------------------------------------


def ref_cobs_decode(enc: bytes) -> bytes | None:
    out = bytearray()
    i = 0
    while i < len(enc):
        code = enc[i]
        if code == 0 or i + code > len(enc):
            return None
        out += enc[i + 1 : i + code]
        i += code
        if code != 0xFF and i < len(enc):
            out.append(0)
    return bytes(out)


def ref_frame(body: bytes) -> tuple[int, int, bytes]:
    return body[0], body[1], body[2:-2]


def model(stream: bytes) -> tuple[list[tuple[int, int, bytes]], dict[str, int]]:
    """Frames and counters DESIGN §3 asks for, for a stream fed in any chunking.

    A run of bytes between two 0x00 is one frame candidate; an empty run is an idle
    line.  A run longer than the largest valid encoding (257 bytes) is too long
    whatever it holds.  A trailing run without its 0x00 is still pending.
    """
    frames: list[tuple[int, int, bytes]] = []
    counts = dict.fromkeys(CAUSES, 0)
    counts["dropped_bytes"] = 0
    runs = stream.split(b"\x00")[:-1]  # the last piece has no delimiter yet
    for run in runs:
        if not run:
            continue
        cause = None
        if len(run) > MAX_ENCODED_SIZE:
            cause = "too_long"
        else:
            body = ref_cobs_decode(run)
            if body is None:
                cause = "bad_cobs"
            elif len(body) < MIN_BODY_SIZE:
                cause = "too_short"
            elif len(body) > MAX_BODY_SIZE:
                cause = "too_long"
            elif ref_crc16(body[:-2]) != int.from_bytes(body[-2:], "little"):
                cause = "bad_crc"
            else:
                frames.append(ref_frame(body))
        if cause:
            counts[cause] += 1
            counts["dropped_bytes"] += len(run) + 1
    return frames, counts


def stats_dict(dec: FrameDecoder) -> dict[str, int]:
    s = dec.stats
    return {c: getattr(s, c) for c in CAUSES} | {"dropped_bytes": s.dropped_bytes}


def feed_chunks(dec: FrameDecoder, stream: bytes, cuts: list[int]) -> list[tuple[int, int, bytes]]:
    points = sorted({c % (len(stream) + 1) for c in cuts}) + [len(stream)]
    frames, prev = [], 0
    for p in points:
        frames += [(f.type, f.seq, f.payload) for f in dec.feed(stream[prev:p])]
        prev = p
    return frames


def assert_matches_model(dec: FrameDecoder, got: list, stream: bytes) -> None:
    want_frames, want_counts = model(stream)
    assert got == want_frames
    assert stats_dict(dec) == want_counts
    assert dec.stats.dropped_frames == sum(getattr(dec.stats, c) for c in CAUSES)
    assert dec.stats.frames == len(want_frames)
    assert dec.stats.bytes_in == len(stream)
    for t, s, payload in got:  # no frame with a wrong CRC ever comes out
        head = bytes([t, s]) + payload
        assert len(head) + 2 <= MAX_BODY_SIZE
        assert ref_crc16(head).to_bytes(2, "little") in _bodies_crc(stream, head)


def _bodies_crc(stream: bytes, head: bytes) -> set[bytes]:
    """The CRC fields of every decodable run of ``stream`` whose body starts with ``head``."""
    out = set()
    for run in stream.split(b"\x00"):
        body = ref_cobs_decode(run) if run else None
        if body is not None and body[:-2] == head:
            out.add(body[-2:])
    return out


# --- strategies -----------------------------------------------------------------------

messages = st.one_of(
    st.builds(Ping, nonce=st.integers(0, 0xFFFFFFFF)),
    st.builds(Homed, t_ms=st.integers(0, 0xFFFFFFFF)),
    st.builds(SetMode, mode=st.integers(0, 3)),
)
good_frames = st.builds(encode_message, messages, st.integers(0, 255))


@st.composite
def damaged_frames(draw) -> bytes:
    wire = draw(good_frames)
    kind = draw(st.sampled_from(["flip", "truncate", "garbage", "long", "short", "cobs", "good"]))
    if kind == "flip":
        i = draw(st.integers(0, len(wire) - 2))
        bit = draw(st.integers(0, 7))
        return wire[:i] + bytes([wire[i] ^ (1 << bit)]) + wire[i + 1 :]
    if kind == "truncate":
        keep = draw(st.integers(0, len(wire) - 2))
        return wire[:keep] + b"\x00"
    if kind == "garbage":
        return draw(st.binary(max_size=80))
    if kind == "long":
        return draw(st.binary(min_size=250, max_size=600).map(lambda b: b.replace(b"\x00", b"\x01"))) + b"\x00"
    if kind == "short":
        return draw(st.sampled_from([b"\x01\x00", b"\x02\x07\x00", b"\x03\x07\x07\x00", b"\x04\x01\x02\x03\x00"]))
    if kind == "cobs":
        return draw(st.sampled_from([b"\x05\x01\x02\x00", b"\xff\x01\x00", b"\x02\x01\x09\x00"]))
    return wire


# --- property tests -------------------------------------------------------------------


@SETTINGS
@given(stream=st.binary(max_size=2000), cuts=st.lists(st.integers(0, 10_000), max_size=20))
def test_random_garbage_matches_model(stream, cuts):
    dec = FrameDecoder()
    got = feed_chunks(dec, stream, cuts)
    assert_matches_model(dec, got, stream)


@SETTINGS
@given(
    pieces=st.lists(damaged_frames(), min_size=1, max_size=10),
    cuts=st.lists(st.integers(0, 10_000), max_size=20),
    tail=good_frames,
)
def test_damaged_streams_match_model_and_resync(pieces, cuts, tail):
    stream = b"".join(pieces) + b"\x00" + tail
    dec = FrameDecoder()
    got = feed_chunks(dec, stream, cuts)
    assert_matches_model(dec, got, stream)
    # After the garbage and a 0x00, the next good frame IS decoded.
    body = ref_cobs_decode(tail[:-1])
    assert got and got[-1] == ref_frame(body)


@SETTINGS
@given(garbage=st.binary(max_size=1000), tail=good_frames)
def test_good_frame_after_garbage_and_delimiter_is_decoded(garbage, tail):
    dec = FrameDecoder()
    dec.feed(garbage)
    frames = dec.feed(b"\x00" + tail)
    assert frames and (frames[-1].type, frames[-1].seq, frames[-1].payload) == ref_frame(ref_cobs_decode(tail[:-1]))


@SETTINGS
@given(wire=good_frames, data=st.data())
def test_one_flipped_data_bit_is_one_bad_crc(wire, data):
    # Positions of the COBS code bytes of the frame: flipping a data byte changes
    # exactly one bit of the body, which CRC-16 always detects.
    codes, i = set(), 0
    while i < len(wire) - 1:
        codes.add(i)
        i += wire[i]
    data_positions = [p for p in range(len(wire) - 1) if p not in codes]
    p = data.draw(st.sampled_from(data_positions))
    bits = [b for b in range(8) if wire[p] ^ (1 << b)]  # a flip that leaves it non-zero
    bit = data.draw(st.sampled_from(bits))
    bad = wire[:p] + bytes([wire[p] ^ (1 << bit)]) + wire[p + 1 :]
    dec = FrameDecoder()
    assert dec.feed(bad) == []
    assert stats_dict(dec) == {"too_short": 0, "too_long": 0, "bad_cobs": 0, "bad_crc": 1, "dropped_bytes": len(wire)}
    assert dec.stats.dropped_frames == 1
    assert len(dec.feed(wire)) == 1


@SETTINGS
@given(wire=good_frames, keep=st.integers(0, 30))
def test_truncated_frame_is_dropped_once(wire, keep):
    keep = keep % (len(wire) - 1)
    dec = FrameDecoder()
    assert dec.feed(wire[:keep] + b"\x00") == []
    assert dec.stats.dropped_frames == (1 if keep else 0)
    assert dec.stats.frames == 0
    assert len(dec.feed(wire)) == 1


# --- hand-made cases with exact counters ------------------------------------------------

PING = bytes.fromhex("02 01 07 EF BE AD DE DB BF 00")  # Ping(0xDEADBEEF), seq 0 (golden)


def counters(dec: FrameDecoder) -> tuple[int, int, int, int, int, int]:
    s = dec.stats
    return s.frames, s.too_short, s.too_long, s.bad_cobs, s.bad_crc, s.dropped_frames


def test_flipped_payload_bit_is_bad_crc():
    bad = bytearray(PING)
    bad[4] ^= 0x10  # nonce byte BE -> AE
    dec = FrameDecoder()
    assert dec.feed(bytes(bad)) == []
    assert counters(dec) == (0, 0, 0, 0, 1, 1)
    assert dec.stats.dropped_bytes == len(PING)
    frames = dec.feed(PING)
    assert [f.message() for f in frames] == [Ping(nonce=0xDEADBEEF)]
    assert counters(dec) == (1, 0, 0, 0, 1, 1)


def test_flipped_crc_bit_is_bad_crc():
    bad = bytearray(PING)
    bad[8] ^= 0x01  # last CRC byte
    dec = FrameDecoder()
    assert dec.feed(bytes(bad)) == []
    assert counters(dec) == (0, 0, 0, 0, 1, 1)


def test_flipped_type_bit_is_bad_crc():
    bad = bytearray(PING)
    bad[1] ^= 0x02  # type 01 -> 03: still a well-formed body, wrong CRC
    dec = FrameDecoder()
    assert dec.feed(bytes(bad)) == []
    assert counters(dec) == (0, 0, 0, 0, 1, 1)


def test_truncated_frame_is_bad_cobs():
    dec = FrameDecoder()
    assert dec.feed(PING[:5] + b"\x00") == []  # block 07 runs past the end
    assert counters(dec) == (0, 0, 0, 1, 0, 1)
    assert dec.stats.dropped_bytes == 6


@pytest.mark.parametrize(
    "wire, body_len",
    [
        (b"\x01\x00", 0),
        (b"\x02\x07\x00", 1),
        (b"\x03\x07\x07\x00", 2),
        (b"\x04\x01\x02\x03\x00", 3),
        (b"\x01\x01\x01\x00", 2),  # two zero bytes
    ],
)
def test_too_short_bodies(wire, body_len):
    assert len(ref_cobs_decode(wire[:-1])) == body_len
    dec = FrameDecoder()
    assert dec.feed(wire) == []
    assert counters(dec) == (0, 1, 0, 0, 0, 1)
    assert dec.stats.dropped_bytes == len(wire)


def test_four_byte_body_is_the_minimum():
    # type 02 (HELLO_REQ), seq 01, crc 4C 6B (golden): exactly 4 bytes.
    dec = FrameDecoder()
    frames = dec.feed(bytes.fromhex("05 02 01 4C 6B 00"))
    assert len(frames) == 1 and frames[0].payload == b""
    assert counters(dec) == (1, 0, 0, 0, 0, 0)


def test_bad_cobs_code_past_the_end():
    dec = FrameDecoder()
    assert dec.feed(b"\x05\x01\x02\x00") == []
    assert dec.feed(b"\xff\x01\x00") == []
    assert counters(dec) == (0, 0, 0, 2, 0, 2)
    assert dec.stats.dropped_bytes == 4 + 3


def test_overlong_run_is_one_too_long():
    dec = FrameDecoder()
    junk = b"\x55" * 1000
    for i in range(0, len(junk), 77):  # arriving in pieces
        assert dec.feed(junk[i : i + 77]) == []
    assert dec.stats.dropped_frames == 0  # not counted before its delimiter
    assert dec.feed(b"\x00") == []
    assert counters(dec) == (0, 0, 1, 0, 0, 1)
    assert dec.stats.dropped_bytes == 1001
    assert [f.message() for f in dec.feed(PING)] == [Ping(nonce=0xDEADBEEF)]


def test_run_of_258_bytes_is_too_long_257_is_decoded_as_cobs():
    # 257 bytes of 0x01 decode to 256 zero bytes: a body over 255 bytes.
    dec = FrameDecoder()
    assert dec.feed(b"\x01" * 257 + b"\x00") == []
    assert counters(dec) == (0, 0, 1, 0, 0, 1)
    # 258 bytes exceed the largest valid encoding.
    assert dec.feed(b"\x01" * 258 + b"\x00") == []
    assert counters(dec) == (0, 0, 2, 0, 0, 2)
    assert dec.stats.dropped_bytes == 258 + 259


def test_body_of_256_bytes_with_valid_crc_is_too_long():
    head = bytes(254)  # type 0, seq 0, 252 zero bytes of payload
    body = head + ref_crc16(head).to_bytes(2, "little")
    assert len(body) == 256
    # COBS by hand: every byte but the CRC is zero, so one 01 per zero byte.
    crc_lo, crc_hi = body[-2:]
    assert crc_lo and crc_hi
    wire = b"\x01" * 254 + bytes([3, crc_lo, crc_hi]) + b"\x00"
    assert ref_cobs_decode(wire[:-1]) == body
    dec = FrameDecoder()
    assert dec.feed(wire) == []
    assert counters(dec) == (0, 0, 1, 0, 0, 1)


def test_garbage_glued_to_a_frame_takes_it_down_and_the_next_is_decoded():
    dec = FrameDecoder()
    assert dec.feed(b"\x13\x37" + PING) == []  # no 0x00 between them
    assert dec.stats.dropped_frames == 1
    assert len(dec.feed(PING)) == 1


def test_idle_delimiters_are_not_errors():
    dec = FrameDecoder()
    assert dec.feed(b"\x00" * 50) == []
    assert counters(dec) == (0, 0, 0, 0, 0, 0)
    assert dec.stats.dropped_bytes == 0 and dec.stats.bytes_in == 50


def test_reset_forgets_a_partial_frame():
    dec = FrameDecoder()
    dec.feed(PING[:4])
    dec.reset()
    frames = dec.feed(PING)
    assert len(frames) == 1 and frames[0].message() == Ping(nonce=0xDEADBEEF)
    assert dec.stats.dropped_frames == 0


def test_mixed_causes_are_counted_separately():
    bad_crc = bytearray(PING)
    bad_crc[3] ^= 0x01
    stream = (
        b"\x01\x00"  # too short
        + b"\x09" * 300 + b"\x00"  # too long
        + b"\x05\x01\x00"  # bad COBS
        + bytes(bad_crc)  # bad CRC
        + PING  # good
        + b"\x04\x01\x02\x03\x00"  # too short
    )
    dec = FrameDecoder()
    frames = dec.feed(stream)
    assert [f.message() for f in frames] == [Ping(nonce=0xDEADBEEF)]
    assert counters(dec) == (1, 2, 1, 1, 1, 5)
    assert dec.stats.dropped_bytes == 2 + 301 + 3 + len(PING) + 5
    assert dec.stats.bytes_in == len(stream)


def test_unknown_type_with_good_crc_is_a_frame_not_a_drop():
    # type 0x7E is not in the catalogue; the decoder only checks framing and CRC.
    head = bytes([0x7E, 0x05, 0xAA])
    body = head + ref_crc16(head).to_bytes(2, "little")
    assert 0 not in body
    wire = bytes([len(body) + 1]) + body + b"\x00"
    dec = FrameDecoder()
    frames = dec.feed(wire)
    assert [(f.type, f.seq, f.payload) for f in frames] == [(0x7E, 0x05, b"\xaa")]
    assert dec.stats.dropped_frames == 0


def test_buffer_bytes_cover_the_largest_encoded_frame():
    assert MAX_ENCODED_SIZE == 257
    assert FrameDecoder.BUFFER_BYTES >= MAX_ENCODED_SIZE
