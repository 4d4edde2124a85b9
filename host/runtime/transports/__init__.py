"""Transports picked by URL or device path, one small module each.

* a device path (``/dev/ttyUSB0``, ``/dev/pts/7``) or any pyserial URL (``loop://``,
  ``socket://``, ``rfc2217://``) opens through pyserial (:mod:`.serial_port`);
* :mod:`.pty` makes a fresh virtual serial port for a firmware process;
* :mod:`.memory` joins host and an in-process firmware with no OS in between.
"""

from __future__ import annotations

from host.runtime.transports.base import Port
from host.runtime.transports.serial_port import SerialPort


def open_port(url: str, baudrate: int = 115200, timeout: float = 0.05) -> SerialPort:
    """Open a device path or pyserial URL as a port."""
    return SerialPort(url, baudrate, timeout)


__all__ = ["Port", "SerialPort", "open_port"]
