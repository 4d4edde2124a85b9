"""The robot's EEPROM, kept in a real file of EEPROM_TOTAL bytes.

Layout (see :mod:`firmware_model.memory_map`): config slot A, config slot B, KB copy
A, KB copy B.  Each pair is written alternately and carries a generation number, so
the newest copy that checks is used and a write cut short (the process killed) leaves
the other copy in charge.  Writes go straight to the file, unbuffered, as EEPROM
writes would.

Config slot: ``generation u32 | ~generation u32 | image``.
KB copy: ``magic "DJKB" | generation u32 | counts u16[4] | words u16[...] | crc32``.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path

import construct as cs

from protocol import ConfigImageError, FirmwareConfig, FlashStatus, crc32
from protocol.config_image import IMAGE_SIZE

from . import memory_map as mm
from .errors import FlashError

ERASED = 0xFF
EMPTY_GENERATIONS = (0, 0xFFFFFFFF)
KB_MAGIC = b"DJKB"

_SlotHeader = cs.Struct("generation" / cs.Int32ul, "check" / cs.Int32ul)
_KbHeader = cs.Struct("magic" / cs.Bytes(4), "generation" / cs.Int32ul, "counts" / cs.Array(4, cs.Int16ul))

CONFIG_SLOTS = (mm.SLOT_A_OFFSET, mm.SLOT_B_OFFSET)
KB_SLOTS = (mm.KB_A_OFFSET, mm.KB_B_OFFSET)


@dataclasses.dataclass
class BootConfig:
    """What boot found: the config in force, its image and where it came from."""

    config: FirmwareConfig
    image: bytes
    slot: int | None  # 0 = A, 1 = B, None = factory defaults
    generation: int
    status: int  # FlashStatus bits


@dataclasses.dataclass
class SavedKb:
    tables: tuple[tuple[int, ...], ...]  # words per KbTable, in order
    generation: int
    slot: int | None
    status: int


class Flash:
    """The EEPROM file.  Opening a missing or short file formats what is missing."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.status = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            exists = self.path.exists()
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            size = os.fstat(self._fd).st_size
        except OSError as exc:
            raise FlashError(f"cannot open flash file {self.path}: {exc.strerror}") from exc
        #: Bytes the file held when it was opened (0 for a new file).
        self.found_size = size if exists else 0
        if not exists or size != mm.EEPROM_TOTAL:
            # Keep whatever bytes survive; what is missing reads as erased EEPROM.
            self.status |= FlashStatus.FORMATTED
            if size > mm.EEPROM_TOTAL:
                os.ftruncate(self._fd, mm.EEPROM_TOTAL)
            else:
                self.write(size, bytes([ERASED]) * (mm.EEPROM_TOTAL - size))

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def read(self, offset: int, size: int) -> bytes:
        if offset < 0 or offset + size > mm.EEPROM_TOTAL:
            raise FlashError(f"flash read {offset}+{size} beyond {mm.EEPROM_TOTAL} bytes")
        try:
            return os.pread(self._fd, size, offset)
        except OSError as exc:
            raise FlashError(f"flash read failed: {exc.strerror}") from exc

    def write(self, offset: int, data: bytes, *, sync: bool = False) -> None:
        if offset < 0 or offset + len(data) > mm.EEPROM_TOTAL:
            raise FlashError(f"flash write {offset}+{len(data)} beyond {mm.EEPROM_TOTAL} bytes")
        try:
            os.pwrite(self._fd, data, offset)
            if sync:
                os.fsync(self._fd)
        except OSError as exc:
            raise FlashError(f"flash write failed: {exc.strerror}") from exc

    # --- config slots ---------------------------------------------------------------

    def slot_generation(self, slot: int) -> int:
        head = _SlotHeader.parse(self.read(CONFIG_SLOTS[slot], mm.SLOT_HEADER))
        if head.generation in EMPTY_GENERATIONS or head.generation ^ head.check != 0xFFFFFFFF:
            return 0
        return head.generation

    def slot_image(self, slot: int, size: int = IMAGE_SIZE) -> bytes:
        return self.read(CONFIG_SLOTS[slot] + mm.SLOT_HEADER, size)

    def load_config(self) -> BootConfig:
        """The newest slot whose generation and image check; defaults if none does."""
        status = self.status
        best: BootConfig | None = None
        for slot in (0, 1):
            raw_head = self.read(CONFIG_SLOTS[slot], mm.SLOT_HEADER)
            if raw_head == bytes([ERASED]) * mm.SLOT_HEADER or raw_head == bytes(mm.SLOT_HEADER):
                continue
            generation = self.slot_generation(slot)
            try:
                if not generation:
                    raise ConfigImageError("slot header damaged", 6)
                image = self.slot_image(slot)
                config = FirmwareConfig.from_image(image)
            except ConfigImageError:
                status |= FlashStatus.SLOT_A_BAD if slot == 0 else FlashStatus.SLOT_B_BAD
                continue
            if mm.check_budget(config.capacity) is not None:
                status |= FlashStatus.SLOT_A_BAD if slot == 0 else FlashStatus.SLOT_B_BAD
                continue
            if best is None or generation > best.generation:
                best = BootConfig(config, image, slot, generation, 0)
        if best is None:
            status |= FlashStatus.NO_VALID_CONFIG
            config = FirmwareConfig()
            best = BootConfig(config, config.to_image(), None, 0, 0)
        best.status = status
        return best

    def begin_slot(self, slot: int) -> None:
        """Invalidate ``slot`` before new image bytes go into it."""
        self.write(CONFIG_SLOTS[slot], bytes(mm.SLOT_HEADER))

    def write_slot_data(self, slot: int, offset: int, data: bytes) -> None:
        if offset < 0 or offset + len(data) > mm.SLOT_IMAGE_MAX:
            raise FlashError(f"slot write {offset}+{len(data)} beyond {mm.SLOT_IMAGE_MAX} bytes")
        self.write(CONFIG_SLOTS[slot] + mm.SLOT_HEADER + offset, data)

    def activate_slot(self, slot: int, generation: int) -> None:
        """The atomic switch: one small write makes ``slot`` the newest valid copy."""
        header = _SlotHeader.build({"generation": generation, "check": generation ^ 0xFFFFFFFF})
        self.write(CONFIG_SLOTS[slot], header, sync=True)

    def store_config(self, config: FirmwareConfig, generation: int, slot: int) -> None:
        """Write a whole config into ``slot`` (factory format, tools)."""
        self.begin_slot(slot)
        self.write_slot_data(slot, 0, config.to_image())
        self.activate_slot(slot, generation)

    # --- knowledge base copies ---------------------------------------------------

    def load_kb(self) -> SavedKb:
        """The newest KB copy that checks; empty when there is none."""
        status = 0
        best: SavedKb | None = None
        for slot, offset in enumerate(KB_SLOTS):
            raw = self.read(offset, mm.KB_SLOT_SIZE)
            if raw[:4] in (bytes([ERASED]) * 4, bytes(4)):
                continue
            try:
                head = _KbHeader.parse(raw)
                if head.magic != KB_MAGIC:
                    raise ValueError("magic")
                words = sum(head.counts)
                end = mm.KB_HEADER + mm.WORD_BYTES * words
                if end + mm.KB_TRAILER > mm.KB_SLOT_SIZE:
                    raise ValueError("counts")
                if crc32(raw[:end]) != int.from_bytes(raw[end : end + 4], "little"):
                    raise ValueError("crc")
            except (ValueError, cs.ConstructError):
                status |= FlashStatus.KB_BAD
                continue
            flat = [int.from_bytes(raw[i : i + 2], "little") for i in range(mm.KB_HEADER, end, 2)]
            tables, pos = [], 0
            for count in head.counts:
                tables.append(tuple(flat[pos : pos + count]))
                pos += count
            if best is None or head.generation > best.generation:
                best = SavedKb(tuple(tables), head.generation, slot, 0)
        if best is None:
            best = SavedKb(((), (), (), ()), 0, None, 0)
        best.status = status
        return best

    def save_kb(self, tables: Sequence[Sequence[int]], previous: SavedKb) -> SavedKb:
        """Write the KB into the copy not holding ``previous``; return the new copy."""
        slot = 0 if previous.slot is None else 1 - previous.slot
        generation = previous.generation + 1
        counts = [len(t) for t in tables]
        body = _KbHeader.build({"magic": KB_MAGIC, "generation": generation, "counts": counts})
        body += b"".join(w.to_bytes(2, "little") for t in tables for w in t)
        blob = body + crc32(body).to_bytes(4, "little")
        if len(blob) > mm.KB_SLOT_SIZE:
            raise FlashError(f"knowledge base of {len(blob)} bytes does not fit a {mm.KB_SLOT_SIZE}-byte slot")
        self.write(KB_SLOTS[slot], blob, sync=True)
        return SavedKb(tuple(tuple(t) for t in tables), generation, slot, 0)
