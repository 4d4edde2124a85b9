"""The C firmware compiled for this machine (``firmware_model.native``): the model's
answers to every byte, a board's memory its own, the model's flash file, and one
clear error where it cannot be built.

The closed loops against the model are in ``test_c_differential.py`` and the wire
contract over a pty in the suites that take ``firmware_command`` (backend ``native``).
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

from fwharness import RawClient, random_inputs
from paths import RING
from protocol import (
    CfgBegin, CfgData, FirmwareConfig, HelloReq, KbRead, KbSave, KbTable, Mode, MsgType, Ping, Sensors,
    SetMode, StatusReq, crc32, encode_frame, encode_message,
)
from protocol.messages import Ack, Hello, KbItems, Telemetry, decode_payload


@pytest.fixture(autouse=True)
def _needs_native(native_built: None) -> None:
    """Every test here runs the native build (skipped, said so, without a C compiler)."""


def both(tmp_path: Path) -> tuple[RawClient, RawClient]:
    return RawClient(tmp_path / "model.flash"), RawClient(tmp_path / "native.flash", native=True)


def answers(client: RawClient, data: bytes) -> list[tuple[int, int, bytes]]:
    client.host.write(data)
    client.board.poll()
    return [(f.type, f.seq, f.payload) for f in client.decoder.feed(client.host.read(client.host.in_waiting))]


@pytest.mark.parametrize("seed", (17, 23))
def test_random_frames_get_the_models_answers_byte_for_byte(tmp_path: Path, seed: int) -> None:
    model, native = both(tmp_path)
    assert model.boot_messages == native.boot_messages
    inputs = random_inputs(random.Random(seed), 1500)
    inputs += [encode_message(StatusReq(), 1), encode_message(Ping(0xC0FFEE), 2), encode_message(HelloReq(), 3)]
    got_model: list[tuple[int, int, bytes]] = []
    got_native: list[tuple[int, int, bytes]] = []
    for data in inputs:
        got_model += answers(model, data)
        got_native += answers(native, data)
    assert len(got_native) == len(got_model)
    for i, (m, n) in enumerate(zip(got_model, got_native)):
        assert n == m, f"answer {i} differs: model {m}, native {n}"
    assert got_native[-2][0] == MsgType.PONG and got_native[-1][0] == MsgType.HELLO
    kinds = {t for t, _, _ in got_model}
    assert {MsgType.NACK, MsgType.ACK, MsgType.DRIVE, MsgType.TELEMETRY}.issubset(kinds)
    model.close()
    native.close()


def upload_frames(config: FirmwareConfig) -> list[bytes]:
    image = config.to_image()
    frames = [encode_message(CfgBegin(len(image), crc32(image)), 1)]
    for i, off in enumerate(range(0, len(image), 60)):
        frames.append(encode_message(CfgData(off, image[off:off + 60]), 2 + i))
    return frames


def test_a_commit_reboots_and_the_frames_after_it_in_the_same_read_are_answered(tmp_path: Path) -> None:
    """The watchdog reset after CFG_COMMIT loads a fresh copy of the library: the ACK, the
    new config's HELLO, then the PING that came in the same write, as the model answers."""
    model, native = both(tmp_path)
    config = FirmwareConfig(seed=99, target="P1 OR P4")
    for frame in upload_frames(config):
        assert answers(native, frame) == answers(model, frame)
    commit_and_ping = encode_frame(MsgType.CFG_COMMIT, 40) + encode_message(Ping(5), 41)
    got = answers(native, commit_and_ping)
    assert got == answers(model, commit_and_ping)
    assert [t for t, _, _ in got] == [MsgType.ACK, MsgType.HELLO, MsgType.PONG]
    hello = decode_payload(MsgType.HELLO, got[1][2])
    assert isinstance(hello, Hello) and hello.config_crc == crc32(config.to_image()[:-4])
    assert native.board.boots == 2
    status = encode_message(StatusReq(), 42)
    assert answers(native, status) == answers(model, status)
    model.close()
    native.close()


def learn(client: RawClient, ticks: int) -> None:
    client.send(SetMode(Mode.LEARN_RL))
    rng = random.Random(5)
    for t in range(ticks):
        adc = tuple(rng.choice((100, 900)) for _ in range(4))
        client.send(Sensors(10 * t, adc))


def kb_words(client: RawClient, table: KbTable) -> tuple[int, ...]:
    items = [m for m in client.send(KbRead(table, 0, 64)) if isinstance(m, KbItems)]
    return items[0].words


