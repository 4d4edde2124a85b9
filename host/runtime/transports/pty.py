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
#: low-latency trade (a little CPU while waiting for a fast reply).  It pays only
#: while the peer has a core of its own: where the cores are taken (other loops side
#: by side, other work on the machine), a spinning reader holds the core its peer needs
#: to answer, and every tick costs the whole spin.  So a spin that ends without a reply
#: is not tried again for a while (:class:`SpinBackoff`).
SPIN_S = 0.0005
#: The most waits a spin that found nothing is left out for (the backoff doubles up to it).
MAX_SPIN_BACKOFF = 256


class SpinBackoff:
    """Whether the next wait may spin: after a spin that caught nothing, the next
    ``backoff`` waits sleep at once, ``backoff`` doubling with each such spin in a row
    (up to MAX_SPIN_BACKOFF) and falling back to 1 when a spin catches its reply.

    On a machine with a core to spare the replies come within the spin and it spins
    every time; where the spin itself keeps the peer off the CPU, it is tried once in
    a growing number of waits, so its cost shrinks to a fraction of a tick."""

    def __init__(self) -> None:
        self.skip = 0
        self.backoff = 1

    def may_spin(self) -> bool:
        if self.skip:
            self.skip -= 1
            return False
        return True

    def caught(self) -> None:
        self.backoff = 1

    def missed(self) -> None:
        self.skip = self.backoff
        self.backoff = min(2 * self.backoff, MAX_SPIN_BACKOFF)


class PtyPort:
    """The master side of a pty, with the pyserial calls the host uses."""

    def __init__(self, spin_s: float | None = None) -> None:
        self.spin_s = SPIN_S if spin_s is None else spin_s
        self.spin = SpinBackoff()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self.timeout: float | None = 0.05

    def read_available(self, wait: bool) -> bytes:
        """What has arrived; with ``wait``, up to ``timeout`` for the first byte."""
        if self._master < 0:
            raise LinkError("pty is closed")
        if wait and self.spin_s > 0 and self.spin.may_spin():
            data = self._poll_briefly()
            if data:
                self.spin.caught()
                return data
            self.spin.missed()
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
