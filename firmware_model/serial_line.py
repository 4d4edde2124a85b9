"""A pyserial port as the UART driver sees it: ``read_some`` never blocks, ``wait`` does.

Where the port has a file descriptor (a tty, a pty) a read is one ``os.read``, a write
one ``os.write`` and a wait one ``select``: the receive interrupt of a real part costs nothing, and in the
model every system call of the control tick counts.  Ports without one (``loop://``,
``socket://``) go through pyserial's own calls.

A wait first polls the descriptor for up to ``SPIN_S`` before it sleeps in ``select``:
in lockstep the next frame comes a fraction of a millisecond after the last reply, and
a process woken from ``select`` pays the scheduler's wake-up latency on every tick.  A
real superloop polls its RX flag the same way; the host's pty port does likewise.
Spinning pays only while the host has a core of its own; where the cores are taken,
the spin holds the core the host needs to send the next frame, so a spin that ends
without a byte is left out of the next waits, more of them each time in a row.
"""

from __future__ import annotations

import os
import select
import time
from typing import Any

#: How long a wait polls before it sleeps (seconds).
SPIN_S = 0.0005
#: The most waits a spin that found nothing is left out for (the backoff doubles up to it).
MAX_SPIN_BACKOFF = 256


class SerialLine:
    def __init__(self, port: Any, spin_s: float = SPIN_S, wake_fd: int | None = None) -> None:
        self.port = port
        self.spin_s = spin_s
        #: Readable when a signal came (``signal.set_wakeup_fd``): a wait ends at once then,
        #: so a reset or a stop is served now, not after the wait's timeout.
        self.wake_fd = wake_fd
        try:
            self._fd: int | None = port.fileno()
        except (AttributeError, OSError, ValueError):
            self._fd = None
        self.timeout = port.timeout if port.timeout is not None else 0.05
        self._skip = 0  # waits left that do not spin
        self._backoff = 1  # waits the next spin that finds nothing leaves out

    def read_some(self, max_bytes: int) -> bytes:
        """What has arrived, at most ``max_bytes``, without waiting."""
        if max_bytes <= 0:
            return b""
        if self._fd is not None:
            try:
                return os.read(self._fd, max_bytes)
            except (BlockingIOError, InterruptedError):
                return b""
        waiting = self.port.in_waiting
        return self.port.read(min(waiting, max_bytes)) if waiting else b""

    def wait(self, timeout: float) -> bool:
        """Block until a byte has arrived or ``timeout`` seconds passed."""
        if self._fd is not None:
            fds = [self._fd]
            if self.spin_s > 0 and timeout > 0 and self._spin_now():
                end = time.perf_counter() + min(self.spin_s, timeout)
                while time.perf_counter() < end:
                    if select.select(fds, [], [], 0)[0]:
                        self._backoff = 1
                        return True
                self._skip, self._backoff = self._backoff, min(2 * self._backoff, MAX_SPIN_BACKOFF)
            if self.wake_fd is None:
                readable, _, _ = select.select(fds, [], [], timeout)
                return bool(readable)
            readable, _, _ = select.select([self._fd, self.wake_fd], [], [], timeout)
            if self.wake_fd in readable:
                try:
                    os.read(self.wake_fd, 256)  # the signal numbers: their handlers already ran
                except (BlockingIOError, InterruptedError):
                    pass
            return self._fd in readable
        deadline = time.monotonic() + timeout
        while not self.port.in_waiting:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.001)
        return True

    def _spin_now(self) -> bool:
        """Whether this wait may spin (False while a spin that found nothing backs off)."""
        if self._skip:
            self._skip -= 1
            return False
        return True

    def write(self, data: bytes) -> int | None:
        """Send ``data`` whole: one ``os.write`` where the line takes it all, pyserial's
        waiting write for whatever a full line leaves over."""
        if self._fd is None:
            return self.port.write(data)
        try:
            n = os.write(self._fd, data)
        except (BlockingIOError, InterruptedError):
            n = 0
        if n < len(data):
            self.port.write(data[n:])
        return len(data)

    def close(self) -> None:
        self.port.close()
