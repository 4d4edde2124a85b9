"""The C firmware for the ATmega328P in simavr: its build, its host program, and the
wire contract against the model for the bytes no host would send.

The protocol suites that both backends run are elsewhere (``firmware_command``
fixture); the closed-loop differential is ``test_c_differential.py``.  Here: the
generated header is the model's, the build fits the part and HELLO says so, the
host program's command line (fresh pty, SIGTERM, parent death, a missing build),
and a differential of framing faults and of random frames against the model in
this process, which must leave the AVR alive and answering.
"""

from __future__ import annotations

import json
import os
import random
import signal
import struct
import subprocess
import sys
import termios
import time
import tty
from collections.abc import Iterator
from pathlib import Path

import pytest

from firmware_model import memory_map as mm
from fwharness import RawClient, random_inputs
from host.runtime import avr
from host.runtime.transports.pty import PtyPort
from protocol import (
    FirmwareConfig, Frame, FrameDecoder, HelloReq, MsgType, Ping, StatusReq, crc32, encode_frame, encode_message,
)
from protocol.messages import Pong
from protocol.config_image import IMAGE_SIZE
from paths import REPO, RING

RAM_FIELD = {MsgType.HELLO: 7, MsgType.TELEMETRY: 34}


def normalised(frame: Frame) -> tuple[int, int, bytes]:
    at = RAM_FIELD.get(frame.type)
    payload = frame.payload if at is None else frame.payload[:at] + b"\0\0" + frame.payload[at + 2:]
    return frame.type, frame.seq, payload


def test_the_generated_header_is_the_models() -> None:
    script = REPO / "firmware_model" / "avr" / "gen_layout.py"
    fresh = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True).stdout
    committed = (REPO / "firmware_model" / "avr" / "djsm_layout.h").read_text()
    assert committed == fresh, "firmware_model/avr/djsm_layout.h is stale: run gen_layout.py (see its docstring)"
    assert f"#define MM_UART_TX_RING              {mm.UART_TX_RING}" in committed
    assert f"#define IMAGE_SIZE                   {IMAGE_SIZE}" in committed


def test_the_stack_workload_runs_every_command_the_host_sends() -> None:
    data = (REPO / "firmware_model" / "avr" / "stack_workload.bin").read_bytes()
    types = {f.type for f in FrameDecoder().feed(data)}
    host_types = {MsgType.PING, MsgType.HELLO_REQ, MsgType.SENSORS, MsgType.TEACH, MsgType.HOMED,
                  MsgType.SET_MODE, MsgType.CFG_BEGIN, MsgType.CFG_DATA, MsgType.CFG_COMMIT, MsgType.CFG_READ,
                  MsgType.KB_READ, MsgType.KB_CLEAR, MsgType.KB_WRITE, MsgType.KB_SAVE, MsgType.STATUS_REQ}
    assert host_types - {MsgType.PING, MsgType.HELLO_REQ} <= types


