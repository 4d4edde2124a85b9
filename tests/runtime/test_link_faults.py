"""The session over a faulty line: two processes joined by ``djsm vport`` on real ptys.

The firmware is ``python -m firmware_model`` on port A; the host opens port B.  On a
line that flips bits, loses bytes and injects noise, training must learn exactly
what it learns over a clean in-process link (every fault is dropped by the CRC and
answered by a resend, and a resent SENSORS is a repeat, not a tick); the counters
on both sides must show the faults.  At 115200 baud the 100 Hz loop keeps up.  A
host whose firmware has gone gives up with one sentence and a non-zero exit.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from host.errors import LinkError
from host.lab.experiment import RunSpec, train
from host.runtime import flasher
from host.runtime.firmware_process import InProcessFirmware
from host.runtime.link import Link
from host.runtime.session import KbSnapshot, Session
from host.runtime.transports import open_port
from protocol import Hello, HelloReq, Home, KbClear, Mode
from sim import LineWorld, load_track

from test_vport import FirmwareOn, VirtualLine
from paths import RING

#: 8 s of training: two HOMEs and 5 (+) / 9 (-) examples on a clean line, and at a bit
#: error rate of 1e-4 still some 9-16 faults made in each direction, each one absorbed.
SPEC = RunSpec(seed=5, track=RING, variant="paper", max_train_s=8)


def connect(device: str) -> tuple[Any, Link]:
    """The host's end on ``device``, once the firmware there answers."""
    port = open_port(device, timeout=0.002)
    link = Link(port, retries=39)  # the firmware process may still be starting
    link.ask(HelloReq(), Hello)
    link.retries = 3  # from here on, the product's budget
    return port, link


def train_over(link: Link) -> tuple[dict[str, Any], KbSnapshot, Session]:
    """Configure, clear and train as ``djsm run`` does, without the evaluation."""
    hello = flasher.upload(link, SPEC.firmware_config())
    link.command(KbClear())
    track = load_track(RING)
    session = Session(link, LineWorld(track), track)
    session.config_crc = hello.config_crc
    session.follow_kb(KbSnapshot())
    training = train(session, SPEC)
    session.set_mode(Mode.IDLE)
    return training, session.read_kb(), session


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], KbSnapshot]:
    with InProcessFirmware(tmp_path_factory.mktemp("clean") / "robot.flash") as link:
        training, kb, _ = train_over(link)
    assert link.stats.retries == 0
    return training, kb


@pytest.mark.parametrize("faults", [
    ("--ber", "1e-4"),
    ("--ber", "1e-3"),
    ("--ber", "3e-4", "--drop", "5e-4", "--garbage", "5e-4"),
], ids=["ber1e-4", "ber1e-3", "all-faults"])
@pytest.mark.slow
def test_training_over_a_noisy_line_learns_what_a_clean_line_does(
        tmp_path: Path, clean: tuple[dict[str, Any], KbSnapshot], faults: tuple[str, ...]) -> None:
    with VirtualLine(tmp_path, *faults, "--seed", "11") as line, FirmwareOn(line.a, tmp_path / "robot.flash"):
        port, link = connect(line.b)
        try:
            training, kb, session = train_over(link)
            status = session.status()
        finally:
            port.close()
        report = line.stop()
    want_training, want_kb = clean
    assert kb == want_kb, "the knowledge learned over the noisy line differs"
    assert training == want_training
    assert kb.examples_pos or kb.examples_neg
    # The faults were made, seen and absorbed on both sides.
    made = [report[d]["bits_flipped"] + report[d]["bytes_dropped"] + report[d]["bursts"] for d in ("a_to_b", "b_to_a")]
    assert min(made) > 0, report
    s = link.stats
    assert s.dropped_frames > 0 and s.rx_lost > 0, s
    assert s.retries > 0 and s.frames_tx > s.frames_rx * 0.9
    assert status.rx_bad_frames > 0, "the firmware's decoder dropped the damaged frames it got"
    assert session.counters.reboots == 0
    assert report["b_to_a"]["bytes_in"] == s.bytes_tx


def test_a_lost_home_frame_is_recovered_from_the_drive_that_waits_for_home(
        tmp_path: Path, clean: tuple[dict[str, Any], KbSnapshot]) -> None:
    """Rule 5's HOME may be the frame the line loses; the DRIVE that follows it (STOP,
    source 4, "waiting for home") says the same, so the robot is still sent home."""
    with InProcessFirmware(tmp_path / "robot.flash") as link:
        hello = flasher.upload(link, SPEC.firmware_config())
        link.command(KbClear())
        track = load_track(RING)
        session = Session(link, LineWorld(track), track)
        session.config_crc = hello.config_crc
        session.follow_kb(KbSnapshot())
        hears = session._on_message
        link.listeners.remove(hears)
        lost: list[Home] = []
        link.listeners.append(lambda m: lost.append(m) if isinstance(m, Home) else hears(m))
        training = train(session, SPEC)
        session.set_mode(Mode.IDLE)
        kb = session.read_kb()
    assert lost and session.counters.homes == len(lost), "every HOME was lost, every one was answered"
    assert (training, kb) == clean


