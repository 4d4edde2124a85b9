"""The one exception tree of the protocol package.

Every error the wire format can raise derives from :class:`ProtocolError`, so a caller
that only wants "was this valid?" catches one class.  Errors that the firmware answers
with a NACK carry the NACK code they map to.
"""

from __future__ import annotations


class ProtocolError(Exception):
    """Base of every error raised by :mod:`protocol`."""


class FrameError(ProtocolError):
    """A frame body could not be built or checked.

    ``cause`` names the decoder counter it belongs to: ``too_short``, ``too_long``,
    ``bad_cobs`` or ``bad_crc`` (empty for errors of building a frame).
    """

    def __init__(self, text: str, cause: str = "") -> None:
        super().__init__(text)
        self.cause = cause

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        # Pickled across processes (a sweep's workers): the default would drop ``cause``.
        return type(self), (str(self), self.cause)


class MessageError(ProtocolError):
    """A payload does not fit its message type.

    ``nack`` is the NACK code (see :class:`protocol.messages.NackCode`) the firmware
    answers with when it meets this error on the wire.
    """

    def __init__(self, text: str, nack: int) -> None:
        super().__init__(text)
        self.nack = nack

    def __reduce__(self) -> tuple[type, tuple[str, int]]:
        return type(self), (str(self), self.nack)


class ConfigImageError(ProtocolError):
    """A config image (or a config value) is invalid; ``nack`` as for MessageError."""

    def __init__(self, text: str, nack: int) -> None:
        super().__init__(text)
        self.nack = nack

    def __reduce__(self) -> tuple[type, tuple[str, int]]:
        return type(self), (str(self), self.nack)


class TargetExpressionError(ProtocolError):
    """A target expression does not parse; the text says where and what was expected."""
