"""A serial cable between two device paths, for tests of commands that take ``--port``.

Two ptys joined back to back by a thread: what is written to one slave comes out of
the other.  The firmware process opens one device, the ``djsm`` command the other,
each exactly as it would open a USB-serial adapter.  :class:`Robot` is the firmware
model as a process on one end, with its flash file, started and killed by the test.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import termios
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path
from types import TracebackType


class NullModem:
    def __init__(self) -> None:
        self._fds: list[int] = []
        self._masters: list[int] = []
        self.devices: list[str] = []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave, termios.TCSANOW)
            os.set_blocking(master, False)
            # The slave stays open here so a master never reads EIO while no one holds its end.
            self._fds += [master, slave]
            self._masters.append(master)
            self.devices.append(os.ttyname(slave))
        self.bytes_from = [0, 0]  # bytes that came out of device 0 / device 1
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        a, b = self._masters
        peer = {a: b, b: a}
        while not self._stop.is_set():
            ready, _, _ = select.select([a, b], [], [], 0.02)
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except (BlockingIOError, OSError):
                    continue
                self.bytes_from[0 if fd == a else 1] += len(data)
                view = memoryview(data)
                while view:
                    try:
                        view = view[os.write(peer[fd], view):]
                    except BlockingIOError:
                        select.select([], [peer[fd]], [], 0.1)
                    except OSError:
                        break

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        for fd in self._fds:
            os.close(fd)
        self._fds = []

    def __enter__(self) -> "NullModem":
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class Robot:
    """A firmware process on one end of a null modem, the other end for the host:
    ``python -m firmware_model``, or what ``command`` (device, flash) -> argv starts."""

    def __init__(self, flash: Path, command: Callable[[str, str], list[str]] | None = None) -> None:
        self.flash = flash
        self.command = command
        self.cable = NullModem()
        self.port = self.cable.devices[1]
        self.proc: subprocess.Popen[bytes] | None = None
        self.start()

    def start(self) -> None:
        device = self.cable.devices[0]
        argv = (self.command(device, str(self.flash)) if self.command is not None else
                [sys.executable, "-m", "firmware_model", "--port", device, "--flash", str(self.flash)])
        # The firmware is up once its boot HELLO has come through the cable (counted from
        # before the start: a fast firmware says HELLO before Popen returns).
        spoke = self.cable.bytes_from[0]
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 20
        while self.cable.bytes_from[0] == spoke:
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.stop()
                raise RuntimeError("the firmware process sent nothing after starting")
            time.sleep(0.01)

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
            self.proc = None

    def close(self) -> None:
        self.stop()
        self.cable.close()