def test_at_115200_baud_the_100_hz_loop_keeps_up(tmp_path: Path) -> None:
    track = load_track(RING)
    ticks, period = 300, 0.010
    with VirtualLine(tmp_path, "--baud", "115200") as line, FirmwareOn(line.a, tmp_path / "robot.flash"):
        port, link = connect(line.b)
        try:
            session = Session(link, LineWorld(track), track)
            session.set_mode(Mode.LEARN_RL)
            obs = session.world.reset(seed=1)
            before = link.stats.bytes_tx, link.stats.bytes_rx
            start = time.monotonic()
            waits: list[float] = []
            for k in range(ticks):
                # The robot's clock: one tick every 10 ms of wall time, as on the real part.
                delay = start + k * period - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                t0 = time.monotonic()
                drive = session.tick(obs)
                waits.append(time.monotonic() - t0)
                obs = session.world.step(drive.pwm_left, drive.pwm_right)
            sent, received = link.stats.bytes_tx - before[0], link.stats.bytes_rx - before[1]
        finally:
            port.close()
        report = line.stop()
    assert session.counters.ticks == ticks
    assert link.stats.retries == 0 and link.stats.timeouts == 0, "no tick needed a resend"
    busiest = max(report["a_to_b"]["peak_utilisation"], report["b_to_a"]["peak_utilisation"])
    assert 0 < busiest < 1
    # The bytes of one tick, both ways, are what the docs say a tick costs (34), or a
    # little more when an EVENT, HOME or TELEMETRY came with it.
    assert 34 <= (sent + received) / ticks < 60
    waits.sort()
    late = sum(w > period for w in waits)
    # Measured, not asserted (wall time): shown with pytest -s, quoted in the README.
    print(f"\n100 Hz over 115200 baud: {ticks} ticks, {link.stats.retries} resent, {late} answered later than "
          f"10 ms; tick (SENSORS to DRIVE) median {1000 * waits[ticks // 2]:.2f} ms, "
          f"99th percentile {1000 * waits[ticks * 99 // 100]:.2f} ms, max {1000 * waits[-1]:.2f} ms; "
          f"{(sent + received) / ticks:.1f} bytes a tick; line busy in the busiest second "
          f"{100 * report['b_to_a']['peak_utilisation']:.1f} % host->firmware, "
          f"{100 * report['a_to_b']['peak_utilisation']:.1f} % firmware->host")


def test_a_host_whose_firmware_died_gives_up_in_one_sentence(tmp_path: Path) -> None:
    track = load_track(RING)
    with VirtualLine(tmp_path) as line, FirmwareOn(line.a, tmp_path / "robot.flash") as fw:
        port, link = connect(line.b)
        try:
            session = Session(link, LineWorld(track), track)
            session.set_mode(Mode.LEARN_RL)
            obs = session.world.reset(seed=1)
            for _ in range(50):
                drive = session.tick(obs)
                obs = session.world.step(drive.pwm_left, drive.pwm_right)
            fw.kill()
            t0 = time.monotonic()
            with pytest.raises(LinkError) as info:
                session.tick(obs)
            waited = time.monotonic() - t0
        finally:
            port.close()
    text = str(info.value)
    assert re.fullmatch(rf"no DRIVE from the firmware for t_ms={obs.t_ms} after \d+ tries "
                        r"(of 0\.5 s each|in \d+\.\d s) \(is it running and on this port\?\)", text), text
    assert "\n" not in text
    assert 1.9 < waited < 10, "it waited its budget of 4 x 0.5 s, and did not hang"


def test_djsm_run_with_no_firmware_on_the_port_exits_2_with_one_error_line(tmp_path: Path) -> None:
    with VirtualLine(tmp_path) as line:
        proc = subprocess.run(
            [sys.executable, "-m", "host.cli", "run", "--port", line.b, "--track", RING, "--quiet",
             "--log", str(tmp_path / "run.jsonl")],
            capture_output=True, text=True, timeout=60,
        )
        line.stop()
    assert proc.returncode == 2
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("djsm run: error:")]
    assert errors == ["djsm run: error: no HELLO from the firmware after 4 tries of 0.5 s each "
                      "(is it running and on this port?)"], proc.stderr
    # Besides that sentence, stderr says only where the session log went; no traceback.
    others = [ln for ln in proc.stderr.splitlines() if ln not in errors]
    assert all(ln.startswith("log: ") for ln in others), proc.stderr
    assert proc.stdout == ""
