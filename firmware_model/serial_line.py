"""A pyserial port as the UART driver sees it: ``read_some`` never blocks, ``wait`` does.

Where the port has a file descriptor (a tty, a pty) a read is one ``os.read`` and a
wait one ``select``: the receive interrupt of a real part costs nothing, and in the
model every system call of the control tick counts.  Ports without one (``loop://``,
``socket://``) go through pyserial's own calls.
"""

from __future__ import annotations

import os
import select
import time
from typing import Any


class SerialLine:
    def __init__(self, port: Any) -> None:
        self.port = port
        try:
            self._fd: int | None = port.fileno()
        except (AttributeError, OSError, ValueError):
            self._fd = None
        self.timeout = port.timeout if port.timeout is not None else 0.05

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
            readable, _, _ = select.select([self._fd], [], [], timeout)
            return bool(readable)
        deadline = time.monotonic() + timeout
        while not self.port.in_waiting:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.001)
        return True

    def write(self, data: bytes) -> int | None:
        return self.port.write(data)

    def close(self) -> None:
        self.port.close()
