"""The firmware's command line: open the port, boot, serve until SIGINT/SIGTERM."""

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
from .serial_line import SerialLine


def build_parser(prog: str = "python -m firmware_model") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Run the DJSM firmware model on a serial port.")
    p.add_argument("--port", help="serial device path or pyserial URL (e.g. /dev/pts/3, loop://)")
    p.add_argument("--flash", default="robot.flash", help="the EEPROM file (created with defaults if missing)")
    p.add_argument("--baud", type=int, default=115200, help="baud rate of a real UART (default 115200)")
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
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    try:
        board = Board(SerialLine(port), args.flash)
        board.run(lambda: bool(stop))
    except FirmwareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except serial.SerialException as exc:
        # The other end went away (pty closed): a board without a host just stops.
        print(f"firmware: port closed ({exc})", file=sys.stderr)
        return 0
    finally:
        port.close()
    return 0
