"""A raw-frame client for a Board on an in-memory port (tests only)."""

from __future__ import annotations

from pathlib import Path

import firmware_model
from host.runtime.transports.memory import memory_pair
from protocol import FrameDecoder, Message, encode_frame, encode_message


class RawClient:
    def __init__(self, flash: Path) -> None:
        self.host, fw_end = memory_pair()
        self.board = firmware_model.boot(fw_end, str(flash))
        self.decoder = FrameDecoder()
        self.seq = 0
        self.boot_messages = self.read()

    def read(self) -> list[Message]:
        self.board.poll()
        return [f.message() for f in self.decoder.feed(self.host.read(self.host.in_waiting))]

    def raw(self, type_code: int, payload: bytes = b"", seq: int | None = None) -> list[Message]:
        self.host.write(encode_frame(type_code, self.seq if seq is None else seq, payload))
        self.seq = (self.seq + 1) & 0xFF
        return self.read()

    def send(self, msg: Message) -> list[Message]:
        self.host.write(encode_message(msg, self.seq))
        self.seq = (self.seq + 1) & 0xFF
        return self.read()

    def bytes(self, data: bytes) -> list[Message]:
        self.host.write(data)
        return self.read()

    def close(self) -> None:
        self.board.flash.close()
