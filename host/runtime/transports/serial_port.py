"""Any pyserial port (device path, ``loop://``, ``socket://``, ``rfc2217://``) as a Port."""

from __future__ import annotations

import serial

from host.errors import LinkError


def open_error(exc: BaseException) -> str:
    """Why pyserial could not open a port, once.

    pyserial wraps the OS error in a SerialException whose text repeats the port and
    the OS error's own text; the OS error's reason alone says it."""
    for cause in (exc.__cause__, exc.__context__):
        if isinstance(cause, OSError) and cause.strerror and not isinstance(cause, serial.SerialException):
            return cause.strerror
        # termios.error (a file that is no tty): (errno, text), not an OSError.
        if cause is not None and len(cause.args) == 2 and isinstance(cause.args[1], str):
            return f"not a serial device ({cause.args[1]})"
    return str(exc)


class SerialPort:
    """A pyserial ``Serial`` with :meth:`read_available`."""

    def __init__(self, url: str, baudrate: int = 115200, timeout: float = 0.05) -> None:
        try:
            self.serial = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
        except (serial.SerialException, ValueError) as exc:
            raise LinkError(f"cannot open serial port {url}: {open_error(exc)}; give a serial device "
                            "(e.g. /dev/ttyUSB0) or a pyserial URL (loop://, socket://HOST:PORT)") from exc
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
