"""A fresh virtual serial port: one pseudo-terminal, raw, 8N1.

The firmware process opens the slave by its device path like any serial device;
the host keeps the master.  The slave is set raw here, before the firmware opens
it, so no byte the host writes early is echoed or translated by the line
discipline, and the host keeps a slave descriptor open so the master never reads
EIO while the firmware is (re)starting.
"""

from __future__ import annotations

import os
import select
import time
import termios
import tty

from host.errors import LinkError

#: More than any burst the firmware sends between two reads.
READ_CHUNK = 4096
#: How long a waiting read polls before it sleeps in select.  In lockstep the reply
#: comes within a fraction of a millisecond, and a thread woken from select pays the
#: pty's wake-up latency on every tick; polling that briefly first is the usual
#: low-latency trade (a little CPU while waiting for a fast reply).  It pays when one
#: loop has the machine; loops side by side set it to 0 (see :mod:`host.lab.starts`),
#: since spinning hosts then take the cores their firmware processes need.
SPIN_S = 0.0005


class PtyPort:
    """The master side of a pty, with the pyserial calls the host uses."""

    def __init__(self, spin_s: float | None = None) -> None:
        self.spin_s = SPIN_S if spin_s is None else spin_s
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self.timeout: float | None = 0.05

    def read_available(self, wait: bool) -> bytes:
        """What has arrived; with ``wait``, up to ``timeout`` for the first byte."""
        if self._master < 0:
            raise LinkError("pty is closed")
        if wait and self.spin_s > 0:
            data = self._poll_briefly()
            if data:
                return data
        if wait:
            r, _, _ = select.select([self._master], [], [], self.timeout)
            if not r:
                return b""
        try:
            return os.read(self._master, READ_CHUNK)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as exc:
            raise LinkError(f"pty read failed: {exc.strerror}") from exc

    def _poll_briefly(self) -> bytes:
        end = time.perf_counter() + self.spin_s
        while time.perf_counter() < end:
            try:
                data = os.read(self._master, READ_CHUNK)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError as exc:
                raise LinkError(f"pty read failed: {exc.strerror}") from exc
            if data:
                return data
        return b""

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
            except BlockingIOError:
                select.select([], [self._master], [], 1.0)
                continue
            except OSError as exc:
                raise LinkError(f"pty write failed: {exc.strerror}") from exc
            view = view[n:]
        return len(data)

    def reset_input_buffer(self) -> None:
        while True:
            try:
                if not os.read(self._master, 4096):
                    return
            except (BlockingIOError, OSError):
                return

    def close(self) -> None:
        for fd in (self._master, self._slave):
            if fd >= 0:
                os.close(fd)
        self._master = self._slave = -1

    def __enter__(self) -> "PtyPort":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
