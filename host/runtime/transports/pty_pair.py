"""Two virtual serial ports joined back to back, as socat's pair of raw ptys would be.

Each port is a pty whose slave device a program opens like any serial device
(``djsm firmware --port A``, ``djsm run --port B``).  The relay keeps both masters
and moves bytes between them, in both directions, through a
:class:`~host.runtime.vport.Channel`, which may pace them at a baud rate and inject faults.
Bytes are held until their time and released by one select loop that wakes at the
next byte's due time, never by sleeping per byte.

The relay keeps each slave open itself, so a master never reads EIO while a program
on that side is (re)starting, which is what lets a firmware process be killed and
started again on the same device.  A side whose program reads nothing for a long
time does not make the relay grow without bound: beyond ``RX_FIFO`` bytes waiting
for it, the oldest are lost and counted, as a UART receiver's overrun would lose them.
"""

from __future__ import annotations

import os
import select
import termios
import time
import tty
from collections.abc import Callable
from types import TracebackType

from host.errors import LinkError
from host.runtime.vport import Channel

#: Bytes read from a master at a time.
READ_CHUNK = 4096
#: Bytes the relay keeps for a side that is not reading, beyond what its pty buffers.
RX_FIFO = 4096
#: Longest the loop sleeps when nothing is due (how soon it sees ``should_stop``).
MAX_WAIT_S = 0.2


class PtyPair:
    """Ports A and B; ``a_to_b`` carries what is written on A to B, ``b_to_a`` the reverse."""

    def __init__(self, a_to_b: Channel, b_to_a: Channel, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self._fds: list[int] = []
        masters: list[int] = []
        self.devices: tuple[str, str]
        names = []
        try:
            for _ in range(2):
                master, slave = os.openpty()
                self._fds += [master, slave]
                tty.setraw(slave, termios.TCSANOW)
                os.set_blocking(master, False)
                masters.append(master)
                names.append(os.ttyname(slave))
        except OSError as exc:
            self.close()
            raise LinkError(f"cannot create a virtual serial port: {exc.strerror}") from exc
        self.devices = (names[0], names[1])
        self._a, self._b = masters
        # source master -> (its channel, the master the channel's bytes go to)
        self._routes = {self._a: (a_to_b, self._b), self._b: (b_to_a, self._a)}
        self._out = {self._a: bytearray(), self._b: bytearray()}
        self.channels = (a_to_b, b_to_a)

    def serve(self, should_stop: Callable[[], bool], wake_fd: int | None = None) -> None:
        """Relay until ``should_stop()``; a byte on ``wake_fd`` (a signal's wake-up pipe)
        makes the loop look at ``should_stop`` at once."""
        reads = [self._a, self._b] + ([wake_fd] if wake_fd is not None else [])
        while not should_stop():
            now = self.clock()
            timeout = MAX_WAIT_S
            for channel, _ in self._routes.values():
                due = channel.next_due()
                if due is not None:
                    timeout = min(timeout, max(0.0, due - now))
            writes = [fd for fd, buf in self._out.items() if buf]
            ready, writable, _ = select.select(reads, writes, [], timeout)
            now = self.clock()
            for fd in ready:
                if fd == wake_fd:
                    try:
                        os.read(fd, 512)
                    except (BlockingIOError, InterruptedError):
                        pass
                    continue
                try:
                    data = os.read(fd, READ_CHUNK)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError as exc:
                    raise LinkError(f"virtual serial port read failed: {exc.strerror}") from exc
                if data:
                    self._routes[fd][0].push(data, now)
            for channel, dst in self._routes.values():
                released = channel.take(now)
                if released:
                    self._out[dst] += released
                self._flush(dst, channel)

    def _flush(self, dst: int, channel: Channel) -> None:
        buf = self._out[dst]
        if not buf:
            return
        try:
            n = os.write(dst, buf)
        except BlockingIOError:
            n = 0
        except OSError as exc:
            raise LinkError(f"virtual serial port write failed: {exc.strerror}") from exc
        del buf[:n]
        if len(buf) > RX_FIFO:
            lost = len(buf) - RX_FIFO
            del buf[:lost]
            channel.stats.overflow_bytes += lost

    def close(self) -> None:
        for fd in self._fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self._fds = []

    def __enter__(self) -> PtyPair:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