def test_make_firmware_fits_the_part_and_hello_reports_the_real_build(avr_built: None, tmp_path: Path) -> None:
    p = subprocess.run(["make", "-s", "-C", str(REPO), "firmware"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    ram = next(line for line in p.stdout.splitlines() if line.startswith("RAM:"))
    used = int(ram.split()[1])
    assert used <= 2048 and "stack high-water" in ram
    assert "text" in p.stdout and "EEPROM: 1024 / 1024" in p.stdout
    stack = json.loads((avr.BUILD / "stack.json").read_text())
    assert stack["static_ram"] + stack["stack_high_water"] == used
    assert (avr.BUILD / "djsm.hex").read_text().startswith(":")
    board = Avr(tmp_path / "robot.flash")
    try:
        board.send(encode_message(HelloReq(), 1), 2)
    finally:
        assert board.close() == 0
    hello = board.frames[-1].message()
    assert hello.ram_used == stack["static_ram"] + mm.STACK_RESERVE <= hello.ram_total == 2048
    assert hello.eeprom_used == mm.eeprom_used(FirmwareConfig().capacity)
    assert hello.config_crc == crc32(FirmwareConfig().to_image()[:-4])


# --- driving the AVR with raw bytes ----------------------------------------------------


class Avr:
    """djsm-simavr on the slave of a pty this test holds; frames read as they come."""

    def __init__(self, flash: Path) -> None:
        self.pty = PtyPort()
        self.proc = subprocess.Popen(avr.command(self.pty.device, str(flash)), stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.decoder = FrameDecoder()
        self.frames: list[Frame] = []

    def wait_frames(self, n: int, timeout: float = 3.0) -> None:
        deadline = time.monotonic() + timeout
        while len(self.frames) < n and time.monotonic() < deadline:
            self.frames += self.decoder.feed(self.pty.read_available(True))

    def send(self, data: bytes, expect_total: int) -> None:
        self.pty.write(data)
        self.wait_frames(expect_total)

    def close(self) -> int:
        self.proc.terminate()
        code = self.proc.wait(10)
        assert self.proc.stderr is not None
        self.stderr = self.proc.stderr.read().decode()
        self.proc.stderr.close()
        self.pty.close()
        return code


@pytest.fixture
def pair(avr_built: None, tmp_path: Path) -> Iterator[tuple[RawClient, Avr]]:
    """The model in this process and the AVR over a pty, each on a fresh flash file."""
    model = RawClient(tmp_path / "model.flash")
    board = Avr(tmp_path / "avr.flash")
    board.wait_frames(1)
    try:
        yield model, board
    finally:
        model.close()
        code = board.close()
        assert code == 0, board.stderr


def run_both(model: RawClient, board: Avr, inputs: list[bytes]) -> None:
    """Each input to both; the AVR must answer every one with the model's frames."""
    booted = len(model.boot_messages)  # HELLO
    total = booted
    model_frames: list[tuple[int, int, bytes]] = []
    for data in inputs:
        model.host.write(data)
        model.board.poll()
        got = model.decoder.feed(model.host.read(model.host.in_waiting))
        model_frames += [normalised(f) for f in got]
        total += len(got)
        board.send(data, total)
    avr_frames = [normalised(f) for f in board.frames[booted:]]
    assert len(avr_frames) == len(model_frames)
    for i, (m, a) in enumerate(zip(model_frames, avr_frames)):
        assert a == m, f"answer {i} differs: model {m}, avr {a}"


def test_framing_faults_are_dropped_counted_and_resynchronised_as_the_model_does(
        pair: tuple[RawClient, Avr]) -> None:
    model, board = pair
    good = encode_message(Ping(7), 1)
    body = bytearray(good)
    body[3] ^= 0x40  # a flipped bit: bad CRC (or bad COBS)
    inputs = [
        b"\x00\x00\x00",                       # idle line: nothing
        b"garbage without a delimiter" + good,  # resync at the 0x00 that ends the ping
        good,
        bytes(body),                           # dropped, counted
        b"\x01\x01\x00",                       # too short
        b"\x05\x01\x02\x00",                   # bad COBS: the block runs past the end
        b"\x01" * 300 + b"\x00",               # too long for the buffer
        encode_frame(MsgType.STATUS_REQ, 9),   # the counters, as the model counts them
        encode_frame(0x7F, 10, b"xyz"),        # unknown type
        encode_frame(MsgType.SENSORS, 11, bytes(11)),  # bad length
        encode_frame(MsgType.SENSORS, 12, struct.pack("<I4H", 5, 1024, 0, 0, 0)),  # out of range
        encode_message(StatusReq(), 13),
    ]
    run_both(model, board, inputs)
    telemetry = board.frames[-1].message()
    assert telemetry.rx_bad_frames == 5 and telemetry.nacks == 3


def test_random_frames_get_the_models_answers_and_leave_the_avr_alive(pair: tuple[RawClient, Avr]) -> None:
    model, board = pair
    inputs = random_inputs(random.Random(17), 1200)
    inputs += [encode_message(StatusReq(), 1), encode_message(Ping(0xC0FFEE), 2), encode_message(HelloReq(), 3)]
    run_both(model, board, inputs)
    assert board.frames[-2].message() == Pong(0xC0FFEE)
    assert board.frames[-1].type == MsgType.HELLO


# --- the host program's command line ---------------------------------------------------


def test_djsm_firmware_avr_makes_a_pty_answers_on_it_and_stops_on_sigterm(avr_built: None, tmp_path: Path) -> None:
    flash = tmp_path / "robot.flash"
    proc = subprocess.Popen([sys.executable, "-m", "host.cli", "firmware", "--avr", "--flash", str(flash)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith(avr.PTY_MARKER), line
        device = line[len(avr.PTY_MARKER):].strip()
        fd = os.open(device, os.O_RDWR | os.O_NOCTTY)
        try:
            tty.setraw(fd, termios.TCSANOW)
            os.write(fd, encode_message(Ping(99), 5))
            decoder, frames = FrameDecoder(), []
            deadline = time.monotonic() + 5
            while not any(f.type == MsgType.PONG for f in frames) and time.monotonic() < deadline:
                frames += decoder.feed(os.read(fd, 4096))
            assert [f.type for f in frames] == [MsgType.HELLO, MsgType.PONG]
        finally:
            os.close(fd)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()  # type: ignore[union-attr]
        proc.stderr.close()  # type: ignore[union-attr]
    assert flash.stat().st_size == 1024 and flash.read_bytes()[:4] != b"\xff" * 4  # factory config stored


def running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except OSError:
        return False


def test_the_host_program_dies_with_its_parent(avr_built: None, tmp_path: Path) -> None:
    flash = tmp_path / "robot.flash"
    parent = subprocess.Popen(
        [sys.executable, "-c",
         "import subprocess, sys, time\n"
         f"p = subprocess.Popen({avr.command(None, str(flash))!r}, stdout=subprocess.PIPE, text=True)\n"
         "p.stdout.readline(); print(p.pid, flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    parent.stdout.close()
    deadline = time.monotonic() + 10
    while running(child):
        assert time.monotonic() < deadline, "djsm-simavr outlived its parent"
        time.sleep(0.05)


def test_a_missing_build_is_one_clear_error(tmp_path: Path) -> None:
    env = dict(os.environ, DJSM_AVR_BUILD=str(tmp_path / "nothing"))
    for argv in (["firmware", "--avr", "--port", "/dev/null"], ["run", "--avr", "--quiet", "--log",
                                                                  str(tmp_path / "log.jsonl")]):
        p = subprocess.run([sys.executable, "-m", "host.cli", *argv], capture_output=True, text=True, env=env,
                           timeout=60, stdin=subprocess.DEVNULL)
        assert p.returncode == 2
        errors = [line for line in p.stderr.splitlines() if "error" in line]
        assert len(errors) == 1 and "AVR firmware is not built" in errors[0], p.stderr
        assert "make firmware" in errors[0]


def test_djsm_bench_avr_reports_the_tick_in_microseconds_at_16_mhz(avr_built: None, tmp_path: Path) -> None:
    out = tmp_path / "avr.json"
    ring = RING
    p = subprocess.run([sys.executable, "-m", "host.cli", "bench", "--avr", "--quick", "--track", ring,
                        "--json", str(out)], capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    assert r["avr_f_cpu_hz"] == 16_000_000 and r["avr_ticks"] > 1000
    assert 0 < r["avr_tick_busy_p50_us"] <= r["avr_tick_busy_p99_us"] <= r["avr_tick_busy_max_us"]
    assert r["avr_tick_busy_p99_us"] <= r["avr_tick_p99_us"]
    assert r["avr_tick_busy_max_us"] < 2000, "the worst tick is over the 2 ms goal"
    assert r["avr_ram_peak"] <= 2048
    assert "AVR control tick p50 / p99 / max" in p.stdout


def test_realtime_mode_answers_and_the_memory_map_names_the_build(avr_built: None, tmp_path: Path) -> None:
    pty = PtyPort()
    proc = subprocess.Popen(avr.command(pty.device, str(tmp_path / "robot.flash"), realtime=True),
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        decoder, frames = FrameDecoder(), []
        start = time.monotonic()
        pty.write(encode_message(Ping(5), 1))
        while len(frames) < 2 and time.monotonic() - start < 5:
            frames += decoder.feed(pty.read_available(True))
        assert [f.type for f in frames] == [MsgType.HELLO, MsgType.PONG]
    finally:
        proc.terminate()
        assert proc.wait(10) == 0
        pty.close()
    p = subprocess.run([sys.executable, "-m", "host.cli", "firmware", "--avr", "--memory-map"],
                       capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert p.returncode == 0 and ".bss" in p.stdout and "stack_high_water" in p.stdout, p.stderr
