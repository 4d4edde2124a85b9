"""Errors that carry a code survive a trip between processes (a sweep's workers pickle them)."""

from __future__ import annotations

import pickle

import pytest

from host.errors import NackError
from protocol import NackCode
from protocol.errors import ConfigImageError, FrameError, MessageError


@pytest.mark.parametrize("error, field", [
    (NackError("the firmware refused CFG_COMMIT: BAD_CRC", NackCode.BAD_CRC), "code"),
    (FrameError("frame of 300 bytes is too long", "too_long"), "cause"),
    (MessageError("DRIVE payload is 3 bytes, not 7", NackCode.BAD_LENGTH), "nack"),
    (ConfigImageError("timeout_ms=0 is out of range", NackCode.BAD_IMAGE), "nack"),
])
def test_an_error_with_a_code_pickles_with_its_text_and_code(error: Exception, field: str) -> None:
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error)
    assert getattr(back, field) == getattr(error, field)
