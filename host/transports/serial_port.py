"""Any pyserial port (device path, ``loop://``, ``socket://``, ``rfc2217://``) as a Port."""

from __future__ import annotations

import serial

from ..errors import LinkError


class SerialPort:
    """A pyserial ``Serial`` with :meth:`read_available`."""

    def __init__(self, url: str, baudrate: int = 115200, timeout: float = 0.05) -> None:
        try:
            self.serial = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
        except (serial.SerialException, ValueError) as exc:
            raise LinkError(f"cannot open serial port {url!r}: {exc}") from exc
        self.url = url

    @property
    def timeout(self) -> float | None:
        return self.serial.timeout

    @property
    def in_waiting(self) -> int:
        return self.serial.in_waiting

    def read_available(self, wait: bool) -> bytes:
        try:
            n = self.serial.in_waiting
            if n:
                return self.serial.read(n)
            if not wait:
                return b""
            data = self.serial.read(1)  # waits up to the timeout
            if data:
                more = self.serial.in_waiting
                if more:
                    data += self.serial.read(more)
            return data
        except serial.SerialException as exc:
            raise LinkError(f"serial port {self.url!r} failed: {exc}") from exc

    def write(self, data: bytes) -> int:
        try:
            return self.serial.write(data) or len(data)
        except serial.SerialException as exc:
            raise LinkError(f"serial port {self.url!r} failed: {exc}") from exc

    def reset_input_buffer(self) -> None:
        self.serial.reset_input_buffer()

    def close(self) -> None:
        self.serial.close()
