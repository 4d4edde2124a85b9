"""The firmware as a real process on a real pty, driven by the host."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from host.errors import LinkError
from host.lab.experiment import RunSpec, run_experiment
from host.runtime.firmware_process import Command, FirmwareProcess
from protocol import FirmwareConfig, KbTable, Mode, Ping, Pong, crc32
from host.runtime.session import Session
from paths import RING


def test_process_boots_answers_and_stops_cleanly(flash_path: Path, firmware_command: Command | None) -> None:
    fw = FirmwareProcess(flash_path, command=firmware_command)
    link = fw.start()
    try:
        assert fw.hello is not None and fw.hello.ram_used <= fw.hello.ram_total == 2048
        assert fw.hello.config_crc == crc32(FirmwareConfig().to_image()[:-4])
        assert fw.pty is not None and fw.pty.device.startswith("/dev/pts/")
        reply = link.ask(Ping(42), Pong)
        assert reply == Pong(42)
    finally:
        code = fw.stop()
    assert code == 0, "SIGTERM is a clean stop for the firmware"
    assert flash_path.stat().st_size == 1024


def test_killed_firmware_makes_the_host_give_up_not_hang(flash_path: Path,
                                                         firmware_command: Command | None) -> None:
    fw = FirmwareProcess(flash_path, command=firmware_command)
    link = fw.start()
    try:
        assert fw.proc is not None
        os.kill(fw.proc.pid, signal.SIGKILL)
        fw.proc.wait(5)
        link.reply_timeout, link.retries = 0.1, 1
        with pytest.raises(LinkError, match="no PONG"):
            link.ask(Ping(1), Pong)
    finally:
        fw.stop()


@pytest.mark.slow
def test_pty_run_equals_in_process_run() -> None:
    """Same seed and config: the same bytes decide the run, whatever carries them."""
    spec = RunSpec(seed=1, track=RING, max_train_s=30)
    over_pty = run_experiment(spec, where="subprocess")
    in_process = run_experiment(spec, where="inprocess")
    over_pty.pop("timing")
    in_process.pop("timing")
    assert over_pty == in_process
    assert over_pty["link"]["frames_tx"] > 1000
    assert over_pty["link"]["crc_errors"] == 0


def test_kb_read_over_pty_matches_training_events(flash_path: Path, firmware_command: Command | None) -> None:
    from sim import LineWorld, load_track

    track = load_track(RING)
    with FirmwareProcess(flash_path, command=firmware_command) as link:
        session = Session(link, LineWorld(track), track)
        session.set_mode(Mode.LEARN_RL)
        obs = session.world.reset(seed=3)
        for _ in range(1500):
            drive = session.tick(obs)
            obs = session.world.step(drive.pwm_left, drive.pwm_right)
        kb = session.read_kb()
        c = session.counters
        assert len(kb.examples_pos) == c.examples_pos
        assert len(kb.examples_neg) == c.examples_neg
        assert len(kb.hypotheses_pos) == c.hypotheses_pos
        assert len(kb.hypotheses_neg) == c.hypotheses_neg
        assert c.examples_pos + c.examples_neg > 0
        assert session.read_table(KbTable.POS_EXAMPLES) == kb.examples_pos
