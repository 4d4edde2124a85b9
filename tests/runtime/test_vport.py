"""djsm vport: the line model byte for byte, and the relay as its own process on real ptys.

The harness classes here (:class:`VirtualLine`, :class:`FirmwareOn`) are the
two-process deployment of the README as tests run it: ``djsm vport`` in one process,
``python -m firmware_model`` on its port A, the host on port B.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import TracebackType

import pytest
import serial

from host.cli import main as djsm
from host.errors import UsageError
from host.runtime.vport import BURST_MAX, Channel, LineModel, describe
from protocol.limits import BITS_PER_BYTE_8N1

# --- harness shared with the other fault tests -------------------------------------------


class VirtualLine:
    """``djsm vport ARGS`` as a process: ``a`` and ``b`` are its devices; ``stop()``
    ends it with a signal and returns the report it wrote."""

    def __init__(self, tmp: Path, *args: str) -> None:
        self.report_path = tmp / "vport.json"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "host.cli", "vport", *args, "--json", str(self.report_path)],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        assert self.proc.stdout is not None
        self.a = self._line()
        self.b = self._line()
        self.output = ""
        self.report: dict | None = None

    def _line(self) -> str:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().strip()  # "" at once if the process ended
        if not line.startswith("/dev/"):
            self.proc.kill()
            self.proc.wait(5)
            raise RuntimeError(f"djsm vport printed {line!r}, not a device path")
        return line

    def stop(self, sig: int = signal.SIGTERM) -> dict:
        if self.report is None:
            self.proc.send_signal(sig)
            out, err = self.proc.communicate(timeout=10)
            self.output = out
            assert self.proc.returncode == 0, err
            self.report = json.loads(self.report_path.read_text())
        return self.report

    def __enter__(self) -> VirtualLine:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


class FirmwareOn:
    """``python -m firmware_model --port DEVICE --flash FILE``; killed and started again at will."""

    def __init__(self, device: str, flash: Path) -> None:
        self.device = device
        self.flash = flash
        self.proc: subprocess.Popen[bytes] | None = None
        self.start()

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "firmware_model", "--port", self.device, "--flash", str(self.flash)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )

    def kill(self) -> None:
        """A power cut: SIGKILL, nothing flushed."""
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait(5)
            self.proc = None

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        self.proc.terminate()
        try:
            code = self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait(5)
        self.proc = None
        return code

    def __enter__(self) -> FirmwareOn:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


def read_exactly(port: serial.Serial, n: int, timeout: float = 5.0) -> bytes:
    got = b""
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        got += port.read(n - len(got))
    return got


# --- the line model, pure ---------------------------------------------------------------

DATA = bytes((i * 7 + 3) & 0xFF for i in range(20000))


def test_a_clean_unpaced_line_delivers_every_byte_at_once() -> None:
    line = LineModel()
    out, due = line.transmit(DATA, 5.0)
    assert out == DATA and due == []
    s = line.stats
    assert (s.bytes_in, s.bytes_out, s.bits_flipped, s.bytes_dropped, s.bursts) == (len(DATA), len(DATA), 0, 0, 0)


def test_pacing_is_ten_bit_times_a_byte_and_bytes_queue_behind_each_other() -> None:
    line = LineModel(baud=115200)
    bt = BITS_PER_BYTE_8N1 / 115200
    _, due = line.transmit(b"abc", 1.0)
    assert due == pytest.approx([1.0 + bt, 1.0 + 2 * bt, 1.0 + 3 * bt])
    # Handed over while the line is still busy: they follow the last byte queued.
    _, more = line.transmit(b"de", 1.0 + bt)
    assert more == pytest.approx([1.0 + 4 * bt, 1.0 + 5 * bt])
    # After an idle gap the line starts at once.
    _, later = line.transmit(b"f", 2.0)
    assert later == pytest.approx([2.0 + bt])
    assert line.stats.busy_s == pytest.approx(6 * bt)


def test_utilisation_is_busy_time_over_the_span_and_the_busiest_second() -> None:
    line = LineModel(baud=100000)  # 0.1 ms a byte
    for k in range(100):  # 100 ticks at 100 Hz, 18 bytes each: 18 % of the line
        line.transmit(bytes(18), 10.0 + k * 0.01)
    s = line.stats
    assert s.busy_s == pytest.approx(0.18)
    assert s.utilisation() == pytest.approx(0.18 / (0.99 + 0.0018))
    assert 0.17 < s.peak_utilisation() <= 0.181
    # Faster than the line can carry them: it is busy all the time, and no more.
    jammed = LineModel(baud=10000)
    for k in range(100):
        jammed.transmit(bytes(18), 10.0 + k * 0.01)
    assert jammed.stats.utilisation() == pytest.approx(1.0)


def test_bit_errors_flip_data_bits_at_the_rate_asked() -> None:
    ber = 1e-3
    line = LineModel(ber=ber, seed=4)
    out, _ = line.transmit(DATA * 5, 0.0)
    assert len(out) == len(DATA) * 5
    flipped = sum(bin(a ^ b).count("1") for a, b in zip(out, DATA * 5))
    bits = 8 * len(out)
    assert flipped == line.stats.bits_flipped
    # Within 5 standard deviations of the binomial mean.
    assert abs(flipped - ber * bits) < 5 * math.sqrt(ber * bits)
    assert line.stats.bytes_flipped == sum(a != b for a, b in zip(out, DATA * 5))


def test_drops_lose_bytes_at_the_rate_asked_and_keep_the_rest_in_order() -> None:
    line = LineModel(drop=0.01, seed=2)
    data = bytes(range(256)) * 400  # every byte value, so what went is visible
    out, _ = line.transmit(data, 0.0)
    lost = line.stats.bytes_dropped
    assert len(out) == len(data) - lost
    assert abs(lost - 0.01 * len(data)) < 5 * math.sqrt(0.01 * len(data))
    it = iter(data)
    assert all(b in it for b in out), "what arrives is a subsequence of what was sent"


def test_garbage_comes_in_bursts_of_1_to_16_bytes() -> None:
    line = LineModel(garbage=0.002, seed=9)
    data = bytes(50000)  # zeros: noise is whatever is not zero, or extra length
    out, _ = line.transmit(data, 0.0)
    s = line.stats
    assert len(out) == len(data) + s.garbage_bytes
    assert abs(s.bursts - 0.002 * len(data)) < 5 * math.sqrt(0.002 * len(data))
    assert s.bursts <= s.garbage_bytes <= BURST_MAX * s.bursts
    assert s.garbage_bytes / s.bursts == pytest.approx((1 + BURST_MAX) / 2, rel=0.2)


def test_the_same_seed_gives_the_same_faults_however_the_bytes_are_chunked() -> None:
    kwargs = dict(ber=2e-3, drop=3e-3, garbage=1e-3, seed=7, stream="a_to_b")
    whole, _ = LineModel(**kwargs).transmit(DATA, 0.0)  # type: ignore[arg-type]
    chunked = LineModel(**kwargs)  # type: ignore[arg-type]
    pieces, pos, size = [], 0, 1
    while pos < len(DATA):
        pieces.append(chunked.transmit(DATA[pos : pos + size], 0.0)[0])
        pos += size
        size = size % 37 + 1
    assert b"".join(pieces) == whole != DATA
    other_seed, _ = LineModel(**{**kwargs, "seed": 8}).transmit(DATA, 0.0)  # type: ignore[dict-item]
    other_way, _ = LineModel(**{**kwargs, "stream": "b_to_a"}).transmit(DATA, 0.0)  # type: ignore[dict-item]
    assert other_seed != whole and other_way != whole


def test_lost_bytes_and_noise_take_line_time() -> None:
    line = LineModel(baud=10000, drop=0.5, garbage=0.2, seed=1)
    out, due = line.transmit(bytes(1000), 0.0)
    s = line.stats
    assert len(due) == len(out)
    assert due == sorted(due)
    slots = 1000 + s.garbage_bytes
    assert s.busy_s == pytest.approx(slots * BITS_PER_BYTE_8N1 / 10000)
    assert due[-1] <= s.busy_s + 1e-9


@pytest.mark.parametrize("kwargs", [dict(ber=-0.1), dict(drop=1.5), dict(garbage=float("nan")), dict(baud=-9600)])
def test_values_out_of_range_are_a_usage_error(kwargs: dict) -> None:
    with pytest.raises(UsageError):
        LineModel(**kwargs)


def test_a_channel_holds_bytes_until_they_are_due() -> None:
    ch = Channel(LineModel(baud=1000), quantum=0.0)  # 10 ms a byte
    ch.push(b"xyz", 0.0)
    assert ch.next_due() == pytest.approx(0.01)
    assert ch.take(0.005) == b""
    assert ch.take(0.0201) == b"xy"
    assert ch.pending() == 1
    assert ch.take(1.0) == b"z" and ch.next_due() is None


def test_a_channel_keeps_only_what_is_in_flight() -> None:
    ch = Channel(LineModel())
    for k in range(100):
        ch.push(bytes(1000), float(k))
        assert ch.take(float(k)) == bytes(1000)
    assert ch.pending() == 0 and len(ch._data) < 10000


def test_the_report_names_every_fault() -> None:
    line = LineModel(baud=115200, ber=0.01, drop=0.01, garbage=0.01, seed=3)
    line.transmit(DATA, 0.0)
    text = describe("A->B", line.stats, 115200)
    s = line.stats
    for part in (f"{s.bytes_in} bytes in", f"{s.bits_flipped} bits flipped in {s.bytes_flipped} bytes",
                 f"{s.bytes_dropped} bytes dropped", f"{s.bursts} bursts of noise ({s.garbage_bytes} bytes)",
                 "at 115200 baud"):
        assert part in text


# --- the relay, as its own process on real ptys --------------------------------------------


def test_vport_prints_a_then_b_and_relays_both_ways_until_sigterm(tmp_path: Path) -> None:
    with VirtualLine(tmp_path) as line:
        a = serial.serial_for_url(line.a, timeout=0.2)
        b = serial.serial_for_url(line.b, timeout=0.2)
        try:
            payload = bytes(range(256)) * 8
            a.write(payload)
            assert read_exactly(b, len(payload)) == payload
            b.write(b"back\x00again")
            assert read_exactly(a, 10) == b"back\x00again"
        finally:
            a.close()
            b.close()
        report = line.stop(signal.SIGTERM)
    assert line.a != line.b
    assert report["devices"] == [line.a, line.b]
    assert report["a_to_b"]["bytes_in"] == report["a_to_b"]["bytes_out"] == 2048
    assert report["b_to_a"]["bytes_out"] == 10
    lines = line.output.splitlines()
    assert "stopped by SIGTERM" in lines[0]
    assert lines[1].startswith("A->B: 2048 bytes in, 2048 out") and lines[2].startswith("B->A: 10 bytes in")


def test_vport_stops_on_sigint_and_reports_the_faults_it_made(tmp_path: Path) -> None:
    with VirtualLine(tmp_path, "--ber", "0.01", "--drop", "0.01", "--seed", "5") as line:
        a = serial.serial_for_url(line.a, timeout=0.1)
        b = serial.serial_for_url(line.b, timeout=0.1)
        try:
            payload = bytes(range(1, 256)) * 40
            a.write(payload)
            got = read_exactly(b, len(payload), timeout=1.0)
        finally:
            a.close()
            b.close()
        report = line.stop(signal.SIGINT)
    stats = report["a_to_b"]
    assert "stopped by SIGINT" in line.output
    assert stats["bits_flipped"] > 0 and stats["bytes_dropped"] > 0
    assert len(got) == stats["bytes_out"] == len(payload) - stats["bytes_dropped"]
    # The same seed over the same bytes: the very faults the line model makes.
    model = LineModel(ber=0.01, drop=0.01, seed=5, stream="a_to_b")
    assert model.transmit(payload, 0.0)[0] == got


def test_vport_paces_at_the_baud_rate(tmp_path: Path) -> None:
    with VirtualLine(tmp_path, "--baud", "115200") as line:
        a = serial.serial_for_url(line.a, timeout=0.2)
        b = serial.serial_for_url(line.b, timeout=0.2)
        try:
            a.write(bytes(1152))  # 0.1 s of line
            assert len(read_exactly(b, 1152)) == 1152
        finally:
            a.close()
            b.close()
        report = line.stop()
    assert report["a_to_b"]["busy_s"] == pytest.approx(0.1)
    assert 0 < report["a_to_b"]["utilisation"] <= 1.0


def test_bad_options_are_one_clear_error_before_any_port_is_made(capsys: pytest.CaptureFixture[str]) -> None:
    assert djsm(["vport", "--ber", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["djsm vport: error: --ber 2: a probability, 0..1"]


def test_the_firmware_and_the_host_talk_through_it(tmp_path: Path) -> None:
    from host.runtime.link import Link
    from host.runtime.transports import open_port
    from protocol import Hello, HelloReq, Ping, Pong

    with VirtualLine(tmp_path) as line, FirmwareOn(line.a, tmp_path / "robot.flash"):
        port = open_port(line.b, timeout=0.01)
        try:
            link = Link(port, retries=19)  # the firmware process may still be starting
            hello = link.ask(HelloReq(), Hello)
            assert isinstance(hello, Hello) and hello.proto_version == 1
            assert link.ask(Ping(77), Pong) == Pong(77)
        finally:
            port.close()
        report = line.stop()
    assert report["b_to_a"]["bytes_in"] == link.stats.bytes_tx
    assert os.path.exists(tmp_path / "robot.flash")
