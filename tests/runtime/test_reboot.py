"""A firmware that reboots mid-session: noticed, mode and knowledge base restored, run goes on.

In process, ``board.boot()`` is the power-on reset (RAM allocated anew, the unasked
HELLO sent; what was not saved to flash is gone).  Over real ptys, the firmware
process is SIGKILLed in the middle of training and started again on the same device.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from host.errors import LinkError
from host.runtime import flasher
from host.runtime.firmware_process import InProcessFirmware
from host.runtime.link import Link
from host.runtime.session import KbSnapshot, Session
from protocol import Action, FirmwareConfig, KbClear, Mode, SetMode, Source
from protocol.words import C_MASK, S_MASK
from sim import EdgeFollower, LineWorld, Observation, load_track
from sim.evaluation import evaluation_starts

from test_vport import FirmwareOn, VirtualLine
from paths import RING

CONFIG = FirmwareConfig(seed=5, target="P2")


def assert_consistent(kb: KbSnapshot) -> None:
    """Each hypothesis is the AND of the examples (same sign and action) it is embedded
    in, of two or more of them: the knowledge is DJSM's, not noise."""
    for examples, hypotheses in ((kb.examples_pos, kb.hypotheses_pos), (kb.examples_neg, kb.hypotheses_neg)):
        assert len(set(examples)) == len(examples) and len(set(hypotheses)) == len(hypotheses)
        for h in hypotheses:
            assert h >> 4 & S_MASK and bin(h & C_MASK).count("1") == 1
            inside = [e for e in examples if e & h == h]
            assert len(inside) >= 2, f"{h:012b} is embedded in fewer than two examples"
            meet = inside[0]
            for e in inside[1:]:
                meet &= e
            assert meet == h, f"{h:012b} is not the intersection of its examples"


def is_prefix(before: KbSnapshot, after: KbSnapshot) -> bool:
    return all(b == a[: len(b)] for b, a in zip(before.tables(), after.tables()))


def start(link: Link) -> Session:
    hello = flasher.upload(link, CONFIG)
    link.command(KbClear())
    track = load_track(RING)
    session = Session(link, LineWorld(track), track)
    session.config_crc = hello.config_crc
    session.follow_kb(KbSnapshot())
    return session


def run_ticks(session: Session, n: int, obs: Observation | None = None, teach: bool = False) -> Observation:
    teacher = EdgeFollower() if teach else None
    obs = obs if obs is not None else session.world.reset(seed=5)
    for _ in range(n):
        action = Action[teacher(obs.adc)] if teacher is not None else None
        drive = session.tick(obs, action)
        obs = session.world.step(drive.pwm_left, drive.pwm_right)
    return obs


@pytest.fixture
def fw(flash_path: Path) -> Iterator[InProcessFirmware]:
    firmware = InProcessFirmware(flash_path)
    with firmware:
        yield firmware


def test_a_reboot_is_noticed_and_the_mode_and_knowledge_restored(fw: InProcessFirmware) -> None:
    session = start(fw.link)
    session.set_mode(Mode.LEARN_RL)
    obs = run_ticks(session, 1500)
    learned = session.read_kb()
    assert learned.examples_neg, "the robot has learned something that a reboot would lose"
    assert session.kb == learned, "the session's copy is exact"
    board = fw.board
    board.boot()  # power-on reset: the tables come back from flash, which holds nothing
    assert board.kb.counts() == (0, 0, 0, 0) and board.learner.mode == Mode.IDLE
    obs = run_ticks(session, 1, obs)
    assert session.counters.reboots == 1
    (reboot,) = session.reboots
    assert (reboot.sign, reboot.kb) == ("hello", "restored")
    assert board.learner.mode == Mode.LEARN_RL
    assert is_prefix(learned, KbSnapshot(*board.kb.snapshot()))
    run_ticks(session, 2000, obs)
    final = session.read_kb()
    assert is_prefix(learned, final) and final != learned, "learning went on from what it knew"
    assert_consistent(final)
    assert session.kb == final


def test_a_reboot_whose_hello_was_lost_is_noticed_by_the_idle_drive(fw: InProcessFirmware) -> None:
    session = start(fw.link)
    session.set_mode(Mode.LEARN_RL)
    obs = run_ticks(session, 800)
    learned = session.read_kb()
    board = fw.board
    board.boot()
    fw.link.port.read_available(False)  # the HELLO never reaches the host
    obs = run_ticks(session, 1, obs)
    assert [(r.sign, r.kb) for r in session.reboots] == [("idle", "restored")]
    assert session.last_drive is not None and session.last_drive.source != Source.IDLE
    assert is_prefix(learned, KbSnapshot(*board.kb.snapshot()))


