"""Every NACK code, provoked with raw frames over a real pty to the firmware as its own process.

Each case is a list of frames: all but the last must be ACKed (or answered), the last is
NACKed with the expected code and names the frame's type and seq.  After each case the
config that was active before is still active, with the same CRC.
"""

from __future__ import annotations

import struct

import pytest

from firmware_model import memory_map as mm
from host.runtime.firmware_process import Command, FirmwareProcess
from host.runtime.link import Link
from protocol import (
    Ack,
    CfgBegin,
    CfgCommit,
    CfgData,
    CfgRead,
    FirmwareConfig,
    Hello,
    HelloReq,
    KbClear,
    KbRead,
    KbTable,
    KbWrite,
    Message,
    Mode,
    MsgType,
    Nack,
    NackCode,
    SetMode,
    Teach,
    crc32,
    encode_frame,
    encode_payload,
)
from protocol.config_image import IMAGE_SIZE

Raw = tuple[int, bytes]  # (type, payload) as it goes on the wire


def raw(msg: Message) -> Raw:
    return int(msg.TYPE), encode_payload(msg)


def resign(image: bytearray) -> bytes:
    image[-4:] = struct.pack("<I", crc32(bytes(image[:-4])))
    return bytes(image)


def upload_frames(image: bytes, crc: int | None = None) -> list[Raw]:
    frames = [raw(CfgBegin(len(image), crc32(image) if crc is None else crc))]
    frames += [raw(CfgData(off, image[off : off + 64])) for off in range(0, len(image), 64)]
    return frames + [raw(CfgCommit())]


DEFAULT = FirmwareConfig().to_image()
BAD_MODE = bytearray(DEFAULT)
BAD_MODE[7] = 9  # boot_mode 9, CRC made valid again
BAD_THRESHOLD = bytearray(DEFAULT)
BAD_THRESHOLD[68:70] = struct.pack("<H", 1024)  # threshold_on[1] = 1024 (offset 68 of the image)
BAD_MAGIC = bytearray(DEFAULT)
BAD_MAGIC[0:4] = b"DJCX"
HUGE = FirmwareConfig(capacity=(300, 300, 300, 300)).to_image()
TINY = FirmwareConfig(capacity=(2, 2, 2, 2)).to_image()

CASES = [
    # (name, frames, NACK code of the last frame)
    ("wrong length SET_MODE", [(MsgType.SET_MODE, b"\x01\x02")], NackCode.BAD_LENGTH),
    ("wrong length SENSORS", [(MsgType.SENSORS, bytes(11))], NackCode.BAD_LENGTH),
    ("wrong length HELLO_REQ", [(MsgType.HELLO_REQ, b"\x00")], NackCode.BAD_LENGTH),
    ("empty CFG_DATA", [raw(CfgBegin(IMAGE_SIZE, 0)), (MsgType.CFG_DATA, b"\x00\x00")], NackCode.BAD_LENGTH),
    ("unknown type", [(0x7F, b"abc")], NackCode.UNKNOWN_TYPE),
    ("a type only the firmware sends", [(MsgType.DRIVE, bytes(10))], NackCode.UNKNOWN_TYPE),
    ("data before begin", [raw(CfgData(0, DEFAULT[:32]))], NackCode.BAD_STATE),
    ("commit before begin", [raw(CfgCommit())], NackCode.BAD_STATE),
    ("commit before all bytes", upload_frames(DEFAULT)[:2] + [raw(CfgCommit())], NackCode.BAD_STATE),
    ("teach outside teacher mode", [raw(Teach(5, (0, 0, 0, 0), 1))], NackCode.BAD_STATE),
    ("begin size beyond the slot", [raw(CfgBegin(mm.SLOT_IMAGE_MAX + 1, 0))], NackCode.OUT_OF_RANGE),
    ("data beyond the size", [raw(CfgBegin(IMAGE_SIZE, 0)), raw(CfgData(IMAGE_SIZE - 4, b"12345"))],
     NackCode.OUT_OF_RANGE),
    ("data leaving a gap", [raw(CfgBegin(IMAGE_SIZE, 0)), raw(CfgData(10, b"x"))], NackCode.OUT_OF_RANGE),
    ("read beyond the image", [raw(CfgRead(IMAGE_SIZE - 1, 2))], NackCode.OUT_OF_RANGE),
    ("kb read beyond the table", [raw(KbRead(KbTable.POS_EXAMPLES, 1, 4))], NackCode.OUT_OF_RANGE),
    ("mode out of range", [(MsgType.SET_MODE, b"\x09")], NackCode.OUT_OF_RANGE),
    ("crc mismatch at commit", upload_frames(DEFAULT, crc=crc32(DEFAULT) ^ 1), NackCode.BAD_CRC),
    ("field out of range, valid crc", upload_frames(resign(BAD_MODE)), NackCode.BAD_IMAGE),
    ("threshold out of range, valid crc", upload_frames(resign(BAD_THRESHOLD)), NackCode.BAD_IMAGE),
    ("bad magic, valid crc", upload_frames(resign(BAD_MAGIC)), NackCode.BAD_IMAGE),
    ("capacities beyond the part", upload_frames(HUGE), NackCode.MEMORY_FULL),
    ("kb write into a full table", upload_frames(TINY) + [raw(KbWrite(KbTable.POS_HYPOTHESES, (0x101, 0x102, 0x104)))],
     NackCode.MEMORY_FULL),
    ("begin while learning", [raw(SetMode(Mode.LEARN_RL)), raw(CfgBegin(IMAGE_SIZE, 0))], NackCode.BUSY),
    ("kb clear while learning", [raw(SetMode(Mode.LEARN_TEACHER)), raw(KbClear())], NackCode.BUSY),
]


def answer(link: Link, type_code: int, payload: bytes, seq: int) -> Message:
    """Write one raw frame and wait for the ACK or NACK that names it."""
    link.port.write(encode_frame(type_code, seq, payload))

    reply = link.wait_for(lambda m: isinstance(m, (Ack, Nack)) and (m.acked_type, m.acked_seq) == (type_code, seq),
                          5.0)
    assert reply is not None, f"no answer to frame type 0x{type_code:02X}"
    return reply


def active_crc(link: Link) -> int:
    hello = link.ask(HelloReq(), Hello)
    return hello.config_crc  # type: ignore[attr-defined]


@pytest.mark.parametrize("name, frames, code", CASES, ids=[c[0] for c in CASES])
def test_nack_over_a_real_pty(flash_path, name: str, frames: list[Raw], code: NackCode,
                              firmware_command: Command | None) -> None:
    with FirmwareProcess(flash_path, command=firmware_command) as link:
        before = active_crc(link)
        for i, (type_code, payload) in enumerate(frames):
            seq = 100 + i
            reply = answer(link, type_code, payload, seq)
            if i < len(frames) - 1:
                assert isinstance(reply, Ack), (i, reply)
                if type_code == MsgType.CFG_COMMIT:  # a good commit reboots: its HELLO follows
                    link.wait_for(lambda m: isinstance(m, Hello), 5.0)
                    before = active_crc(link)
        assert isinstance(reply, Nack), reply
        assert (reply.acked_type, reply.acked_seq, reply.code) == (type_code, seq, code)
        assert active_crc(link) == before  # nothing that was committed is lost
        assert before in (crc32(DEFAULT[:-4]), crc32(TINY[:-4]))
