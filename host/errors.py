"""The one exception tree of the host package."""

from __future__ import annotations


class HostError(Exception):
    """Base of every error raised by :mod:`host`; its text is one sentence for the user."""


class LinkError(HostError):
    """The serial link failed: no reply within the retries, port gone, bad answer."""


class NackError(LinkError):
    """The firmware refused a command; ``code`` is the NACK code."""

    def __init__(self, text: str, code: int) -> None:
        super().__init__(text)
        self.code = code

    def __reduce__(self) -> tuple[type, tuple[str, int]]:
        # A sweep's worker process sends its error back pickled; the default rebuilds
        # from args alone and would lose (and so fail on) the code.
        return type(self), (str(self), self.code)


class FirmwareProcessError(HostError):
    """The firmware process did not start, did not say HELLO, or died."""


class UsageError(HostError):
    """Bad input from the user (a track, a target, an option); nothing was sent."""


class LogError(HostError):
    """A session log cannot be written, or a file read as one is not a djsm log."""


class FlashProblemError(HostError):
    """``--strict``: the robot's flash had a damaged region, or it holds no knowledge base."""
