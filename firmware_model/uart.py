"""The UART driver: fixed receive and transmit rings over a pyserial-like port.

``service_rx`` plays the receive interrupt: it moves what the port has into the RX
ring, as much as the ring has room for; the rest waits on the line.  The superloop
drains the ring between two calls, which is the model of a main loop that keeps up
with the line rate, so ``rx_overflow`` (a real UART's overrun) stays 0 in the model.
Frames to send go whole into the TX ring; when it has no room the driver first waits
for the ring to drain (as firmware blocks on a busy UART), so a frame is lost only
if it is larger than the ring.  ``flush_tx`` hands the ring to the port at the end
of each superloop pass.
"""

from __future__ import annotations

from typing import Protocol

from . import memory_map as mm


class Port(Protocol):
    """What the UART driver needs of the line (see :mod:`firmware_model.serial_line`)."""

    def read_some(self, max_bytes: int) -> bytes: ...

    def wait(self, timeout: float) -> bool: ...

    def write(self, data: bytes) -> int | None: ...


class Uart:
    def __init__(self, port: Port) -> None:
        self.port = port
        self._rx = bytearray(mm.UART_RX_RING)
        self._rx_len = 0
        self._tx = bytearray(mm.UART_TX_RING)
        self._tx_len = 0
        self.rx_overflow = 0  # bytes lost because the RX ring was full
        self.tx_overflow = 0  # frames dropped because they exceed the TX ring
        self.bytes_rx = 0
        self.bytes_tx = 0

    @property
    def rx_room(self) -> int:
        """Bytes the RX ring can take now."""
        return mm.UART_RX_RING - self._rx_len

    def service_rx(self) -> int:
        """Pull pending bytes into the ring, as many as it has room for; return the count."""
        data = self.port.read_some(mm.UART_RX_RING - self._rx_len)
        if not data:
            return 0
        self.bytes_rx += len(data)
        self._rx[self._rx_len : self._rx_len + len(data)] = data
        self._rx_len += len(data)
        return len(data)

    def take_rx(self) -> bytes:
        """Everything in the RX ring, which is then empty."""
        data = bytes(self._rx[: self._rx_len])
        self._rx_len = 0
        return data

    def queue(self, wire: bytes) -> bool:
        """Put one encoded frame into the TX ring; False (counted) when it cannot fit."""
        n = len(wire)
        if n > mm.UART_TX_RING - self._tx_len:
            self.flush_tx()
            if n > mm.UART_TX_RING:
                self.tx_overflow += 1
                return False
        self._tx[self._tx_len : self._tx_len + n] = wire
        self._tx_len += n
        return True

    def flush_tx(self) -> None:
        if self._tx_len:
            data = bytes(self._tx[: self._tx_len])
            self._tx_len = 0
            self.port.write(data)
            self.bytes_tx += len(data)
