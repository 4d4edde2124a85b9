"""An in-memory serial pair: two ends, each reading what the other wrote.

Used where the firmware runs in the host's process (sweeps, benchmarks): every byte
still goes through framing on both sides, only the OS is left out.  Reads never
block; the host pumps the firmware between its writes and reads.
"""

from __future__ import annotations


class MemoryEnd:
    """One end of a :class:`MemoryPair`; pyserial-like."""

    def __init__(self) -> None:
        self._inbox = bytearray()
        self.peer: MemoryEnd | None = None
        self.timeout: float | None = 0.0
        self.is_open = True

    @property
    def in_waiting(self) -> int:
        return len(self._inbox)

    def read(self, size: int = 1) -> bytes:
        data = bytes(self._inbox[:size])
        del self._inbox[:size]
        return data

    def read_some(self, max_bytes: int) -> bytes:
        """At most ``max_bytes`` of what has arrived (the firmware's UART reads so)."""
        return self.read(max_bytes)

    def wait(self, timeout: float) -> bool:
        return bool(self._inbox)

    def read_available(self, wait: bool) -> bytes:
        """Everything that has arrived; never waits (the peer is pumped, not awaited)."""
        data = bytes(self._inbox)
        self._inbox.clear()
        return data

    def write(self, data: bytes) -> int:
        assert self.peer is not None
        self.peer._inbox += data
        return len(data)

    def reset_input_buffer(self) -> None:
        self._inbox.clear()

    def close(self) -> None:
        self.is_open = False


def memory_pair() -> tuple[MemoryEnd, MemoryEnd]:
    """(host end, firmware end), joined."""
    a, b = MemoryEnd(), MemoryEnd()
    a.peer, b.peer = b, a
    return a, b
