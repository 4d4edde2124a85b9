"""The firmware's command line: open the port, boot, serve until SIGINT/SIGTERM.

SIGUSR1 is the board's reset pin: a power-on reset in the same process, the board
built anew on the same port from what its flash file holds then (RAM, counters and
the UART's rings start from nothing, the unasked HELLO follows).  That is what a
programmer does to a real part: hold it in reset, write its EEPROM, release it; the
host uses it to flash robots it started ahead of time (``host.lab.starts``).  A
signal wakes the superloop at once (``signal.set_wakeup_fd``), so neither a reset
nor a stop waits for the idle timeout.

Several ``--port``/``--flash`` pairs make a rack: one board per pair, each in a
process of its own forked from this one once the imports are done and every port is
open, so a board's memory is its own as on separate parts, and the rack pays for one
Python start-up, not one per board (a host starts a run's evaluation robots this
way).  The first board is served by this process, which passes every signal it gets
on to the others: one SIGUSR1 resets every board from its own flash file, one
SIGTERM stops them all, and this process exits once the others have.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Callable, Sequence

import serial

from protocol import FirmwareConfig

from . import memory_map as mm
from .board import Board
from .native import NativeBoard
from .errors import FirmwareError
from .flash import Flash
from .serial_line import SPIN_S, SerialLine

#: The signal that pulls the board's reset pin.
RESET_SIGNAL = signal.SIGUSR1
#: The flash file of a board given no --flash.
DEFAULT_FLASH = "robot.flash"


def build_parser(prog: str = "python -m firmware_model") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Run the DJSM firmware model on a serial port.")
    p.add_argument("--port", action="append",
                   help="serial device path or pyserial URL (e.g. /dev/pts/3, loop://); given again "
                        "with a --flash each time, a rack of boards")
    p.add_argument("--flash", action="append",
                   help="the EEPROM file (created with defaults if missing; default robot.flash)")
    p.add_argument("--baud", type=int, default=115200, help="baud rate of a real UART (default 115200)")
    p.add_argument("--spin-us", type=int, default=round(SPIN_S * 1e6), metavar="US",
                   help="how long the superloop polls the port before it sleeps, microseconds "
                        f"(default {round(SPIN_S * 1e6)}; 0 where several boards share few cores)")
    p.add_argument("--memory-map", action="store_true", help="print the memory map and exit")
    p.add_argument("--native", action="store_true",
                   help="run the C firmware compiled for this machine in place of the model (built on "
                        "first use with the system's C compiler; the same frames on the wire)")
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
    flashes: list[str] = args.flash or [DEFAULT_FLASH]
    if args.memory_map:
        if len(flashes) > 1:
            print("error: --memory-map reads one flash file; give --flash once", file=sys.stderr)
            return 2
        return _print_map(flashes[0])
    ports: list[str] = args.port or []
    if not ports:
        print("error: --port is required (a device path or a pyserial URL)", file=sys.stderr)
        return 2
    if len(ports) > 1 and len(flashes) != len(ports):
        print(f"error: a rack of {len(ports)} boards needs one --flash per --port, "
              f"got {len(flashes)} --flash", file=sys.stderr)
        return 2
    if len(set(flashes)) != len(flashes):
        print("error: each board of a rack needs a flash file of its own", file=sys.stderr)
        return 2
    opened = []
    for name in ports:
        try:
            opened.append(serial.serial_for_url(name, baudrate=args.baud, timeout=0.05))
        except (serial.SerialException, ValueError) as exc:
            for port in opened:
                port.close()
            print(f"error: cannot open port {name}: {_open_error(exc)}", file=sys.stderr)
            return 2
    boards = list(zip(ports, opened, flashes))
    spin_s = max(args.spin_us, 0) / 1e6
    others: list[int] = []
    for index in range(1, len(boards)):
        pid = os.fork()
        if pid == 0:  # this board's own process, with this board's port alone
            for i, (_, port, _) in enumerate(boards):
                if i != index:
                    port.close()
            name, port, flash = boards[index]
            os._exit(_serve(name, port, flash, spin_s, [], f"firmware[{index + 1}]", args.native))
        others.append(pid)
    for _, port, _ in boards[1:]:
        port.close()
    name, port, flash = boards[0]
    code = _serve(name, port, flash, spin_s, others, "firmware[1]" if others else "firmware", args.native)
    _signal_all(others, signal.SIGTERM)  # this board has stopped, whyever: so does the rack
    for pid in others:
        _, status = os.waitpid(pid, 0)
        code = code or os.waitstatus_to_exitcode(status)
    return code


def _print_map(path: str) -> int:
    capacity = FirmwareConfig().capacity
    if os.path.exists(path):  # the map of the config in that flash, else the defaults
        try:
            capacity = _capacity_in(path)
        except FirmwareError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            print(f"error: cannot read flash file {path}: {exc.strerror}", file=sys.stderr)
            return 2
    print(mm.format_map(capacity))
    return 0


def _serve(name: str, port: serial.SerialBase, flash_path: str, spin_s: float, others: list[int],
           who: str, native: bool = False) -> int:
    """Boot the board on ``port`` from ``flash_path`` and serve it until a stop signal or
    until the host goes away; the signals that come are passed on to ``others`` (the
    processes of the rack's other boards).  ``native``: the C firmware's board."""
    make_board = NativeBoard if native else Board
    if native:
        who += " (native C)"
    stop: list[int] = []
    reset: list[int] = []
    # A pipe per process: a signal must wake the superloop of the board it came to.
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)

    def on(seen: list[int]) -> Callable[[int, object], None]:
        def handler(signum: int, _frame: object) -> None:
            seen.append(signum)
            _signal_all(others, signum)
        return handler

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on(stop))
    if others:
        # A rack is its boards together: one that ends (a bad flash file, its port gone)
        # stops the others, so that the host sees the rack end with that board's error.
        def board_ended(_signum: int, _frame: object) -> None:
            stop.append(signal.SIGCHLD)
            _signal_all(others, signal.SIGTERM)

        signal.signal(signal.SIGCHLD, board_ended)
        if any(os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) for pid in others):
            board_ended(signal.SIGCHLD, None)  # it ended before the handler was there
    # Installed before the first boot: a host that saw HELLO may pull the pin.
    signal.signal(RESET_SIGNAL, on(reset))
    size_before = os.path.getsize(flash_path) if os.path.isfile(flash_path) else None
    line = SerialLine(port, spin_s=spin_s, wake_fd=wake_r)
    try:
        board = make_board(line, flash_path)
        _say(who, f"serving port {name} with flash file {flash_path}{_flash_change(size_before)}; "
             "stop with Ctrl-C")
        while True:
            board.run(lambda: bool(stop or reset))
            if stop:
                break
            reset.clear()
            board.flash.close()
            board = make_board(line, flash_path)  # power-on reset: everything read from flash again
            _say(who, f"reset: booted again from flash file {flash_path}")
    except FirmwareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except serial.SerialException as exc:
        # The other end went away (pty closed): a board without a host just stops.
        _say(who, f"port closed ({exc})")
        return 0
    finally:
        port.close()
    if not stop:
        why = "(the host went away)"
    elif stop[0] == signal.SIGCHLD:
        why = "(another board of the rack stopped)"
    else:
        why = f"by {signal.Signals(stop[0]).name}"
    _say(who, f"stopped {why}; flash file {flash_path} kept")
    return 0


def _signal_all(pids: list[int], signum: int) -> None:
    """Send ``signum`` to each of the rack's other boards still running."""
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signum)


def _say(who: str, text: str) -> None:
    # stderr: stdout stays free for what a script might read (the memory map).
    print(f"{who}: {text}", file=sys.stderr, flush=True)


def _flash_change(size_before: int | None) -> str:
    """What boot did to the flash file, for the line that says it is served."""
    if size_before is None:
        return f" (created: {mm.EEPROM_TOTAL} bytes, the factory config)"
    if size_before != mm.EEPROM_TOTAL:
        return (f" (it was {size_before} bytes, not {mm.EEPROM_TOTAL}: formatted to {mm.EEPROM_TOTAL}, "
                "the readable regions kept)")
    return ""
