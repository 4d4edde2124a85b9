"""Fuzzing the firmware's dispatch: thousands of frames and raw byte streams.

Each input is fed to a booted board on an in-memory port one delimiter at a time,
next to a shadow decoder that says which frames a correct decoder accepts from it.
For each accepted frame an oracle written from DESIGN section 3 and docs/protocol.md
says what the firmware must answer; an input that makes no frame must be ignored.
After every input the fixed buffers have their sizes (nothing written past one) and,
unless a valid command may change them, the tables, learner, config, upload state
and flash are what they were.
"""

from __future__ import annotations

import collections
import copy
import random
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from firmware_model import memory_map as mm
from protocol import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    FirmwareConfig,
    Drive,
    Event,
    EventKind,
    FrameDecoder,
    Hello,
    Home,
    KbItems,
    Message,
    MessageError,
    Mode,
    MsgType,
    Nack,
    NackCode,
    Ping,
    Pong,
    SetMode,
    Telemetry,
    crc32,
    encode_frame,
    encode_message,
)
from protocol import cobs
from protocol.config_image import IMAGE_SIZE
from protocol.frame import build_body
from protocol.limits import MAX_ENCODED_SIZE, MAX_PAYLOAD_SIZE
from protocol.messages import decode_payload
from protocol.words import make_word, sensor_vector

from fwharness import RawClient

HOST_TYPES = {MsgType.PING, MsgType.HELLO_REQ, MsgType.SENSORS, MsgType.TEACH, MsgType.HOMED, MsgType.SET_MODE,
              MsgType.CFG_BEGIN, MsgType.CFG_DATA, MsgType.CFG_COMMIT, MsgType.CFG_READ, MsgType.KB_READ,
              MsgType.KB_CLEAR, MsgType.KB_WRITE, MsgType.KB_SAVE, MsgType.STATUS_REQ}
COMMANDS = {MsgType.HOMED, MsgType.SET_MODE, MsgType.CFG_BEGIN, MsgType.CFG_DATA, MsgType.CFG_COMMIT,
            MsgType.KB_CLEAR, MsgType.KB_WRITE, MsgType.KB_SAVE}
IDLE_ONLY = {MsgType.CFG_BEGIN, MsgType.KB_CLEAR, MsgType.KB_WRITE, MsgType.KB_SAVE}
LEARNING = (Mode.LEARN_RL, Mode.LEARN_TEACHER)
#: What a SENSORS or TEACH may bring besides its DRIVE.
TICK_EXTRAS = (Event, Home, Telemetry)


@pytest.fixture
def client(flash_path: Path) -> Iterator[RawClient]:
    c = RawClient(flash_path)
    yield c
    c.close()


# --- the board's state ------------------------------------------------------------------


