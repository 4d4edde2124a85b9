"""Config upload under faults: lost and NACKed chunks, a lost ACK or HELLO, refusals.

The firmware runs in process on an in-memory port wrapped by a port that can drop or
rewrite chosen frames in either direction (re-framed with a valid CRC, so the
firmware really answers them), which makes every fault exact and repeatable.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

import firmware_model
from host.errors import LinkError, NackError, UsageError
from host.runtime import flasher
from host.runtime.link import Link
from host.runtime.transports.memory import MemoryEnd, memory_pair
from protocol import (
    IMAGE_SIZE,
    CfgData,
    FirmwareConfig,
    Frame,
    FrameDecoder,
    Hello,
    HelloReq,
    KbItems,
    KbRead,
    KbSave,
    KbTable,
    KbWrite,
    Mode,
    MsgType,
    NackCode,
    SetMode,
    decode_payload,
    encode_frame,
    encode_payload,
)

#: What to do with a frame: None keeps it, b"" drops it, other bytes go instead.
Rule = Callable[[Frame], bytes | None]
NEW = FirmwareConfig(seed=4242, target="P1 OR P3")


class FaultyPort:
    """The host end of a memory pair, with rules applied to frames each way."""

    def __init__(self, inner: MemoryEnd) -> None:
        self.inner = inner
        self.timeout = inner.timeout
        self.outgoing: Rule = lambda f: None
        self.incoming: Rule = lambda f: None
        self.sent: list[Frame] = []
        self._tx, self._rx = FrameDecoder(), FrameDecoder()

    def write(self, data: bytes) -> int:
        for frame in self._tx.feed(data):
            self.sent.append(frame)
            out = self.outgoing(frame)
            self.inner.write(encode_frame(frame.type, frame.seq, frame.payload) if out is None else out)
        return len(data)

    def read_available(self, wait: bool) -> bytes:
        out = b""
        for frame in self._rx.feed(self.inner.read_available(wait)):
            got = self.incoming(frame)
            out += encode_frame(frame.type, frame.seq, frame.payload) if got is None else got
        return out

    def close(self) -> None:
        self.inner.close()

    def count(self, type_code: int) -> int:
        return sum(f.type == type_code for f in self.sent)


class Rig:
    def __init__(self, flash: Path) -> None:
        host, fw = memory_pair()
        self.board = firmware_model.boot(fw, str(flash))
        self.port = FaultyPort(host)
        self.link = Link(self.port, pump=self.board.poll)  # type: ignore[arg-type]
        self.link.drain()

    def crc(self) -> int:
        hello = self.link.ask(HelloReq(), Hello)
        return hello.config_crc  # type: ignore[attr-defined]

    def close(self) -> None:
        self.board.flash.close()


@pytest.fixture
def rig(flash_path: Path) -> Iterator[Rig]:
    r = Rig(flash_path)
    yield r
    r.close()


def crc_of(config: FirmwareConfig) -> int:
    return flasher.config_crc(config.to_image())


def chunk_at(offset: int, times: int, rewrite: Callable[[CfgData], CfgData | None]) -> Rule:
    """Send ``rewrite(chunk)`` (None: nothing) for the first ``times`` CFG_DATA frames at ``offset``."""
    left = [times]

    def rule(frame: Frame) -> bytes | None:
        if frame.type == MsgType.CFG_DATA and left[0] > 0:
            msg = decode_payload(frame.type, frame.payload)
            assert isinstance(msg, CfgData)
            if msg.offset == offset:
                left[0] -= 1
                new = rewrite(msg)
                # Same seq: the firmware's answer must name the frame the link sent.
                return b"" if new is None else encode_frame(frame.type, frame.seq, encode_payload(new))
        return None

    return rule


def gap(msg: CfgData) -> CfgData:
    """The chunk moved past the end of what was received: the firmware NACKs it 4."""
    return CfgData(msg.offset + 40, msg.data)


def test_clean_upload_reports_progress_and_the_new_crc(rig: Rig) -> None:
    seen: list[tuple[int, int]] = []
    stats = flasher.UploadStats()
    hello = flasher.upload(rig.link, NEW, progress=lambda d, t: seen.append((d, t)), stats=stats)
    assert hello.config_crc == crc_of(NEW) != crc_of(FirmwareConfig())
    assert seen == [(32, 112), (64, 112), (96, 112), (112, 112)] and IMAGE_SIZE == 112
    assert (stats.chunks, stats.resends, stats.restarts, stats.nacks) == (4, 0, 0, [])
    assert rig.crc() == crc_of(NEW)


def test_a_nacked_chunk_is_sent_again(rig: Rig) -> None:
    rig.port.outgoing = chunk_at(32, 2, gap)
    stats = flasher.UploadStats()
    flasher.upload(rig.link, NEW, stats=stats)
    assert stats.nacks == [NackCode.OUT_OF_RANGE] * 2
    assert (stats.resends, stats.restarts) == (2, 0)
    assert rig.port.count(MsgType.CFG_BEGIN) == 1
    assert rig.crc() == crc_of(NEW)


def test_a_chunk_nacked_every_time_starts_the_upload_over_once(rig: Rig) -> None:
    rig.port.outgoing = chunk_at(64, flasher.CHUNK_RETRIES + 1, gap)
    stats = flasher.UploadStats()
    progress: list[int] = []
    flasher.upload(rig.link, NEW, stats=stats, progress=lambda d, t: progress.append(d))
    assert (stats.resends, stats.restarts) == (flasher.CHUNK_RETRIES, 1)
    assert rig.port.count(MsgType.CFG_BEGIN) == 2
    assert progress == [32, 64, 0, 32, 64, 96, IMAGE_SIZE]
    assert rig.crc() == crc_of(NEW)


def test_an_upload_that_cannot_get_through_gives_up_and_keeps_the_old_config(rig: Rig) -> None:
    rig.link.command(KbWrite(KbTable.POS_HYPOTHESES, (0x101, 0x202)))
    rig.link.command(KbSave())
    rig.port.outgoing = chunk_at(0, 100, gap)
    with pytest.raises(LinkError, match=r"refused 4 times \(NACK 4 .*also after starting over.*previous config"):
        flasher.upload(rig.link, NEW)
    assert rig.port.count(MsgType.CFG_BEGIN) == 2
    assert rig.port.count(MsgType.CFG_COMMIT) == 0
    assert rig.crc() == crc_of(FirmwareConfig())
    items = rig.link.ask(KbRead(KbTable.POS_HYPOTHESES, 0, 8), KbItems)
    assert items.words == (0x101, 0x202)  # type: ignore[attr-defined]


def test_a_lost_chunk_is_resent_by_the_link(rig: Rig) -> None:
    rig.port.outgoing = chunk_at(96, 1, lambda msg: None)
    stats = flasher.UploadStats()
    flasher.upload(rig.link, NEW, stats=stats)
    assert rig.link.stats.retries >= 1
    assert (stats.resends, stats.restarts, stats.nacks) == (0, 0, [])
    assert rig.crc() == crc_of(NEW)


def test_a_chunk_damaged_past_the_frame_crc_is_caught_at_commit_and_sent_again(rig: Rig) -> None:
    def flip(msg: CfgData) -> CfgData:
        return CfgData(msg.offset, bytes([msg.data[0] ^ 0x40]) + msg.data[1:])

    rig.port.outgoing = chunk_at(32, 1, flip)
    stats = flasher.UploadStats()
    flasher.upload(rig.link, NEW, stats=stats)
    assert stats.nacks == [NackCode.BAD_CRC]
    assert stats.restarts == 1
    assert rig.crc() == crc_of(NEW)


def drop_first(type_code: int, acked: int | None = None) -> Rule:
    done = [False]

    def rule(frame: Frame) -> bytes | None:
        if not done[0] and frame.type == type_code and (acked is None or frame.payload[0] == acked):
            done[0] = True
            return b""
        return None

    return rule


def test_a_lost_commit_ack_is_recognised_by_the_hello_that_follows(rig: Rig) -> None:
    rig.port.incoming = drop_first(MsgType.ACK, MsgType.CFG_COMMIT)
    stats = flasher.UploadStats()
    hello = flasher.upload(rig.link, NEW, stats=stats)
    assert hello.config_crc == crc_of(NEW)
    assert stats.nacks == [NackCode.BAD_STATE]  # the resent COMMIT met the rebooted firmware
    assert stats.restarts == 0


def test_a_lost_hello_is_asked_for(rig: Rig) -> None:
    rig.port.incoming = drop_first(MsgType.HELLO)
    hello = flasher.upload(rig.link, NEW)
    assert hello.config_crc == crc_of(NEW)
    assert rig.port.count(MsgType.HELLO_REQ) == 1


def test_capacities_the_part_cannot_hold_are_refused_not_retried(rig: Rig) -> None:
    huge = FirmwareConfig(capacity=(300, 300, 300, 300))
    with pytest.raises(NackError, match=r"CFG_COMMIT: NACK 7 \(memory full.*previous config stays active") as info:
        flasher.upload(rig.link, huge)
    assert info.value.code == NackCode.MEMORY_FULL
    assert rig.port.count(MsgType.CFG_BEGIN) == 1
    assert rig.crc() == crc_of(FirmwareConfig())


def test_a_learning_robot_refuses_the_upload(rig: Rig) -> None:
    rig.link.command(SetMode(Mode.LEARN_RL))
    with pytest.raises(NackError, match=r"CFG_BEGIN: NACK 8 \(busy: the robot is learning") as info:
        flasher.upload(rig.link, NEW)
    assert info.value.code == NackCode.BUSY
    assert rig.crc() == crc_of(FirmwareConfig())


def test_chunk_size_is_checked(rig: Rig) -> None:
    with pytest.raises(UsageError, match="1..200"):
        flasher.upload(rig.link, NEW, chunk=201)
    assert rig.port.count(MsgType.CFG_BEGIN) == 0
