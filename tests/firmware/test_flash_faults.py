"""A damaged flash file: truncated, bits flipped, writes torn.  The firmware always boots,
reports what it found (TELEMETRY flash_status), runs on the newest intact copy or the
factory defaults, and never uses a damaged region.

The flash under test holds two committed configs and two saved knowledge bases:
slot A the factory config (generation 1), slot B the config NEW (generation 2), KB copy
A the base OLD_KB (generation 1), KB copy B the base NEW_KB (generation 2).
"""

from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_model import memory_map as mm
from fwharness import RawClient
from host.runtime.firmware_process import Command, FirmwareProcess
from host.runtime.kb_tools import read_kb, status
from protocol import (
    Ack,
    CfgBegin,
    CfgCommit,
    CfgData,
    FirmwareConfig,
    FlashStatus,
    Hello,
    KbClear,
    KbSave,
    KbTable,
    KbWrite,
    StatusReq,
    Telemetry,
    crc32,
)

NEW = FirmwareConfig(seed=77, target="P1 OR P4", timeout_ms=1500)
OLD_KB = ((), (), (0x101, 0x202), ())
NEW_KB = ((), (), (0x101, 0x202, 0x404), (0x881,))
DEFAULT_CRC = crc32(FirmwareConfig().to_image()[:-4])
NEW_CRC = crc32(NEW.to_image()[:-4])

SLOT_A, SLOT_B = mm.SLOT_A_OFFSET, mm.SLOT_B_OFFSET
KB_A, KB_B = mm.KB_A_OFFSET, mm.KB_B_OFFSET
IMAGE = mm.SLOT_HEADER  # the image starts after the slot header


def kb_bytes(tables: tuple[tuple[int, ...], ...]) -> int:
    return mm.KB_HEADER + mm.WORD_BYTES * sum(len(t) for t in tables) + mm.KB_TRAILER


def only(msgs: list, cls: type) -> object:
    found = [m for m in msgs if isinstance(m, cls)]
    assert len(found) == 1, msgs
    return found[0]


def upload(client: RawClient, config: FirmwareConfig) -> list:
    image = config.to_image()
    only(client.send(CfgBegin(len(image), crc32(image))), Ack)
    only(client.send(CfgData(0, image)), Ack)
    return client.send(CfgCommit())


def save(client: RawClient, kb: tuple[tuple[int, ...], ...]) -> None:
    only(client.send(KbClear()), Ack)
    for table, words in zip(KbTable, kb):
        if words:
            only(client.send(KbWrite(table, words)), Ack)
    only(client.send(KbSave()), Ack)


