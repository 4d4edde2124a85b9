"""What the host needs of a port: pyserial's ``write``/``close`` and one read call.

``read_available(wait)`` returns the bytes that have arrived, waiting up to the port's
timeout for the first one when ``wait`` is true; it is the one read a push decoder
needs, and each transport implements it the cheapest way it can.
"""

from __future__ import annotations

from typing import Protocol


class Port(Protocol):
    timeout: float | None

    def read_available(self, wait: bool) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def close(self) -> None: ...