def test_two_boards_in_one_process_keep_memories_of_their_own(tmp_path: Path) -> None:
    """Each board is its own copy of the library: what one learns the other never holds."""
    a = RawClient(tmp_path / "a.flash", native=True)
    b = RawClient(tmp_path / "b.flash", native=True)
    alone = RawClient(tmp_path / "alone.flash")
    learn(a, 300)
    learn(alone, 300)
    assert kb_words(a, KbTable.POS_EXAMPLES) == kb_words(alone, KbTable.POS_EXAMPLES) != ()
    assert kb_words(b, KbTable.POS_EXAMPLES) == () and kb_words(b, KbTable.NEG_EXAMPLES) == ()
    status = [m for m in b.send(StatusReq()) if isinstance(m, Telemetry)][0]
    assert status.unknown_states == 0
    for c in (a, b, alone):
        c.close()


def test_the_flash_file_is_the_models_both_ways(tmp_path: Path) -> None:
    """A knowledge base saved by the native board boots on the model, and the reverse."""
    for writer_native in (True, False):
        flash = tmp_path / f"kb-{writer_native}.flash"
        writer = RawClient(flash, native=writer_native)
        learn(writer, 300)
        writer.send(SetMode(Mode.IDLE))
        words = kb_words(writer, KbTable.POS_EXAMPLES)
        assert words and any(isinstance(m, Ack) for m in writer.send(KbSave()))
        writer.close()
        reader = RawClient(flash, native=not writer_native)
        assert kb_words(reader, KbTable.POS_EXAMPLES) == words
        status = [m for m in reader.send(StatusReq()) if isinstance(m, Telemetry)][0]
        assert status.flash_status == 0 and status.examples_pos == len(words)
        reader.close()


def run_cli(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, **env}, stdin=subprocess.DEVNULL)


def test_without_a_c_compiler_native_is_one_clear_error_and_auto_runs_the_model(tmp_path: Path) -> None:
    env = {"CC": "no-such-cc", "DJSM_NATIVE_DIR": str(tmp_path / "build")}
    fw = run_cli(["-m", "firmware_model", "--native", "--port", "loop://", "--flash", str(tmp_path / "f")], env)
    assert fw.returncode == 2
    assert "no C compiler (no-such-cc) found" in fw.stderr and "the model runs without it" in fw.stderr
    sweep = ["-m", "host.cli", "sweep", "--target", "P2", "--seeds", "1", "--track", RING, "--max-train-s", "5",
             "--quiet", "--json", str(tmp_path / "s.json")]
    forced = run_cli([*sweep, "--firmware", "native"], env)
    assert forced.returncode == 2 and "the native firmware cannot run here: no C compiler" in forced.stderr
    assert not (tmp_path / "s.json").exists()  # refused before any run
    auto = run_cli(sweep, env)
    assert auto.returncode == 0, auto.stderr
    assert "firmware model" in auto.stdout and (tmp_path / "s.json").exists()
    assert not (tmp_path / "build").exists() or not list((tmp_path / "build").glob("*.so"))


def test_raw_byte_streams_of_any_length_get_the_models_answers(tmp_path: Path) -> None:
    """Garbage with and without delimiters, frames too long for the buffer, and frames
    split across writes at every length, then a PING: the model's answers and counters."""
    model, native = both(tmp_path)
    rng = random.Random(3)
    ping = encode_message(Ping(0xBEEF), 9)
    stream = b"".join([
        bytes(rng.randrange(1, 256) for _ in range(5000)), ping,  # no delimiter for 5000 bytes
        b"\x01" * 300 + b"\x00", ping,                            # too long for the buffer
        bytes(rng.randrange(256) for _ in range(4000)), b"\x00", ping,
    ])
    got_model: list[tuple[int, int, bytes]] = []
    got_native: list[tuple[int, int, bytes]] = []
    at = 0
    while at < len(stream):
        n = rng.choice((1, 2, 3, 7, 64, 255, 256, 257, 600))
        got_model += answers(model, stream[at:at + n])
        got_native += answers(native, stream[at:at + n])
        at += n
    status = encode_message(StatusReq(), 10)
    got_model += answers(model, status)
    got_native += answers(native, status)
    assert got_native == got_model
    # The first PING ends the 5000 bytes' frame and goes with it; the other two are answered.
    assert [t for t, _, _ in got_native].count(MsgType.PONG) == 2
    telemetry = decode_payload(MsgType.TELEMETRY, got_native[-1][2])
    assert isinstance(telemetry, Telemetry) and telemetry.rx_bad_frames > 0 and telemetry.rx_dropped_bytes > 5000
    model.close()
    native.close()
