"""Write the AVR's ``stack_workload.bin``: a host->firmware byte stream that runs every handler.

``make firmware`` replays it into the AVR firmware (``djsm-simavr --replay``) to
measure the deepest stack, so the RAM check of the build is a measurement.  The
stream is what the host sends in real sessions with the model (recorded from its
link), plus frames the host never sends: every NACK case, garbage, the deepest
target expression a config can hold.  It records host sessions, so it lives on the
host (the firmware imports nothing of it).  Run from the repository root::

    python -m host.lab.avr_workload firmware_model/avr/stack_workload.bin

It is made again when the model's behaviour changes what a session sends; a test
checks that it holds every command the host sends.
"""

from __future__ import annotations

import dataclasses
import struct
import sys
from pathlib import Path

from protocol import (
    CfgBegin, CfgCommit, CfgData, CfgRead, FirmwareConfig, Frame, HelloReq, Homed, KbRead, KbSave, KbTable,
    KbWrite, Message, MsgType, Ping, SetMode, crc32, encode_frame, encode_message,
)
from protocol.words import make_word, sensor_vector

from host.lab.experiment import RunSpec, run_experiment
from host.runtime.link import Link

RING = str(Path(__file__).resolve().parents[2] / "tests" / "data" / "ring.json")
#: The deepest nesting a 40-character target can have.
DEEP_TARGET = "(" * 17 + "NOT P2" + ")" * 17


def _recorded_runs() -> bytes:
    """The host's frames of three short runs: the default preset and paper by
    reinforcement (paper is sent home often), paper by the teacher."""
    out = bytearray()

    def attach(link: Link) -> None:
        def tap(direction: str, frame: Frame, msg: Message | None) -> None:
            if direction == "tx":
                out.extend(encode_frame(frame.type, frame.seq, frame.payload))
        link.taps.append(tap)

    base = RunSpec(seed=3, track=RING, max_train_s=15.0)
    run_experiment(base, where="inprocess", attach=attach)
    run_experiment(dataclasses.replace(base, variant="paper", max_train_s=10.0), where="inprocess", attach=attach)
    run_experiment(dataclasses.replace(base, variant="paper", mode="teacher", max_train_s=5.0),
                   where="inprocess", attach=attach)
    return bytes(out)


def _upload(config: FirmwareConfig, seq: int) -> bytes:
    image = config.to_image()
    msgs: list[Message] = [CfgBegin(len(image), crc32(image))]
    msgs += [CfgData(off, image[off:off + 64]) for off in range(0, len(image), 64)]
    msgs.append(CfgCommit())
    return b"".join(encode_message(m, seq + i) for i, m in enumerate(msgs))


def _edges() -> bytes:
    """Frames that take the firmware's rarer paths: bad ones, full tables, deep parsing."""
    out = bytearray()
    out += b"\x00\x00garbage\x00" + b"\x01" * 300 + b"\x00"
    out += encode_message(Ping(1), 0) + encode_message(HelloReq(), 0) + encode_message(Homed(0), 0)
    out += encode_frame(0x7F, 1, b"abc") + encode_frame(MsgType.SET_MODE, 2, b"\x01\x02")
    out += encode_frame(MsgType.SENSORS, 3, struct.pack("<I4H", 1, 2000, 0, 0, 0))
    out += encode_message(CfgRead(0, 200), 4) + encode_message(KbRead(KbTable.POS_EXAMPLES, 0, 64), 5)
    out += _upload(FirmwareConfig(target=DEEP_TARGET, capacity=(8, 8, 8, 8)), 10)
    words = [make_word(sensor_vector([(i >> k) & 1 == 1 for k in range(4)]), 1 + (i >> 4) % 4) for i in range(64)]
    out += encode_message(KbWrite(KbTable.POS_EXAMPLES, tuple(words[:32])), 20)
    out += encode_message(KbWrite(KbTable.NEG_EXAMPLES, tuple(words[32:])), 21)
    out += encode_message(KbSave(), 22) + encode_message(SetMode(0), 23)
    return bytes(out)


def workload() -> bytes:
    return _edges() + _recorded_runs()


if __name__ == "__main__":
    Path(sys.argv[1]).write_bytes(workload())
