"""The spin before a wait backs off where it catches nothing, on both ends of a pty.

A spin that ends without a reply means the peer had no core to answer on (or was
not answering at all): spinning again would only hold that core.  These tests drive
the two backoffs by hand, without timing anything.
"""

from __future__ import annotations

import os
from pathlib import Path

from firmware_model.serial_line import MAX_SPIN_BACKOFF, SerialLine
from host.runtime.transports.pty import MAX_SPIN_BACKOFF as HOST_MAX, PtyPort, SpinBackoff


def test_a_spin_that_catches_nothing_is_left_out_of_more_waits_each_time() -> None:
    spin = SpinBackoff()
    assert spin.may_spin()
    skipped = []
    for _ in range(12):
        spin.missed()
        n = 0
        while not spin.may_spin():
            n += 1
        skipped.append(n)
    assert skipped[:4] == [1, 2, 4, 8]
    assert max(skipped) == HOST_MAX, "the backoff stops growing"
    spin.caught()
    spin.missed()
    assert not spin.may_spin() and spin.may_spin(), "a caught reply brings the backoff back to one wait"


def test_the_host_pty_backs_off_when_no_reply_comes_and_spins_again_after_one() -> None:
    port = PtyPort(spin_s=0.0001)
    port.timeout = 0.0
    try:
        assert port.read_available(wait=True) == b""  # nothing came within the spin
        assert port.spin.skip == 1 and port.spin.backoff == 2
        os.write(port._slave, b"x")
        assert port.read_available(wait=True) == b"x"  # a wait that did not spin
        os.write(port._slave, b"y")
        assert port.read_available(wait=True) == b"y"  # a spin that caught its reply
        assert port.spin.backoff == 1
    finally:
        port.close()


class _Fd:
    """A pyserial-like port over one end of a pipe."""

    timeout = 0.0

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def fileno(self) -> int:
        return self.fd


def test_the_firmware_line_backs_off_the_same_way() -> None:
    r, w = os.pipe()
    try:
        line = SerialLine(_Fd(r), spin_s=0.0001)
        backoffs = []
        for _ in range(12):
            assert line.wait(0.001) is False
            backoffs.append(line._backoff)
            while line._skip:
                assert line.wait(0.001) is False  # these waits do not spin
        assert backoffs[:3] == [2, 4, 8] and max(backoffs) == MAX_SPIN_BACKOFF
        os.write(w, b"x")
        assert line.wait(0.01) is True  # a spin that found its byte
        assert line._backoff == 1
    finally:
        os.close(r)
        os.close(w)


def test_the_model_can_be_started_not_spinning(tmp_path: Path) -> None:
    from host.runtime.firmware_process import FirmwareProcess, model_command
    from protocol import Ping, Pong

    assert model_command("/dev/x", "f.flash", "python", spin_us=0)[-2:] == ["--spin-us", "0"]
    assert "--spin-us" not in model_command("/dev/x", "f.flash", "python")
    with FirmwareProcess(tmp_path / "robot.flash", spin_s=0.0, spin_us=0) as link:
        assert link.ask(Ping(5), Pong) == Pong(5)
