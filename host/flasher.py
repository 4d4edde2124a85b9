"""Config upload as a bootloader does it: BEGIN, acknowledged chunks, COMMIT, HELLO.

The image goes into the firmware's inactive slot; COMMIT verifies and switches, the
firmware reboots and its HELLO carries the new ``config_crc``.  The active image is
then read back with CFG_READ and compared byte for byte.
"""

from __future__ import annotations

from collections.abc import Callable

from protocol import CfgBegin, CfgBytes, CfgCommit, CfgData, CfgRead, FirmwareConfig, Hello, crc32
from protocol.limits import MAX_CFG_CHUNK, MAX_CFG_READ

from .errors import LinkError
from .link import Link

Progress = Callable[[int, int], None]


def upload(link: Link, config: FirmwareConfig, chunk: int = MAX_CFG_CHUNK,
           progress: Progress | None = None) -> Hello:
    """Flash ``config``; return the HELLO of the reboot that activated it."""
    image = config.to_image()
    link.command(CfgBegin(len(image), crc32(image)))
    crc = config_crc(image)
    for offset in range(0, len(image), chunk):
        link.command(CfgData(offset, image[offset : offset + chunk]))
        if progress:
            progress(min(offset + chunk, len(image)), len(image))
    seen: list[Hello] = []
    listener = lambda m: seen.append(m) if isinstance(m, Hello) else None  # noqa: E731
    link.listeners.append(listener)
    try:
        link.command(CfgCommit())
        if not seen:
            hello = link.wait_for(lambda m: isinstance(m, Hello), link.reply_timeout * (link.retries + 1))
            if hello is not None:
                seen.append(hello)  # type: ignore[arg-type]
    finally:
        link.listeners.remove(listener)
    if not seen:
        raise LinkError("the firmware acknowledged the new config but sent no HELLO after rebooting")
    hello = seen[-1]
    if hello.config_crc != crc:
        raise LinkError(
            f"after the upload the firmware runs config CRC 0x{hello.config_crc:08X}, not 0x{crc:08X}"
        )
    if read_image(link, len(image)) != image:
        raise LinkError("the config read back from the firmware differs from the one uploaded")
    return hello


def config_crc(image: bytes) -> int:
    """The CRC-32 an image carries in its last four bytes: what HELLO reports as ``config_crc``."""
    return int.from_bytes(image[-4:], "little")


def read_image(link: Link, size: int) -> bytes:
    """The active config image, read back with CFG_READ."""
    out = bytearray()
    while len(out) < size:
        offset, length = len(out), min(MAX_CFG_READ, size - len(out))
        reply = link.request(
            CfgRead(offset, length),
            lambda m, o=offset: isinstance(m, CfgBytes) and m.offset == o,
            "CFG_BYTES",
        )
        assert isinstance(reply, CfgBytes)
        out += reply.data
    return bytes(out)
