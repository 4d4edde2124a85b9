"""The board over an in-memory port: boot, NACK codes, repeats, upload, robustness."""

from __future__ import annotations

import random
from collections.abc import Iterator
from pathlib import Path

import pytest

from firmware_model import memory_map as mm
from protocol import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    CfgRead,
    Drive,
    FirmwareConfig,
    FlashStatus,
    Hello,
    KbItems,
    KbRead,
    KbTable,
    KbWrite,
    Mode,
    MsgType,
    Nack,
    NackCode,
    Ping,
    Pong,
    Sensors,
    SetMode,
    StatusReq,
    Telemetry,
    crc32,
    encode_frame,
)
from protocol.config_image import IMAGE_SIZE

from fwharness import RawClient


@pytest.fixture
def client(flash_path: Path) -> Iterator[RawClient]:
    c = RawClient(flash_path)
    yield c
    c.close()


def only(msgs: list, cls: type) -> object:
    found = [m for m in msgs if isinstance(m, cls)]
    assert len(found) == 1, msgs
    return found[0]


def nack_code(msgs: list) -> int:
    return only(msgs, Nack).code  # type: ignore[attr-defined]


def test_hello_at_boot_fits_the_part(client: RawClient) -> None:
    hello = only(client.boot_messages, Hello)
    assert hello.proto_version == 1
    assert hello.ram_total == 2048 and hello.eeprom_total == 1024
    assert hello.ram_used == mm.ram_used(FirmwareConfig().capacity) <= 2048
    assert hello.eeprom_used == mm.eeprom_used(FirmwareConfig().capacity) <= 1024
    assert hello.config_crc == crc32(FirmwareConfig().to_image()[:-4])
    assert hello.mode == Mode.IDLE


def test_fresh_flash_file_holds_the_default_config(flash_path: Path) -> None:
    c = RawClient(flash_path)
    c.close()
    data = flash_path.read_bytes()
    assert len(data) == mm.EEPROM_TOTAL
    image = data[mm.SLOT_HEADER : mm.SLOT_HEADER + IMAGE_SIZE]
    assert FirmwareConfig.from_image(image) == FirmwareConfig()


def test_ping(client: RawClient) -> None:
    assert only(client.send(Ping(0xDEADBEEF)), Pong).nonce == 0xDEADBEEF  # type: ignore[attr-defined]


def test_nack_bad_length(client: RawClient) -> None:
    assert nack_code(client.raw(MsgType.SET_MODE, b"\x01\x02")) == NackCode.BAD_LENGTH
    assert nack_code(client.raw(MsgType.SENSORS, b"\x00" * 11)) == NackCode.BAD_LENGTH


def test_nack_unknown_type(client: RawClient) -> None:
    msgs = client.raw(0x7F, b"abc", seq=42)
    nack = only(msgs, Nack)
    assert (nack.acked_type, nack.acked_seq, nack.code) == (0x7F, 42, NackCode.UNKNOWN_TYPE)  # type: ignore[attr-defined]
    # A type the firmware itself sends is not a command it takes.
    assert nack_code(client.raw(MsgType.DRIVE, b"\x00" * 10)) == NackCode.UNKNOWN_TYPE


def test_nack_bad_state(client: RawClient) -> None:
    assert nack_code(client.send(CfgData(0, b"x"))) == NackCode.BAD_STATE
    assert nack_code(client.send(CfgCommit())) == NackCode.BAD_STATE


def test_nack_out_of_range(client: RawClient) -> None:
    assert nack_code(client.send(CfgBegin(mm.SLOT_IMAGE_MAX + 1, 0))) == NackCode.OUT_OF_RANGE
    assert nack_code(client.send(CfgRead(IMAGE_SIZE - 1, 2))) == NackCode.OUT_OF_RANGE
    assert nack_code(client.send(KbRead(KbTable.POS_EXAMPLES, 1, 4))) == NackCode.OUT_OF_RANGE
    assert nack_code(client.raw(MsgType.SET_MODE, b"\x09")) == NackCode.OUT_OF_RANGE
    client.send(CfgBegin(IMAGE_SIZE, 0))
    assert nack_code(client.send(CfgData(10, b"x"))) == NackCode.OUT_OF_RANGE  # a gap


def upload(client: RawClient, image: bytes, crc: int | None = None) -> list:
    only(client.send(CfgBegin(len(image), crc32(image) if crc is None else crc)), Ack)
    for off in range(0, len(image), 50):
        only(client.send(CfgData(off, image[off : off + 50])), Ack)
    return client.send(CfgCommit())


