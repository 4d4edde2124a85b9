"""What the host needs of a port: the small subset of pyserial's ``Serial`` API."""

from __future__ import annotations

from typing import Protocol


class Port(Protocol):
    timeout: float | None

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def close(self) -> None: ...