def test_a_teacher_session_gets_its_mode_back_after_a_reboot(fw: InProcessFirmware) -> None:
    session = start(fw.link)
    obs = session.world.reset(seed=5, pose=evaluation_starts(session.track)[0])
    session.set_mode(Mode.LEARN_TEACHER)
    obs = run_ticks(session, 300, obs, teach=True)
    learned = session.read_kb()
    assert learned.examples_pos
    board = fw.board
    board.boot()
    fw.link.port.read_available(False)  # lose the HELLO too: the TEACH is NACKed (bad state)
    run_ticks(session, 5, obs, teach=True)
    assert [r.sign for r in session.reboots] == ["idle"]
    assert board.learner.mode == Mode.LEARN_TEACHER
    assert is_prefix(learned, KbSnapshot(*board.kb.snapshot()))


def test_a_reboot_into_another_config_stops_the_session_in_one_sentence(fw: InProcessFirmware) -> None:
    session = start(fw.link)
    session.set_mode(Mode.LEARN_RL)
    obs = run_ticks(session, 100)
    fw.link.command(SetMode(Mode.IDLE))
    other = flasher.upload(fw.link, FirmwareConfig(seed=6, target="P2"))  # someone flashed it meanwhile
    with pytest.raises(LinkError) as info:
        session.tick(obs)
    assert str(info.value) == (f"the firmware rebooted at t_ms={obs.t_ms} into config 0x{other.config_crc:08X}, "
                               f"not the session's 0x{session.config_crc:08X}")


@pytest.mark.slow
def test_a_firmware_process_killed_and_restarted_mid_training(tmp_path: Path) -> None:
    """``djsm run --port B`` while the firmware on A is SIGKILLed and started again."""
    log = tmp_path / "run.jsonl"
    out = tmp_path / "run.json"
    with VirtualLine(tmp_path) as line, FirmwareOn(line.a, tmp_path / "robot.flash") as fw:
        time.sleep(0.5)
        run = subprocess.Popen(
            [sys.executable, "-m", "host.cli", "run", "--port", line.b, "--track", RING, "--seed", "5",
             "--variant", "paper", "--max-train-s", "20", "--quiet", "--log", str(log), "--json", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        try:
            # Once the log shows training under way, cut the robot's power and power it up again.
            deadline = time.monotonic() + 30
            while not (log.exists() and '"training"' in log.read_text()):
                assert run.poll() is None and time.monotonic() < deadline, "training never started"
                time.sleep(0.05)
            fw.kill()
            fw.start()
            stdout, stderr = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.kill()
                run.communicate()
        line.stop()
    assert run.returncode == 0, stderr
    result = json.loads(out.read_text())
    assert result["firmware"]["reboots"] == 1
    (reboot,) = result["firmware"]["reboot_log"]
    assert reboot["kb"] == "restored" and reboot["sign"] in ("hello", "idle")
    assert result["result"] in ("good", "bad") and len(result["evaluation"]["starts"]) == 4
    summary = [ln for ln in stdout.splitlines() if ln.startswith("faults survived:")]
    assert len(summary) == 1 and "the firmware rebooted 1 time(s)" in summary[0], stdout
    assert f"t_ms={reboot['t_ms']}" in summary[0]
    kb = KbSnapshot(*(tuple(int(w.replace(" ", ""), 2) for w in ws) for ws in (
        result["examples"]["positive"], result["examples"]["negative"], result["positive"], result["negative"])))
    assert_consistent(kb)


def test_a_reboot_between_the_two_halves_of_a_tick_is_recovered(fw: InProcessFirmware) -> None:
    """A host driving several robots in step sends a tick's frame, serves the others,
    then awaits the DRIVE: a robot that rebooted meanwhile is brought back as in tick()."""
    session = start(fw.link)
    session.set_mode(Mode.LEARN_RL)
    obs = run_ticks(session, 800)
    learned = session.read_kb()
    pending = session.begin_tick(obs)
    fw.board.boot()  # after the SENSORS went out, before it was read
    drive = session.finish_tick(pending)
    assert drive.t_ms == obs.t_ms and drive.source != Source.IDLE
    assert session.counters.reboots == 1 and session.reboots[0].kb == "restored"
    assert is_prefix(learned, KbSnapshot(*fw.board.kb.snapshot()))
    assert fw.board.learner.mode == Mode.LEARN_RL
