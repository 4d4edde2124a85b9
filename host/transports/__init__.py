"""Transports picked by URL or device path, one small module each.

* a device path (``/dev/ttyUSB0``, ``/dev/pts/7``) or any pyserial URL (``loop://``,
  ``socket://``, ``rfc2217://``) opens through pyserial;
* :mod:`.pty` makes a fresh virtual serial port for a firmware process;
* :mod:`.memory` joins host and an in-process firmware with no OS in between.
"""

from __future__ import annotations

import serial

from ..errors import LinkError
from .base import Port


def open_port(url: str, baudrate: int = 115200, timeout: float = 0.05) -> Port:
    """Open a device path or pyserial URL as a port."""
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout)
    except (serial.SerialException, ValueError) as exc:
        raise LinkError(f"cannot open serial port {url!r}: {exc}") from exc


__all__ = ["Port", "open_port"]