@pytest.fixture(scope="module")
def golden(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("golden") / "robot.flash"
    c = RawClient(path)
    only(upload(c, NEW), Ack)
    save(c, OLD_KB)
    save(c, NEW_KB)
    c.close()
    return path.read_bytes()


class Booted:
    """What a board booting on a flash file says and runs with."""

    def __init__(self, path: Path) -> None:
        c = RawClient(path)
        try:
            self.hello = only(c.boot_messages, Hello)
            self.status = only(c.send(StatusReq()), Telemetry).flash_status  # type: ignore[attr-defined]
            self.kb = c.board.kb.snapshot()
            self.config = c.board.config
        finally:
            c.close()


def boot_on(path: Path, data: bytes) -> Booted:
    path.write_bytes(data)
    return Booted(path)


def test_the_golden_flash_is_what_it_should_be(golden: bytes, flash_path: Path) -> None:
    b = boot_on(flash_path, golden)
    assert len(golden) == mm.EEPROM_TOTAL
    assert (b.hello.config_crc, b.status, b.kb) == (NEW_CRC, FlashStatus.OK, NEW_KB)  # type: ignore[attr-defined]


def expected_after_cut(cut: int) -> tuple[int, tuple, int]:
    """(config CRC, KB, flash_status) for a file cut to ``cut`` bytes."""
    status = FlashStatus.FORMATTED
    if cut == 0:  # an empty file is a new robot: formatted, nothing else to say
        return DEFAULT_CRC, ((), (), (), ()), status
    if cut >= SLOT_B + IMAGE + len(NEW.to_image()):
        crc = NEW_CRC
    else:
        crc = DEFAULT_CRC
        if SLOT_B < cut:  # slot B begun but cut short: damaged; cut at its start: just erased
            status |= FlashStatus.SLOT_B_BAD
        if cut < SLOT_A + IMAGE + len(FirmwareConfig().to_image()):
            # Slot A gone or damaged: no valid config is left; the fresh-file path rewrites slot A.
            status |= FlashStatus.NO_VALID_CONFIG
            if SLOT_A < cut:
                status |= FlashStatus.SLOT_A_BAD
    if cut >= KB_B + kb_bytes(NEW_KB):
        kb = NEW_KB
    else:
        if KB_B < cut:
            status |= FlashStatus.KB_BAD
        if cut >= KB_A + kb_bytes(OLD_KB):
            kb = OLD_KB
        else:
            kb = ((), (), (), ())
            if KB_A < cut:
                status |= FlashStatus.KB_BAD
    return crc, kb, status


CUTS = [0, 1, 7, 8, 60, SLOT_B, SLOT_B + 5, SLOT_B + 100, KB_A, KB_A + 10, KB_A + kb_bytes(OLD_KB),
        KB_B, KB_B + 3, KB_B + kb_bytes(NEW_KB) - 1, KB_B + kb_bytes(NEW_KB), 1023]


@pytest.mark.parametrize("cut", CUTS)
def test_a_truncated_file_boots_on_the_last_good_copies(golden: bytes, flash_path: Path, cut: int) -> None:
    b = boot_on(flash_path, golden[:cut])
    crc, kb, status = expected_after_cut(cut)
    assert b.hello.config_crc == crc  # type: ignore[attr-defined]
    assert b.kb == kb
    assert b.status == status, (cut, b.status, status)
    assert flash_path.stat().st_size == mm.EEPROM_TOTAL


def test_a_file_too_long_is_cut_to_size_and_keeps_its_contents(golden: bytes, flash_path: Path) -> None:
    b = boot_on(flash_path, golden + b"\x00" * 100)
    assert (b.hello.config_crc, b.kb, b.status) == (NEW_CRC, NEW_KB, FlashStatus.FORMATTED)  # type: ignore[attr-defined]
    assert flash_path.read_bytes() == golden


FLIPS = [
    # (what, byte offset, expected CRC, expected KB, expected status)
    ("slot A header", SLOT_A + 2, NEW_CRC, NEW_KB, FlashStatus.SLOT_A_BAD),
    ("slot A image", SLOT_A + IMAGE + 52, NEW_CRC, NEW_KB, FlashStatus.SLOT_A_BAD),
    ("slot B header", SLOT_B + 5, DEFAULT_CRC, NEW_KB, FlashStatus.SLOT_B_BAD),
    ("slot B image", SLOT_B + IMAGE + 60, DEFAULT_CRC, NEW_KB, FlashStatus.SLOT_B_BAD),
    ("slot B image CRC", SLOT_B + IMAGE + 103, DEFAULT_CRC, NEW_KB, FlashStatus.SLOT_B_BAD),
    ("KB A magic", KB_A + 1, NEW_CRC, NEW_KB, FlashStatus.KB_BAD),
    ("KB A word", KB_A + mm.KB_HEADER + 1, NEW_CRC, NEW_KB, FlashStatus.KB_BAD),
    ("KB B count", KB_B + 10, NEW_CRC, OLD_KB, FlashStatus.KB_BAD),
    ("KB B word", KB_B + mm.KB_HEADER + 4, NEW_CRC, OLD_KB, FlashStatus.KB_BAD),
    ("KB B CRC", KB_B + kb_bytes(NEW_KB) - 2, NEW_CRC, OLD_KB, FlashStatus.KB_BAD),
]


@pytest.mark.parametrize("what, offset, crc, kb, status", FLIPS, ids=[f[0] for f in FLIPS])
def test_a_flipped_bit_is_detected_and_the_other_copy_used(golden: bytes, flash_path: Path, what: str, offset: int,
                                                           crc: int, kb: tuple, status: int) -> None:
    data = bytearray(golden)
    data[offset] ^= 0x10
    b = boot_on(flash_path, bytes(data))
    assert (b.hello.config_crc, b.kb, b.status) == (crc, kb, status)  # type: ignore[attr-defined]


def test_both_config_slots_damaged_run_the_defaults_until_a_new_upload(golden: bytes, flash_path: Path) -> None:
    data = bytearray(golden)
    data[SLOT_A + IMAGE + 20] ^= 1
    data[SLOT_B + IMAGE + 20] ^= 1
    b = boot_on(flash_path, bytes(data))
    assert b.hello.config_crc == DEFAULT_CRC  # type: ignore[attr-defined]
    assert b.status == FlashStatus.SLOT_A_BAD | FlashStatus.SLOT_B_BAD | FlashStatus.NO_VALID_CONFIG
    assert b.kb == NEW_KB  # the knowledge base is its own region, untouched
    c = RawClient(flash_path)
    assert only(upload(c, NEW), Hello).config_crc == NEW_CRC  # type: ignore[attr-defined]
    c.close()
    again = Booted(flash_path)
    assert again.hello.config_crc == NEW_CRC  # type: ignore[attr-defined]
    assert again.status == FlashStatus.SLOT_B_BAD  # slot A was rewritten; B is still as damaged as before


def test_an_upload_overwrites_the_damaged_slot_never_the_good_one(golden: bytes, flash_path: Path) -> None:
    data = bytearray(golden)
    data[SLOT_B + IMAGE + 30] ^= 4  # the newer slot is damaged: A (the defaults) runs
    flash_path.write_bytes(bytes(data))
    c = RawClient(flash_path)
    third = FirmwareConfig(seed=3)
    assert only(upload(c, third), Hello).config_crc == crc32(third.to_image()[:-4])  # type: ignore[attr-defined]
    c.close()
    after = flash_path.read_bytes()
    assert after[SLOT_A : SLOT_A + mm.SLOT_SIZE] == golden[SLOT_A : SLOT_A + mm.SLOT_SIZE]
    assert Booted(flash_path).status == FlashStatus.OK


def test_a_commit_cut_short_in_its_switch_write_leaves_the_previous_config(golden: bytes, flash_path: Path) -> None:
    """Power lost in the middle of the 8-byte switch: half a header does not check."""
    data = bytearray(golden)
    third = FirmwareConfig(seed=3).to_image()
    # Slot A (the older one) receives the image, then only the first 4 header bytes land.
    data[SLOT_A : SLOT_A + mm.SLOT_HEADER] = bytes(mm.SLOT_HEADER)
    data[SLOT_A + IMAGE : SLOT_A + IMAGE + len(third)] = third
    data[SLOT_A : SLOT_A + 4] = (3).to_bytes(4, "little")
    b = boot_on(flash_path, bytes(data))
    assert b.hello.config_crc == NEW_CRC  # type: ignore[attr-defined]
    assert b.status == FlashStatus.SLOT_A_BAD


def test_a_knowledge_base_save_torn_halfway_keeps_the_copy_before(golden: bytes, flash_path: Path) -> None:
    flash_path.write_bytes(golden)
    c = RawClient(flash_path)
    save(c, ((0x5A4,), (), (0x101,), ()))  # goes to copy A, generation 3
    c.close()
    full = flash_path.read_bytes()
    torn = bytearray(full)
    half = kb_bytes(((0x5A4,), (), (0x101,), ())) // 2
    torn[KB_A + half : KB_A + mm.KB_SLOT_SIZE] = golden[KB_A + half : KB_A + mm.KB_SLOT_SIZE]
    b = boot_on(flash_path, bytes(torn))
    assert (b.kb, b.status) == (NEW_KB, FlashStatus.KB_BAD)


def regions(data: bytes) -> dict[str, bytes]:
    return {
        "A": data[SLOT_A : SLOT_A + IMAGE + len(NEW.to_image())],
        "B": data[SLOT_B : SLOT_B + IMAGE + len(NEW.to_image())],
        "KA": data[KB_A : KB_A + kb_bytes(OLD_KB)],
        "KB": data[KB_B : KB_B + kb_bytes(NEW_KB)],
    }


def test_random_damage_never_runs_a_damaged_region(golden: bytes, flash_path: Path) -> None:
    """Seeded random bit flips: the firmware runs the newest intact copy of each pair, or nothing."""
    rng = random.Random(20261213)
    good = regions(golden)
    for _ in range(150):
        data = bytearray(golden)
        for _ in range(rng.randrange(1, 5)):
            data[rng.randrange(mm.EEPROM_TOTAL)] ^= 1 << rng.randrange(8)
        b = boot_on(flash_path, bytes(data))
        now = regions(bytes(data))
        intact = {k: now[k] == good[k] for k in good}
        want_crc = NEW_CRC if intact["B"] else DEFAULT_CRC
        want_kb = NEW_KB if intact["KB"] else OLD_KB if intact["KA"] else ((), (), (), ())
        assert b.hello.config_crc == want_crc  # type: ignore[attr-defined]
        assert b.kb == want_kb
        assert bool(b.status & FlashStatus.SLOT_B_BAD) == (not intact["B"])
        assert bool(b.status & FlashStatus.KB_BAD) == (not (intact["KA"] and intact["KB"]))


def test_the_firmware_process_boots_on_a_truncated_file_and_says_so(golden: bytes, tmp_path: Path,
                                                                    firmware_command: Command | None) -> None:
    flash = tmp_path / "robot.flash"
    flash.write_bytes(golden[: KB_B + 3])
    with FirmwareProcess(flash, command=firmware_command) as link:
        found = status(link).flash_status
        kb = read_kb(link)
    assert found == FlashStatus.FORMATTED | FlashStatus.KB_BAD
    assert (kb.hypotheses_pos, kb.hypotheses_neg) == OLD_KB[2:]
    # The offline look at a damaged file says what boot would find, and leaves the file alone.
    damaged = tmp_path / "damaged.flash"
    data = bytearray(golden)
    data[SLOT_B + IMAGE + 60] ^= 0x10
    damaged.write_bytes(bytes(data))
    p = subprocess.run([sys.executable, "-m", "host.cli", "kb", "show", "--flash", str(damaged)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "flash: config slot B damaged, not used" in p.stdout
    assert f"config CRC 0x{DEFAULT_CRC:08X}" in p.stdout
    assert "01000000 0100" in p.stdout  # 0x404 of NEW_KB
    assert damaged.read_bytes() == bytes(data)
