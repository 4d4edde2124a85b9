"""A raw-frame client for a board on an in-memory port, and random host input (tests only)."""

from __future__ import annotations

import random
from pathlib import Path

import firmware_model
from host.runtime.transports.memory import memory_pair
from protocol import (
    CfgBegin, CfgData, CfgRead, FirmwareConfig, FrameDecoder, KbRead, KbTable, KbWrite, Message, Mode, Ping,
    Sensors, SetMode, Teach, crc32, encode_frame, encode_message,
)
from protocol.config_image import IMAGE_SIZE


class RawClient:
    """A board (the model, or with ``native`` the C firmware compiled here) and a host end."""

    def __init__(self, flash: Path, native: bool = False) -> None:
        self.host, fw_end = memory_pair()
        self.board = firmware_model.boot(fw_end, str(flash), native=native)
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


def random_inputs(rng: random.Random, n: int) -> list[bytes]:
    """Frames with a good CRC and random type and payload, valid commands with random
    fields, and damaged frames, as the model's fuzz test makes them."""
    host_types = [0x01, 0x02, 0x10, 0x11, 0x12, 0x20, 0x30, 0x31, 0x32, 0x33, 0x40, 0x41, 0x42, 0x43, 0x44]
    out = []
    image = FirmwareConfig(capacity=(6, 6, 8, 8), seed=rng.randrange(1 << 32)).to_image()
    t = 0
    for i in range(n):
        seq = i & 0xFF
        kind = rng.random()
        t += rng.choice((0, 10, 10, 10, 2500))
        if kind < 0.25:
            typ = rng.choice(host_types + [0x7F, 0x90, 0xE0])
            out.append(encode_frame(typ, seq, bytes(rng.randrange(256) for _ in range(rng.choice((0, 1, 2, 4, 6, 12, 13))))))
        elif kind < 0.55:
            adc = tuple(rng.choice((0, 100, 500, 700, 1000, 1023)) for _ in range(4))
            msg = Sensors(t, adc) if rng.random() < 0.8 else Teach(t, adc, rng.randrange(5))
            out.append(encode_message(msg, seq))
        elif kind < 0.65:
            out.append(encode_message(SetMode(rng.choice((Mode.IDLE, Mode.LEARN_RL, Mode.WORK, Mode.LEARN_TEACHER))), seq))
        elif kind < 0.75:
            words = tuple(rng.randrange(1, 0x1000) for _ in range(rng.randrange(1, 6)))
            out.append(encode_message(KbWrite(rng.choice(list(KbTable)), words), seq))
        elif kind < 0.82:
            out.append(encode_message(KbRead(rng.choice(list(KbTable)), rng.randrange(4), rng.randrange(1, 65)), seq))
        elif kind < 0.88:
            step = rng.randrange(3)
            if step == 0:
                out.append(encode_message(CfgBegin(rng.choice((IMAGE_SIZE, 7, 121)), crc32(image)), seq))
            elif step == 1:
                off = rng.choice((0, 0, 40, 80))
                out.append(encode_message(CfgData(off, image[off:off + 40]), seq))
            else:
                out.append(encode_message(CfgRead(rng.randrange(IMAGE_SIZE), rng.randrange(1, 30)), seq))
        elif kind < 0.94:
            frame = bytearray(encode_message(Ping(rng.randrange(1 << 32)), seq))
            frame[rng.randrange(len(frame) - 1)] ^= 1 << rng.randrange(8)
            out.append(bytes(frame))
        else:
            out.append(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))) + b"\x00")
    return out
