"""The board: boot, the superloop, and the dispatch of every frame from the wire.

Boot reads the config and the saved knowledge base from flash, allocates every table
once with the configured capacities and sends HELLO.  Each superloop pass moves bytes
from the port into the RX ring, decodes frames, dispatches them and flushes the
replies.  Nothing from the wire can raise out of :meth:`Board.poll`: a frame that
does not fit its type is answered by NACK with the code of DESIGN section 3.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

from protocol import (
    Ack,
    CfgBegin,
    CfgBytes,
    CfgData,
    CfgRead,
    ConfigImageError,
    Event,
    EventKind,
    FirmwareConfig,
    FlashStatus,
    Frame,
    FrameDecoder,
    Hello,
    KbClear,
    KbItems,
    KbRead,
    KbSave,
    KbTable,
    KbWrite,
    Message,
    MessageError,
    Mode,
    MsgType,
    Nack,
    NackCode,
    Ping,
    Pong,
    Sensors,
    SetMode,
    Sign,
    Teach,
    Telemetry,
    crc32,
    encode_message,
)
from protocol.config_image import IMAGE_SIZE
from protocol.limits import MAX_KB_ITEMS, PROTO_VERSION
from protocol.words import word_problem

from . import memory_map as mm
from .errors import FlashError
from .flash import Flash
from .knowledge import KnowledgeBase
from .learner import Learner
from .uart import Port, Uart
from .variants import features_of

FW_VERSION = 0x0100  # 1.0

#: Commands that change config or knowledge: refused (BUSY) while the robot learns.
_IDLE_ONLY = frozenset({MsgType.CFG_BEGIN, MsgType.KB_CLEAR, MsgType.KB_WRITE, MsgType.KB_SAVE})


@dataclasses.dataclass
class Upload:
    """The state of a config upload between CFG_BEGIN and CFG_COMMIT."""

    size: int
    crc: int
    slot: int
    received: int = 0


class Board:
    """The firmware model running on one port with one flash file."""

    def __init__(self, port: Port, flash_path: str, clock: Callable[[], float] = time.monotonic) -> None:
        self.uart = Uart(port)
        self.flash = Flash(flash_path)
        self.clock = clock
        self.decoder = FrameDecoder()
        self.seq = 0
        self.nacks = 0
        self.boots = 0
        self.boot()

    # --- boot -------------------------------------------------------------------

    def boot(self) -> None:
        """Power-on reset of the runtime: everything in RAM is allocated anew."""
        self.boots += 1
        found = self.flash.load_config()
        if found.slot is None and self.flash.status & FlashStatus.FORMATTED:
            # A fresh flash file: put the factory config in slot A so it boots without a host.
            # What was damaged in a file that had bytes is still reported: the repair hides it.
            seen = found.status if self.flash.found_size else FlashStatus.FORMATTED
            self.flash.store_config(found.config, 1, 0)
            found = self.flash.load_config()
            found.status |= seen
        self.flash.status = 0
        self.boot_config = found
        self.config = found.config
        self.config_image = found.image
        features = features_of(self.config.features)
        self.kb = KnowledgeBase(self.config.capacity, ban=features.ban, revise=features.revise)
        self.saved_kb = self.flash.load_kb()
        lost = self.kb.load(self.saved_kb.tables)
        self.flash_status = found.status | self.saved_kb.status
        self.kb_lost_at_boot = lost
        self.learner = Learner(self.config, self.kb, self.send)
        self.kb.on_full = self._table_full
        self.table_full = 0
        self.upload: Upload | None = None
        self.next_telemetry_ms = self.config.telemetry_period_ms
        self.last_drive_t = -1
        self.last_drive: Message | None = None
        self.decoder.reset()
        self.send(self.hello())
        self.uart.flush_tx()

    def hello(self) -> Hello:
        cap = self.config.capacity
        # config_crc names the config: the CRC-32 its image carries (of bytes 0..100).  The
        # CRC-32 of a whole valid image, trailer included, is CRC-32's residue 0x2144DF1C
        # for every config, so it could not tell one config from another.
        return Hello(
            PROTO_VERSION, FW_VERSION, int.from_bytes(self.config_image[-4:], "little"),
            mm.ram_used(cap), mm.RAM_TOTAL, mm.eeprom_used(cap), mm.EEPROM_TOTAL, self.learner.mode,
        )

    def memory_map(self) -> str:
        return mm.format_map(self.config.capacity)

    # --- superloop ----------------------------------------------------------------

    def poll(self) -> int:
        """Superloop passes until the port is drained; returns the number of frames handled."""
        handled = 0
        uart = self.uart
        while True:
            room = uart.rx_room
            got = uart.service_rx()
            if not got:
                break
            for frame in self.decoder.feed(uart.take_rx()):
                self.dispatch(frame)
                handled += 1
            if got < room:
                # The line gave less than the ring could take: it had no more just now.
                # Asking again would be one more read that finds nothing (a failed system
                # call on a pty) on every tick; what comes later wakes the next wait.
                break
        uart.flush_tx()
        return handled

    def run(self, should_stop: Callable[[], bool] = lambda: False, idle_s: float = 0.05) -> None:
        """Serve the port until ``should_stop`` says so, sleeping on it like WFI when idle."""
        port = self.uart.port
        while not should_stop():
            if port.wait(idle_s):
                self.poll()

    def send(self, msg: Message) -> None:
        self.uart.queue(encode_message(msg, self.seq))
        self.seq = (self.seq + 1) & 0xFF

    def _nack(self, frame: Frame, code: int) -> None:
        self.nacks += 1
        self.send(Nack(frame.type, frame.seq, code))

    def _ack(self, frame: Frame) -> None:
        self.send(Ack(frame.type, frame.seq))

    def _table_full(self, table: int, word: int) -> None:
        self.table_full += 1
        self.send(Event(self.learner.t_ms, EventKind.TABLE_FULL, 0, table, word))

    # --- dispatch -----------------------------------------------------------------

    def dispatch(self, frame: Frame) -> None:
        handler = self._HANDLERS.get(frame.type)
        if handler is None:
            self._nack(frame, NackCode.UNKNOWN_TYPE)
            return
        try:
            msg = frame.message()
        except MessageError as exc:
            self._nack(frame, exc.nack)
            return
        if frame.type in _IDLE_ONLY and self.learner.mode not in (Mode.IDLE, Mode.WORK):
            self._nack(frame, NackCode.BUSY)
            return
        handler(self, frame, msg)

    def _on_ping(self, frame: Frame, msg: Ping) -> None:
        self.send(Pong(msg.nonce))

    def _on_hello_req(self, frame: Frame, msg: Message) -> None:
        self.send(self.hello())

    def _on_sensors(self, frame: Frame, msg: Sensors) -> None:
        if msg.t_ms == self.last_drive_t and self.last_drive is not None:
            self.send(self.last_drive)  # a resent SENSORS: the same tick, not a new one
            return
        drive = self.learner.on_sensors(msg.t_ms, msg.adc)
        self._sent_drive(msg.t_ms, drive)

    def _on_teach(self, frame: Frame, msg: Teach) -> None:
        if self.learner.mode != Mode.LEARN_TEACHER:
            self._nack(frame, NackCode.BAD_STATE)
            return
        if msg.t_ms == self.last_drive_t and self.last_drive is not None:
            self.send(self.last_drive)
            return
        self._sent_drive(msg.t_ms, self.learner.on_teach(msg.t_ms, msg.adc, msg.action))

    def _sent_drive(self, t_ms: int, drive: Message) -> None:
        self.send(drive)
        self.last_drive_t, self.last_drive = t_ms, drive
        period = self.config.telemetry_period_ms
        if period and t_ms >= self.next_telemetry_ms:
            self.send(self.telemetry(t_ms))
            self.next_telemetry_ms = t_ms + period

    def _on_homed(self, frame: Frame, msg: Message) -> None:
        self.learner.homed()  # idempotent, so a resent HOMED is harmless
        self._ack(frame)

    def _on_set_mode(self, frame: Frame, msg: SetMode) -> None:
        self.learner.set_mode(msg.mode, max(self.last_drive_t, 0))
        self.last_drive_t, self.last_drive = -1, None
        self._ack(frame)

    def _on_status_req(self, frame: Frame, msg: Message) -> None:
        self.send(self.telemetry(max(self.last_drive_t, 0)))

    def telemetry(self, t_ms: int) -> Telemetry:
        ex_pos, ex_neg, hyp_pos, hyp_neg = self.kb.counts()
        stats = self.decoder.stats
        return Telemetry(
            t_ms & 0xFFFFFFFF, self.learner.mode, ex_pos, ex_neg, hyp_pos, hyp_neg,
            self.learner.unknown_states & 0xFFFFFFFF, self.learner.homes & 0xFFFF, self.table_full & 0xFFFF,
            stats.dropped_frames & 0xFFFF, stats.dropped_bytes & 0xFFFFFFFF,
            self.uart.rx_overflow & 0xFFFF, self.uart.tx_overflow & 0xFFFF, self.nacks & 0xFFFF,
            self.flash_status & 0xFF, mm.ram_used(self.config.capacity),
        )

    # --- config upload (a bootloader's BEGIN / DATA / COMMIT) ---------------------

    def _inactive_slot(self) -> int:
        return 0 if self.boot_config.slot != 0 else 1

    def _on_cfg_begin(self, frame: Frame, msg: CfgBegin) -> None:
        if not 7 <= msg.size <= mm.SLOT_IMAGE_MAX:
            self._nack(frame, NackCode.OUT_OF_RANGE)
            return
        slot = self._inactive_slot()
        try:
            self.flash.begin_slot(slot)
        except FlashError:
            self._nack(frame, NackCode.BUSY)
            return
        self.upload = Upload(msg.size, msg.crc32, slot)
        self._ack(frame)

    def _on_cfg_data(self, frame: Frame, msg: CfgData) -> None:
        up = self.upload
        if up is None:
            self._nack(frame, NackCode.BAD_STATE)
            return
        end = msg.offset + len(msg.data)
        # A chunk may repeat an earlier one (a retry) but may not leave a gap.
        if end > up.size or msg.offset > up.received:
            self._nack(frame, NackCode.OUT_OF_RANGE)
            return
        try:
            self.flash.write_slot_data(up.slot, msg.offset, msg.data)
        except FlashError:
            self._nack(frame, NackCode.BUSY)
            return
        up.received = max(up.received, end)
        self._ack(frame)

    def _on_cfg_commit(self, frame: Frame, msg: Message) -> None:
        up = self.upload
        if up is None or up.received < up.size:
            self._nack(frame, NackCode.BAD_STATE)
            return
        self.upload = None
        image = self.flash.slot_image(up.slot, up.size)
        if crc32(image) != up.crc:
            self._nack(frame, NackCode.BAD_CRC)
            return
        try:
            config = FirmwareConfig.from_image(image)
        except ConfigImageError as exc:
            self._nack(frame, exc.nack)
            return
        if mm.check_budget(config.capacity) is not None:
            self._nack(frame, NackCode.MEMORY_FULL)
            return
        self.flash.activate_slot(up.slot, self.boot_config.generation + 1)
        self._ack(frame)
        self.uart.flush_tx()  # the ACK leaves before the reset, as on a real part
        self.boot()

    def _on_cfg_read(self, frame: Frame, msg: CfgRead) -> None:
        if msg.offset + msg.length > IMAGE_SIZE:
            self._nack(frame, NackCode.OUT_OF_RANGE)
            return
        self.send(CfgBytes(msg.offset, self.config_image[msg.offset : msg.offset + msg.length]))

    # --- knowledge base over the link --------------------------------------------

    def _on_kb_read(self, frame: Frame, msg: KbRead) -> None:
        table = self.kb.tables[msg.table]
        if msg.index > table.count:
            self._nack(frame, NackCode.OUT_OF_RANGE)
            return
        words = table.words()[msg.index : msg.index + min(msg.count, MAX_KB_ITEMS)]
        self.send(KbItems(msg.table, msg.index, table.count, tuple(words)))

    def _on_kb_clear(self, frame: Frame, msg: KbClear) -> None:
        self.kb.clear()
        self._ack(frame)

    def _on_kb_write(self, frame: Frame, msg: KbWrite) -> None:
        sign = Sign.POS if msg.table in (KbTable.POS_EXAMPLES, KbTable.POS_HYPOTHESES) else Sign.NEG
        is_example = msg.table in (KbTable.POS_EXAMPLES, KbTable.NEG_EXAMPLES)
        # All words are checked before any is stored, so a bad one changes nothing.
        if any(word_problem(word, is_example) for word in msg.words):
            self._nack(frame, NackCode.OUT_OF_RANGE)
            return
        for word in msg.words:
            ok = (self.kb.add_example(sign, word).lost == 0) if is_example else self.kb.add_hypothesis(sign, word)
            if not ok:
                self._nack(frame, NackCode.MEMORY_FULL)
                return
        self._ack(frame)

    def _on_kb_save(self, frame: Frame, msg: KbSave) -> None:
        try:
            self.saved_kb = self.flash.save_kb(self.kb.snapshot(), self.saved_kb)
        except FlashError:
            self._nack(frame, NackCode.MEMORY_FULL)
            return
        self._ack(frame)

    _HANDLERS: dict[int, Callable[["Board", Frame, Message], None]] = {
        MsgType.PING: _on_ping,
        MsgType.HELLO_REQ: _on_hello_req,
        MsgType.SENSORS: _on_sensors,
        MsgType.TEACH: _on_teach,
        MsgType.HOMED: _on_homed,
        MsgType.SET_MODE: _on_set_mode,
        MsgType.STATUS_REQ: _on_status_req,
        MsgType.CFG_BEGIN: _on_cfg_begin,
        MsgType.CFG_DATA: _on_cfg_data,
        MsgType.CFG_COMMIT: _on_cfg_commit,
        MsgType.CFG_READ: _on_cfg_read,
        MsgType.KB_READ: _on_kb_read,
        MsgType.KB_CLEAR: _on_kb_clear,
        MsgType.KB_WRITE: _on_kb_write,
        MsgType.KB_SAVE: _on_kb_save,
    }
