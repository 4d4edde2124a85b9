"""The firmware model's reset pin (SIGUSR1): a power-on reset from what the flash holds then.

The evaluation's robots are started ahead and flashed this way (host.lab.starts), so a
robot reset into a flash file must be the robot started on it: its config, its saved
knowledge base, counters from zero, one unasked HELLO on a fresh link.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from host.errors import FirmwareProcessError
from host.runtime import flasher
from host.runtime.firmware_process import FirmwareProcess, InProcessFirmware
from host.runtime.session import read_kb
from protocol import FirmwareConfig, KbSave, KbTable, KbWrite, Ping, Pong, StatusReq, Telemetry
from protocol.words import make_word, sensor_vector

CONFIG = FirmwareConfig(seed=77, target="P1 | P3")
WORDS = (make_word(sensor_vector((False, True, False, False)), 3), make_word(sensor_vector((True, False, False, False)), 4))


def _trained_flash(path: Path) -> int:
    """A flash file holding CONFIG and a saved base of two examples; its config_crc."""
    fw = InProcessFirmware(path)
    try:
        hello = flasher.upload(fw.link, CONFIG)
        fw.link.command(KbWrite(KbTable.POS_EXAMPLES, WORDS))
        fw.link.command(KbSave())
    finally:
        fw.__exit__()
    return hello.config_crc


def test_a_reset_boots_from_the_flash_file_as_it_is_now(tmp_path: Path) -> None:
    crc = _trained_flash(tmp_path / "trained.flash")
    fw = FirmwareProcess(tmp_path / "robot.flash")
    first = fw.start()
    try:
        assert fw.hello is not None and fw.hello.config_crc != crc, "a fresh file boots the factory config"
        first.ask(Ping(1), Pong)
        shutil.copyfile(tmp_path / "trained.flash", tmp_path / "robot.flash")
        link = fw.reset()
        assert link is not first and fw.hello.config_crc == crc
        assert (link.stats.frames_rx, link.stats.frames_tx) == (1, 0), "the new link has seen the HELLO alone"
        kb = read_kb(link)
        assert kb.examples_pos == WORDS and kb.examples_neg == ()
        status = link.ask(StatusReq(), Telemetry)
        assert status.nacks == 0 and status.rx_bad_frames == 0 and status.flash_status == 0
        assert link.ask(Ping(2), Pong) == Pong(2), "it serves the port after the reset"
    finally:
        assert fw.stop() == 0


def test_a_robot_reset_twice_is_the_robot_started_on_its_file(tmp_path: Path) -> None:
    _trained_flash(tmp_path / "robot.flash")
    shutil.copyfile(tmp_path / "robot.flash", tmp_path / "fresh.flash")
    with FirmwareProcess(tmp_path / "fresh.flash") as fresh:
        started = (read_kb(fresh), fresh.ask(StatusReq(), Telemetry))
    fw = FirmwareProcess(tmp_path / "robot.flash")
    fw.start()
    try:
        fw.reset()
        link = fw.reset()
        assert (read_kb(link), link.ask(StatusReq(), Telemetry)) == started
    finally:
        fw.stop()


def test_only_a_booted_model_has_a_reset_pin(tmp_path: Path) -> None:
    fw = FirmwareProcess(tmp_path / "robot.flash")
    with pytest.raises(FirmwareProcessError, match="before the firmware had booted"):
        fw.reset()
    other = FirmwareProcess(tmp_path / "other.flash", command=lambda device, flash: ["true"])
    with pytest.raises(FirmwareProcessError, match="only the firmware model"):
        other.reset()
