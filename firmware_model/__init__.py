"""A model of the robot's microcontroller running DJSM, as if flashed onto a board.

Fixed memory like a real MCU (see the memory map), a UART with fixed rings, a
superloop that dispatches framed messages, flash kept in a real file.  It imports
:mod:`protocol` only.

The public entry point is :func:`boot` (a board on an open port, for a host that
runs the firmware in its own process) and :func:`main` (the command line of
``python -m firmware_model``); nothing else of this package is for outside use.
"""

from __future__ import annotations

from .board import FW_VERSION, Board
from .cli import main
from .native import NativeBoard, NativeBuildError, available as native_available


def boot(port: object, flash_path: str, native: bool = False) -> Board | NativeBoard:
    """Power on a board on ``port`` (pyserial-like) with its EEPROM in ``flash_path``.

    HELLO is sent at once.  Call ``poll()`` to run one superloop pass, or ``run()``
    to serve the port until told to stop.  With ``native`` the board is the C firmware
    compiled for this machine (:mod:`firmware_model.native`, built on first use; it
    raises :class:`NativeBuildError` where it cannot be): the same frames, and only
    ``poll()`` and ``flash.close()``.
    """
    if native:
        return NativeBoard(port, flash_path)  # type: ignore[arg-type]
    return Board(port, flash_path)  # type: ignore[arg-type]


__all__ = ["FW_VERSION", "Board", "NativeBoard", "NativeBuildError", "boot", "main", "native_available"]
