"""Power cut in the middle of an upload: the firmware process is SIGKILLed between two steps
and started again on the same flash file.

Before the upload the robot has a committed config (OLD) and a saved knowledge base.  After
the restart the previous config is active with its CRC unchanged (or the new one, only
when COMMIT's switch was done), the image read back matches the CRC HELLO reports, the
saved knowledge base is intact, no region is reported damaged, and a full upload works.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from host.runtime import flasher, kb_tools
from host.runtime.firmware_process import Command, FirmwareProcess
from host.runtime.link import Link
from protocol import (
    CfgBegin,
    CfgCommit,
    CfgData,
    FirmwareConfig,
    FlashStatus,
    Hello,
    HelloReq,
    KbSave,
    KbTable,
    KbWrite,
    MsgType,
    crc32,
    encode_frame,
    encode_payload,
)
from protocol.config_image import IMAGE_SIZE

OLD = FirmwareConfig(seed=11, target="P1 OR P2")
NEW = FirmwareConfig(seed=22, target="NOT P3", timeout_ms=900)
SAVED_POS, SAVED_NEG = (0x101, 0x202, 0x404), (0x881,)
CHUNK = 32
CHUNKS = (IMAGE_SIZE + CHUNK - 1) // CHUNK  # 4

#: Where the power goes: after the ACK of BEGIN, of each DATA chunk, of COMMIT; or with
#: COMMIT (or a KB_SAVE) on the wire and its answer not yet read.
STEPS = ["begin"] + [f"data {i + 1}" for i in range(CHUNKS)] + ["commit sent", "commit acked", "kb save sent"]


def crc_of(config: FirmwareConfig) -> int:
    return flasher.config_crc(config.to_image())


def prepare(link: Link) -> None:
    flasher.upload(link, OLD)
    link.command(KbWrite(KbTable.POS_HYPOTHESES, SAVED_POS))
    link.command(KbWrite(KbTable.NEG_HYPOTHESES, SAVED_NEG))
    link.command(KbSave())


def run_until(link: Link, step: str) -> None:
    """The upload of NEW by hand, one acknowledged step at a time, up to ``step``."""
    image = NEW.to_image()
    link.command(CfgBegin(len(image), crc32(image)))
    if step == "begin":
        return
    for i in range(CHUNKS):
        link.command(CfgData(i * CHUNK, image[i * CHUNK : (i + 1) * CHUNK]))
        if step == f"data {i + 1}":
            return
    if step == "commit acked":
        link.command(CfgCommit())
        return
    if step == "commit sent":
        link.port.write(encode_frame(MsgType.CFG_COMMIT, 200, encode_payload(CfgCommit())))
        return
    assert step == "kb save sent"
    link.command(CfgCommit())
    link.command(KbWrite(KbTable.POS_HYPOTHESES, (0x108,)))
    link.port.write(encode_frame(MsgType.KB_SAVE, 201, encode_payload(KbSave())))


@pytest.mark.parametrize("step", STEPS)
def test_killed_between_two_steps_keeps_what_was_committed(flash_path: Path, step: str,
                                                           firmware_command: Command | None) -> None:
    fw = FirmwareProcess(flash_path, command=firmware_command)
    try:
        link = fw.start()
        prepare(link)
        run_until(link, step)
        assert fw.proc is not None
        os.kill(fw.proc.pid, signal.SIGKILL)
        fw.proc.wait(5)
    finally:
        fw.stop()

    with FirmwareProcess(flash_path, command=firmware_command) as link:
        hello = link.ask(HelloReq(), Hello)
        crc = hello.config_crc
        switched = step in ("commit acked", "kb save sent")
        if step == "commit sent":
            assert crc in (crc_of(OLD), crc_of(NEW))  # a race: the switch is one write, done or not
        else:
            assert crc == (crc_of(NEW) if switched else crc_of(OLD))
        image = flasher.read_image(link, IMAGE_SIZE)
        assert flasher.config_crc(image) == crc
        assert image in (OLD.to_image(), NEW.to_image())
        kb = kb_tools.read_kb(link)
        if step == "kb save sent":  # the save is one write too: the old copy or the new one, whole
            assert kb.hypotheses_pos in (SAVED_POS, SAVED_POS + (0x108,))
        else:
            assert kb.hypotheses_pos == SAVED_POS
        assert kb.hypotheses_neg == SAVED_NEG
        assert kb_tools.status(link).flash_status == FlashStatus.OK  # an upload cut short is not damage
        # And the robot takes a full upload afterwards.
        assert flasher.upload(link, NEW).config_crc == crc_of(NEW)