def _plain(value: Any, depth: int = 0) -> Any:
    """A comparable copy of an object's data (its attributes, recursively)."""
    if depth > 4 or callable(value) and not hasattr(value, "__dict__") and not hasattr(value, "__slots__"):
        return None
    if isinstance(value, (int, float, str, bytes, bool, type(None), Message)):
        return value
    if isinstance(value, (bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, (list, tuple)):
        return tuple(_plain(v, depth + 1) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((str(k), _plain(v, depth + 1)) for k, v in value.items()))
    names = list(getattr(value, "__dict__", {}))
    for cls in type(value).__mro__:
        names += [n for n in getattr(cls, "__slots__", ()) if n not in names]
    if not names:
        return repr(value)
    return tuple((n, _plain(getattr(value, n, None), depth + 1)) for n in sorted(names)
                 if not callable(getattr(value, n, None)) or hasattr(getattr(value, n), "__dict__"))


def state(client: RawClient) -> dict[str, Any]:
    """Everything a frame may change, apart from the link's and decoder's counters."""
    b = client.board
    learner = {k: _plain(v) for k, v in vars(b.learner).items() if k not in ("emit", "kb")}
    return {
        "kb": b.kb.snapshot(),
        "learner": learner,
        "config": b.config_image,
        "upload": copy.copy(b.upload),
        "last_drive": (b.last_drive_t, b.last_drive),
        "telemetry_due": b.next_telemetry_ms,
        "table_full": b.table_full,
        "flash": Path(b.flash.path).read_bytes() if hasattr(b.flash, "path") else None,
    }


def buffers_intact(client: RawClient) -> None:
    """Every fixed buffer still has its declared size: nothing was written past one."""
    b = client.board
    assert len(b.uart._rx) == mm.UART_RX_RING and 0 <= b.uart._rx_len <= mm.UART_RX_RING
    assert len(b.uart._tx) == mm.UART_TX_RING and 0 <= b.uart._tx_len <= mm.UART_TX_RING
    assert len(b.decoder._buf) == MAX_ENCODED_SIZE == mm.FRAME_RX_BUFFER
    for table, cap in zip(b.kb.tables, b.config.capacity):
        assert table.capacity == cap and len(table._words) == cap and 0 <= table.count <= cap


# --- the oracle ---------------------------------------------------------------------------


def check_answer(frame_type: int, seq: int, payload: bytes, before: dict[str, Any], msgs: list[Message],
                 client: RawClient) -> bool:
    """Assert that ``msgs`` is what DESIGN says the firmware answers to this frame;
    return whether the frame may have changed the board's state."""
    mode = before["learner"]["mode"]

    def acks() -> list[Message]:
        return [m for m in msgs if isinstance(m, (Ack, Nack))]

    def nacked(code: int) -> bool:
        assert msgs == [Nack(frame_type, seq, code)], (hex(frame_type), payload.hex(), msgs)
        return False

    if frame_type not in HOST_TYPES:
        return nacked(NackCode.UNKNOWN_TYPE)
    try:
        msg = decode_payload(frame_type, payload)
    except MessageError as exc:
        assert exc.nack in (NackCode.BAD_LENGTH, NackCode.OUT_OF_RANGE)
        return nacked(exc.nack)
    t = MsgType(frame_type)
    if t in IDLE_ONLY and mode in LEARNING:
        return nacked(NackCode.BUSY)
    if t == MsgType.KB_WRITE and not all(djsm_word(w, msg.table in (0, 1)) for w in msg.words):  # type: ignore[attr-defined]
        return nacked(NackCode.OUT_OF_RANGE)
    if t in COMMANDS:
        answers = acks()
        assert len(answers) == 1 and answers[0].acked_type == frame_type and answers[0].acked_seq == seq, msgs
        others = [m for m in msgs if m is not answers[0]]
        if isinstance(answers[0], Nack):
            assert not others, msgs
            # A NACK changes nothing, except the words a full table let in before it and
            # the upload a refused COMMIT closes (both documented).
            return (t == MsgType.KB_WRITE and answers[0].code == NackCode.MEMORY_FULL) or t == MsgType.CFG_COMMIT
        if t == MsgType.SET_MODE:
            assert client.board.learner.mode == msg.mode  # type: ignore[attr-defined]
            assert others == [Event(others[0].t_ms, EventKind.MODE, 0, msg.mode, 0)], msgs  # type: ignore[attr-defined]
        elif t == MsgType.KB_WRITE:
            table = client.board.kb.tables[msg.table]  # type: ignore[attr-defined]
            assert all(w in table for w in msg.words)  # type: ignore[attr-defined]
            assert all(isinstance(m, Event) and m.kind == EventKind.HYPOTHESIS for m in others), msgs
        elif t == MsgType.KB_CLEAR:
            assert client.board.kb.counts() == (0, 0, 0, 0) and not others
        elif t == MsgType.CFG_COMMIT:
            assert len(others) == 1 and isinstance(others[0], Hello)  # the reboot into the new config
        else:
            assert not others, msgs
        return True
    if t == MsgType.PING:
        assert msgs == [Pong(msg.nonce)]  # type: ignore[attr-defined]
        return False
    if t == MsgType.HELLO_REQ:
        assert len(msgs) == 1 and isinstance(msgs[0], Hello) and msgs[0].mode == mode
        return False
    if t == MsgType.STATUS_REQ:
        assert len(msgs) == 1 and isinstance(msgs[0], Telemetry) and msgs[0].mode == mode
        return False
    if t == MsgType.CFG_READ:
        if msg.offset + msg.length > IMAGE_SIZE:  # type: ignore[attr-defined]
            return nacked(NackCode.OUT_OF_RANGE)
        o, n = msg.offset, msg.length  # type: ignore[attr-defined]
        assert msgs == [CfgBytes(o, before["config"][o : o + n])]
        return False
    if t == MsgType.KB_READ:
        words = before["kb"][msg.table]  # type: ignore[attr-defined]
        if msg.index > len(words):  # type: ignore[attr-defined]
            return nacked(NackCode.OUT_OF_RANGE)
        i, n = msg.index, msg.count  # type: ignore[attr-defined]
        assert msgs == [KbItems(msg.table, i, len(words), tuple(words[i : i + n]))]  # type: ignore[attr-defined]
        return False
    if t == MsgType.TEACH and mode != Mode.LEARN_TEACHER:
        return nacked(NackCode.BAD_STATE)
    # SENSORS, or TEACH in teacher mode: exactly one DRIVE echoing t_ms.
    drives = [m for m in msgs if isinstance(m, Drive)]
    assert len(drives) == 1 and drives[0].t_ms == msg.t_ms, msgs  # type: ignore[attr-defined]
    assert all(isinstance(m, (Drive, *TICK_EXTRAS)) for m in msgs), msgs
    last_t, last_drive = before["last_drive"]
    if msg.t_ms == last_t and last_drive is not None:  # type: ignore[attr-defined]
        assert msgs == [last_drive], "a repeated t_ms is answered with the same DRIVE"
        return False  # ... and is not a new tick
    if mode in (Mode.IDLE, Mode.LEARN_TEACHER) and t == MsgType.SENSORS:
        assert drives[0].action == 0 and drives[0].source == 0
    check_learning_reported(before["kb"], client.board.kb.snapshot(), msgs)
    return True


def djsm_word(word: int, example: bool) -> bool:
    """docs/djsm.md: C one-hot FBLR; each sensor pair 10, 01 or (hypotheses only) 00."""
    if bin(word & 0xF).count("1") != 1:
        return False
    pairs = [(word >> (4 + 2 * (3 - k))) & 0b11 for k in range(4)]
    if 0b11 in pairs:
        return False
    return 0 not in pairs if example else any(pairs)


def check_learning_reported(old: tuple, new: tuple, msgs: list[Message]) -> None:
    """A tick changes the tables only by the words its EVENTs announce, appended in order."""
    examples = [[], []]  # by sign
    hypotheses = [[], []]
    for m in msgs:
        if isinstance(m, Event) and m.kind == EventKind.EXAMPLE and m.word not in old[m.sign]:
            if m.word in new[m.sign] and m.word not in examples[m.sign]:
                examples[m.sign].append(m.word)
        elif isinstance(m, Event) and m.kind == EventKind.HYPOTHESIS:
            hypotheses[m.sign].append(m.word)
    want = (old[0] + tuple(examples[0]), old[1] + tuple(examples[1]),
            old[2] + tuple(hypotheses[0]), old[3] + tuple(hypotheses[1]))
    assert new == want, (old, new, msgs)


# --- feeding -------------------------------------------------------------------------------


#: (frame type, what answered it) for every frame the fuzz got through: its coverage.
SEEN: collections.Counter[tuple[int, str]] = collections.Counter()


def answer_kind(msgs: list[Message]) -> str:
    for m in msgs:
        if isinstance(m, Nack):
            return f"NACK {m.code}"
    return "+".join(sorted({type(m).__name__ for m in msgs})) or "nothing"


def feed_checked(client: RawClient, shadow: FrameDecoder, data: bytes, rng: random.Random) -> int:
    """Feed ``data`` up to each 0x00 at a time (in random chunks), checking each piece's
    answer against the frames the shadow decoder takes from it; return frames accepted."""
    accepted = 0
    start = 0
    while start < len(data):
        zero = data.find(0, start)
        end = len(data) if zero < 0 else zero + 1
        piece = data[start:end]
        start = end
        frames = shadow.feed(piece)
        before = state(client)
        msgs: list[Message] = []
        pos = 0
        while pos < len(piece):
            step = rng.randint(1, 300)
            msgs += client.bytes(piece[pos : pos + step])
            pos += step
        buffers_intact(client)
        if not frames:
            assert msgs == [], (piece.hex(), msgs)
            assert state(client) == before, "input that makes no frame changes nothing"
            continue
        (frame,) = frames  # one delimiter, at most one frame
        accepted += 1
        SEEN[frame.type if frame.type in HOST_TYPES else -1, answer_kind(msgs)] += 1
        if not check_answer(frame.type, frame.seq, frame.payload, before, msgs, client):
            assert state(client) == before, f"a frame NACKed or only read changed the board: {frame}"
    return accepted


def random_valid_word(rng: random.Random, example: bool) -> int:
    sees = [rng.random() < 0.5 for _ in range(4)]
    word = make_word(sensor_vector(sees), rng.randint(1, 4))
    if not example:  # forget some sensors, keep at least one
        keep = rng.randrange(1, 16)
        for k in range(4):
            if not keep >> k & 1:
                word &= ~(0b11 << (4 + 2 * (3 - k)))
    return word


def well_formed(rng: random.Random, client: RawClient) -> tuple[int, bytes]:
    """A frame of a host type with a payload of its size and random, often valid, fields."""
    b = client.board
    t = rng.choice(sorted(HOST_TYPES))
    r = rng.random
    u16 = lambda v: v.to_bytes(2, "little")  # noqa: E731
    u32 = lambda v: (v & 0xFFFFFFFF).to_bytes(4, "little")  # noqa: E731

    def t_ms() -> bytes:
        last = max(b.last_drive_t, 0)
        return u32(last if r() < 0.2 else last + rng.choice((10, 20, 2000, rng.randrange(1 << 32))))

    def adc() -> bytes:
        return b"".join(u16(rng.choice((0, 80, 500, 920, 1023, rng.randrange(1100)))) for _ in range(4))

    if t == MsgType.SENSORS:
        payload = t_ms() + adc()
    elif t == MsgType.TEACH:
        payload = t_ms() + adc() + bytes([rng.randrange(6)])
    elif t == MsgType.SET_MODE:
        payload = bytes([rng.choice((0, 0, 1, 2, 3, 3, 1, rng.randrange(256)))])
    elif t == MsgType.HOMED:
        payload = t_ms()
    elif t == MsgType.PING:
        payload = u32(rng.randrange(1 << 32))
    elif t == MsgType.CFG_BEGIN:
        payload = u16(rng.choice((IMAGE_SIZE, rng.randrange(200)))) + u32(rng.randrange(1 << 32))
    elif t == MsgType.CFG_DATA:
        up = b.upload
        offset = up.received if up is not None and r() < 0.7 else rng.randrange(300)
        payload = u16(offset) + bytes(rng.randrange(256) for _ in range(rng.randint(0, 60)))
    elif t == MsgType.CFG_READ:
        payload = u16(rng.randrange(120)) + bytes([rng.randrange(256)])
    elif t == MsgType.KB_READ:
        payload = bytes([rng.randrange(5)]) + u16(rng.randrange(6)) + bytes([rng.randrange(70)])
    elif t == MsgType.KB_WRITE:
        table = rng.randrange(5)
        n = rng.randint(0, 5)
        if r() < 0.6:
            words = [random_valid_word(rng, table in (0, 1)) for _ in range(n)]
        else:  # 12-bit words, most of them no DJSM word at all, and a few wider ones
            words = [rng.randrange(1, 1 << (12 if r() < 0.9 else 16)) for _ in range(n)]
        payload = bytes([table]) + b"".join(u16(w) for w in words)
    else:  # the empty commands and requests
        payload = b"" if r() < 0.9 else bytes([rng.randrange(256)])
    return t, payload


# --- the fuzz -----------------------------------------------------------------------------


def test_thousands_of_frames_with_a_good_crc_are_answered_as_design_says(client: RawClient) -> None:
    rng = random.Random(20240606)
    SEEN.clear()
    shadow = FrameDecoder()
    before_map = client.board.memory_map()
    changed_by_commands = 0
    n = 6000
    for i in range(n):
        kind = rng.random()
        if kind < 0.3:  # any type byte, any length
            t = rng.randrange(256)
            payload = bytes(rng.randrange(256) for _ in range(rng.choice((0, 1, 2, 4, rng.randint(0, MAX_PAYLOAD_SIZE)))))
        elif kind < 0.45:  # a host type with a random payload
            t = rng.choice(sorted(HOST_TYPES))
            payload = bytes(rng.randrange(256) for _ in range(rng.randint(0, 20)))
        else:
            t, payload = well_formed(rng, client)
        data = encode_frame(t, rng.randrange(256), payload)
        before = client.board.kb.snapshot()
        assert feed_checked(client, shadow, data, rng) == 1
        changed_by_commands += client.board.kb.snapshot() != before
        if i == n // 3:  # one whole upload whose CRC-32 does not match: COMMIT answers BAD_CRC
            image = FirmwareConfig(seed=98).to_image()
            for msg in (SetMode(Mode.IDLE), CfgBegin(len(image), crc32(image) ^ 1), CfgData(0, image), CfgCommit()):
                assert feed_checked(client, shadow, encode_message(msg, rng.randrange(256)), rng) == 1
            assert client.board.config.seed != 98
        if i == n // 2:  # one genuine upload among them: a valid COMMIT, then its reboot
            image = FirmwareConfig(seed=99).to_image()
            for msg in (SetMode(Mode.IDLE), CfgBegin(len(image), crc32(image)), CfgData(0, image), CfgCommit()):
                assert feed_checked(client, shadow, encode_message(msg, rng.randrange(256)), rng) == 1
            assert client.board.config.seed == 99
    assert client.board.memory_map() == before_map
    assert changed_by_commands > 20, "the fuzz reached the handlers that change the tables"
    codes = {kind for (_, kind) in SEEN}
    for code in (NackCode.BAD_LENGTH, NackCode.UNKNOWN_TYPE, NackCode.BAD_STATE, NackCode.OUT_OF_RANGE,
                 NackCode.BAD_CRC, NackCode.BUSY):
        assert f"NACK {code}" in codes, f"no frame provoked NACK {code}: {sorted(codes)}"
    for t in HOST_TYPES:
        answered = {kind for (typ, kind) in SEEN if typ == t and not kind.startswith("NACK")}
        assert answered, f"no {t.name} got through to its handler"
    assert client.board.nacks > n // 4
    # Still a working robot.
    assert client.send(Ping(5)) == [Pong(5)]


def test_thousands_of_raw_byte_streams_are_dropped_or_answered_never_a_crash(client: RawClient) -> None:
    rng = random.Random(77)
    shadow = FrameDecoder()
    client.send(SetMode(Mode.LEARN_RL))
    before = state(client)
    accepted = 0
    for _ in range(3000):
        zeros = rng.choice((0.0, 0.01, 0.05, 0.3))
        n = rng.choice((1, 3, rng.randint(1, 80), rng.randint(100, 700)))
        data = bytes(0 if rng.random() < zeros else rng.randrange(1, 256) for _ in range(n))
        accepted += feed_checked(client, shadow, data, rng)
    # Resynchronised: after the noise a delimiter and a frame get their answer.
    assert client.bytes(b"\x00" + encode_frame(MsgType.PING, 1, (9).to_bytes(4, "little"))) == [Pong(9)]
    bad = client.board.decoder.stats
    assert bad.dropped_frames > 1000 and bad.bytes_in > 300000
    assert bad.too_long > 0 and bad.too_short > 0 and bad.bad_cobs > 0 and bad.bad_crc > 0
    if accepted == 0:
        after = state(client)
        assert after == before, "noise changed the learning robot"
    assert client.board.memory_map() == mm.format_map(client.board.config.capacity)


def test_frames_with_a_few_bits_flipped_are_dropped_and_change_nothing(client: RawClient) -> None:
    """CRC-16/IBM-3740 catches every error of up to 3 bits in a body this short: a body
    so damaged is never taken.  Flips on the wire, where a code byte or a delimiter
    may be hit, are mostly dropped too; what gets through is answered as DESIGN says."""
    rng = random.Random(3)
    shadow = FrameDecoder()
    client.send(SetMode(Mode.LEARN_RL))
    bodies = [build_body(MsgType.SENSORS, s, (1000 * s).to_bytes(4, "little") + bytes(8)) for s in range(50)]
    bodies += [build_body(MsgType.SET_MODE, s, bytes([3])) for s in range(50)]
    bodies += [build_body(MsgType.KB_CLEAR, s, b"") for s in range(50)]
    dropped = client.board.decoder.stats.dropped_frames
    before = state(client)
    damaged = 0
    for _ in range(2000):
        body = bytearray(rng.choice(bodies))
        for i in rng.sample(range(8 * len(body)), rng.randint(1, 3)):
            body[i // 8] ^= 1 << (i % 8)
        damaged += 1
        assert feed_checked(client, shadow, cobs.encode(bytes(body)) + b"\x00", rng) == 0
    assert client.board.decoder.stats.dropped_frames - dropped == damaged
    assert state(client) == before
    taken = 0
    for _ in range(2000):
        wire = bytearray(cobs.encode(rng.choice(bodies)) + b"\x00")
        for i in rng.sample(range(8 * len(wire)), rng.randint(1, 3)):
            wire[i // 8] ^= 1 << (i % 8)
        taken += feed_checked(client, shadow, b"\x00" + bytes(wire) + b"\x00", rng)
    assert taken < 20
