"""The firmware's command line: open the port, boot, serve until SIGINT/SIGTERM.

SIGUSR1 is the board's reset pin: a power-on reset in the same process, the board
built anew on the same port from what its flash file holds then (RAM, counters and
the UART's rings start from nothing, the unasked HELLO follows).  That is what a
programmer does to a real part: hold it in reset, write its EEPROM, release it; the
host uses it to flash robots it started ahead of time (``host.lab.starts``).  A
signal wakes the superloop at once (``signal.set_wakeup_fd``), so neither a reset
nor a stop waits for the idle timeout.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Sequence

import serial

from protocol import FirmwareConfig

from . import memory_map as mm
from .board import Board
from .errors import FirmwareError
from .flash import Flash
from .serial_line import SPIN_S, SerialLine

#: The signal that pulls the board's reset pin.
RESET_SIGNAL = signal.SIGUSR1


def build_parser(prog: str = "python -m firmware_model") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Run the DJSM firmware model on a serial port.")
    p.add_argument("--port", help="serial device path or pyserial URL (e.g. /dev/pts/3, loop://)")
    p.add_argument("--flash", default="robot.flash", help="the EEPROM file (created with defaults if missing)")
    p.add_argument("--baud", type=int, default=115200, help="baud rate of a real UART (default 115200)")
    p.add_argument("--spin-us", type=int, default=round(SPIN_S * 1e6), metavar="US",
                   help="how long the superloop polls the port before it sleeps, microseconds "
                        f"(default {round(SPIN_S * 1e6)}; 0 where several boards share few cores)")
    p.add_argument("--memory-map", action="store_true", help="print the memory map and exit")
    return p


def _open_error(exc: BaseException) -> str:
    """Why pyserial could not open the port, once (its text repeats the OS error's)."""
    for cause in (exc.__cause__, exc.__context__):
        if isinstance(cause, OSError) and cause.strerror and not isinstance(cause, serial.SerialException):
            return cause.strerror
        if cause is not None and len(cause.args) == 2 and isinstance(cause.args[1], str):
            return f"not a serial device ({cause.args[1]})"  # termios.error: a file that is no tty
    return str(exc)


def _capacity_in(path: str) -> tuple[int, ...]:
    """The table capacities of the config in the flash file at ``path``, which stays as it is.

    Opening a flash file formats it when it is short, so the map is read from a copy."""
    with tempfile.TemporaryDirectory(prefix="djsm-fw-") as tmp:
        copy = os.path.join(tmp, "robot.flash")
        shutil.copyfile(path, copy)
        flash = Flash(copy)
        try:
            return tuple(flash.load_config().config.capacity)
        finally:
            flash.close()


def main(argv: Sequence[str] | None = None, prog: str = "python -m firmware_model") -> int:
    args = build_parser(prog).parse_args(argv)
    if args.memory_map:
        capacity = FirmwareConfig().capacity
        if os.path.exists(args.flash):  # the map of the config in that flash, else the defaults
            try:
                capacity = _capacity_in(args.flash)
            except FirmwareError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            except OSError as exc:
                print(f"error: cannot read flash file {args.flash}: {exc.strerror}", file=sys.stderr)
                return 2
        print(mm.format_map(capacity))
        return 0
    if not args.port:
        print("error: --port is required (a device path or a pyserial URL)", file=sys.stderr)
        return 2
    try:
        port = serial.serial_for_url(args.port, baudrate=args.baud, timeout=0.05)
    except (serial.SerialException, ValueError) as exc:
        print(f"error: cannot open port {args.port}: {_open_error(exc)}", file=sys.stderr)
        return 2
    stop: list[int] = []
    reset: list[int] = []
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    # Installed before the first boot: a host that saw HELLO may pull the pin.
    signal.signal(RESET_SIGNAL, lambda signum, _frame: reset.append(signum))
    size_before = os.path.getsize(args.flash) if os.path.isfile(args.flash) else None
    line = SerialLine(port, spin_s=max(args.spin_us, 0) / 1e6, wake_fd=wake_r)
    try:
        board = Board(line, args.flash)
        _say(f"serving port {args.port} with flash file {args.flash}{_flash_change(size_before)}; "
             "stop with Ctrl-C")
        while True:
            board.run(lambda: bool(stop or reset))
            if stop:
                break
            reset.clear()
            board.flash.close()
            board = Board(line, args.flash)  # power-on reset: everything read from flash again
            _say(f"reset: booted again from flash file {args.flash}")
    except FirmwareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except serial.SerialException as exc:
        # The other end went away (pty closed): a board without a host just stops.
        _say(f"port closed ({exc})")
        return 0
    finally:
        port.close()
    why = f"by {signal.Signals(stop[0]).name}" if stop else "(the host went away)"
    _say(f"stopped {why}; flash file {args.flash} kept")
    return 0


def _say(text: str) -> None:
    # stderr: stdout stays free for what a script might read (the memory map).
    print(f"firmware: {text}", file=sys.stderr, flush=True)


def _flash_change(size_before: int | None) -> str:
    """What boot did to the flash file, for the line that says it is served."""
    if size_before is None:
        return f" (created: {mm.EEPROM_TOTAL} bytes, the factory config)"
    if size_before != mm.EEPROM_TOTAL:
        return (f" (it was {size_before} bytes, not {mm.EEPROM_TOTAL}: formatted to {mm.EEPROM_TOTAL}, "
                "the readable regions kept)")
    return ""