def test_nack_bad_crc_keeps_old_config(client: RawClient) -> None:
    old = only(client.send(StatusReq()), Telemetry)
    image = FirmwareConfig(seed=99).to_image()
    assert nack_code(upload(client, image, crc=crc32(image) ^ 1)) == NackCode.BAD_CRC
    hello = only(client.send(Ping(1)) and client.raw(MsgType.HELLO_REQ), Hello)
    assert hello.config_crc == crc32(FirmwareConfig().to_image()[:-4])
    assert old.flash_status == FlashStatus.FORMATTED  # a new flash file was made


def patch_image(field_offset: int, value: bytes) -> bytes:
    """A default image with one field changed and a correct CRC-32."""
    image = bytearray(FirmwareConfig().to_image())
    image[field_offset : field_offset + len(value)] = value
    body = bytes(image[:-4])
    return body + crc32(body).to_bytes(4, "little")


def test_nack_bad_image_field_out_of_range(client: RawClient) -> None:
    bad_mode = patch_image(7, b"\x09")  # boot_mode 9
    assert nack_code(upload(client, bad_mode)) == NackCode.BAD_IMAGE
    bad_magic = patch_image(0, b"XXXX")
    assert nack_code(upload(client, bad_magic)) == NackCode.BAD_IMAGE


def test_nack_memory_full(client: RawClient) -> None:
    huge = FirmwareConfig(capacity=(300, 300, 300, 300)).to_image()
    assert nack_code(upload(client, huge)) == NackCode.MEMORY_FULL
    # A knowledge base table that fills up over the link.
    small = FirmwareConfig(capacity=(2, 2, 2, 2)).to_image()
    msgs = upload(client, small)
    only(msgs, Ack)
    assert only(msgs, Hello).config_crc == crc32(small[:-4])
    assert nack_code(client.send(KbWrite(KbTable.POS_HYPOTHESES, (0x101, 0x102, 0x104)))) == NackCode.MEMORY_FULL
    items = only(client.send(KbRead(KbTable.POS_HYPOTHESES, 0, 8)), KbItems)
    assert items.words == (0x101, 0x102)  # type: ignore[attr-defined]


def test_nack_busy_while_learning(client: RawClient) -> None:
    only(client.send(SetMode(Mode.LEARN_RL)), Ack)
    assert nack_code(client.send(CfgBegin(IMAGE_SIZE, 0))) == NackCode.BUSY


def test_upload_switches_config_and_reads_back(client: RawClient) -> None:
    config = FirmwareConfig(seed=1234, target="P1 OR P3")
    image = config.to_image()
    msgs = upload(client, image)
    assert only(msgs, Ack).acked_type == MsgType.CFG_COMMIT  # type: ignore[attr-defined]
    assert only(msgs, Hello).config_crc == crc32(image[:-4])  # type: ignore[attr-defined]
    got = b""
    while len(got) < IMAGE_SIZE:
        got += only(client.send(CfgRead(len(got), min(40, IMAGE_SIZE - len(got)))), CfgBytes).data  # type: ignore[attr-defined]
    assert got == image


def test_repeated_t_ms_is_a_repeat_not_a_tick(client: RawClient) -> None:
    only(client.send(SetMode(Mode.LEARN_RL)), Ack)
    first = only(client.send(Sensors(10, (100, 100, 100, 100))), Drive)
    again = only(client.send(Sensors(10, (100, 900, 100, 100))), Drive)
    assert again == first
    assert client.board.learner.unknown_states == 1


def test_garbage_then_a_good_frame(client: RawClient) -> None:
    rng = random.Random(5)
    junk = bytes(rng.randrange(1, 256) for _ in range(500))
    msgs = client.bytes(junk + b"\x00" + encode_frame(MsgType.PING, 3, (7).to_bytes(4, "little")))
    assert only(msgs, Pong).nonce == 7  # type: ignore[attr-defined]
    status = only(client.send(StatusReq()), Telemetry)
    assert status.rx_bad_frames >= 1  # type: ignore[attr-defined]


def test_random_frames_never_crash_and_leave_tables_alone(client: RawClient) -> None:
    rng = random.Random(11)
    before = client.board.kb.snapshot()
    changing = {MsgType.KB_WRITE, MsgType.KB_CLEAR, MsgType.CFG_COMMIT, MsgType.SET_MODE, MsgType.SENSORS,
                MsgType.TEACH, MsgType.CFG_BEGIN, MsgType.CFG_DATA, MsgType.HOMED, MsgType.KB_SAVE}
    for _ in range(3000):
        t = rng.choice([rng.randrange(256)] + [int(m) for m in MsgType if m not in changing])
        payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        client.raw(t, payload)
    assert client.board.kb.snapshot() == before
    assert client.board.learner.mode == Mode.IDLE
    assert only(client.send(Ping(9)), Pong).nonce == 9  # type: ignore[attr-defined]
