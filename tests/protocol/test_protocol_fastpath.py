"""The fast paths agree with the declarations they are derived from."""

from __future__ import annotations

import dataclasses

from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import DecoderStats, Frame, FrameDecoder, catalogue, decode_payload, encode_frame, encode_payload
from protocol.crc import crc16, crc16_table_driven


@settings(max_examples=300, derandomize=True, database=None)
@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
def test_crc16_c_implementation_equals_the_table(data: bytes, init: int) -> None:
    assert crc16(data, init) == crc16_table_driven(data, init)


def test_every_fixed_size_message_has_a_struct_path_equal_to_construct() -> None:
    fixed = {t: cls for t, cls in catalogue().items() if cls._FIXED is not None}  # type: ignore[attr-defined]
    # The per-tick messages must take the fast path.
    assert {0x10, 0x90, 0x11, 0xE0, 0xE1, 0x91, 0x93} <= fixed.keys()
    for t, cls in fixed.items():
        _, counts = cls._FIXED  # type: ignore[attr-defined]
        enums = {"reason", "code", "mode", "action", "source", "table", "kind", "sign"}
        for base in (1, 50):  # both in range for every field of every fixed message
            values = {
                f.name: (1 if f.name in enums else base) if n == 1 else tuple(base + i for i in range(n))
                for f, n in zip(dataclasses.fields(cls), counts)
            }
            msg = cls(**values)
            by_construct = cls.STRUCT.build({k: list(v) if isinstance(v, tuple) else v for k, v in values.items()})
            assert encode_payload(msg) == by_construct, cls.__name__
            assert decode_payload(t, by_construct) == msg, cls.__name__


def _cobs_reference(data: bytes) -> bytes:
    """Canonical COBS, block by block as the literature writes it (no fast path)."""
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out += bytes((len(block) + 1,)) + block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out += b"\xff" + block
                block.clear()
    if block or not data or data[-1] == 0 or len(data) % 254:
        out += bytes((len(block) + 1,)) + block
    return bytes(out)


@settings(max_examples=400, derandomize=True, database=None)
@given(st.binary(max_size=600) | st.lists(st.sampled_from([0, 1, 0xFF]), max_size=300).map(bytes))
def test_cobs_encode_of_short_and_long_data_is_canonical_cobs(data: bytes) -> None:
    from protocol import cobs

    encoded = cobs.encode(data)
    assert 0 not in encoded and cobs.decode(encoded) == data
    if len(data) < 254 or 0 in data[-254:]:
        assert encoded == _cobs_reference(data)


def _frames_and_stats(decoder: FrameDecoder, chunks: list[bytes]) -> tuple[list[Frame], DecoderStats]:
    frames = [f for chunk in chunks for f in decoder.feed(chunk)]
    return frames, decoder.stats


@settings(max_examples=300, derandomize=True, database=None)
@given(st.lists(st.one_of(
    st.tuples(st.integers(0, 255), st.integers(0, 255), st.binary(max_size=251)).map(lambda t: encode_frame(*t)),
    st.binary(max_size=40),  # garbage, damaged frames, stray delimiters
    st.binary(min_size=250, max_size=300).map(lambda b: b.replace(b"\x00", b"\x01") + b"\x00"),  # too long
), max_size=12))
def test_frames_whole_in_a_chunk_decode_as_frames_split_across_reads(pieces: list[bytes]) -> None:
    """The decoder's path for a frame within one read and its buffered path for one split
    across reads give the same frames and count the same drops."""
    stream = b"".join(pieces)
    whole = _frames_and_stats(FrameDecoder(), [stream])
    bytewise = _frames_and_stats(FrameDecoder(), [stream[i : i + 1] for i in range(len(stream))])
    assert whole == bytewise
