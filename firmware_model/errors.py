"""The one exception tree of the firmware model.

Nothing from the wire raises out of the superloop: wire errors become NACKs.  These
exceptions are for the firmware's own environment (a flash file it cannot use, a
config whose tables do not fit the part).
"""

from __future__ import annotations


class FirmwareError(Exception):
    """Base of every error raised by :mod:`firmware_model`."""


class FlashError(FirmwareError):
    """The flash file cannot be opened, read or written."""


class MemoryBudgetError(FirmwareError):
    """A config asks for more RAM or EEPROM than the part has."""
