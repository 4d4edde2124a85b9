"""Config upload as a bootloader does it: BEGIN, acknowledged chunks, COMMIT, HELLO.

The image goes into the firmware's inactive slot; COMMIT verifies and switches, the
firmware reboots and its HELLO carries the new ``config_crc``.  The active image is
then read back with CFG_READ and compared byte for byte.

Faults on the way:

* a frame that gets no answer is sent again by :meth:`Link.command` (bounded);
* a NACKed chunk is sent again up to ``chunk_retries`` times;
* when that does not help, or the firmware has lost the upload (NACK 3), or COMMIT
  finds the bytes damaged (NACK 5), the whole upload starts again from CFG_BEGIN,
  once; after that the upload gives up with a LinkError that says why;
* a COMMIT whose ACK was lost is recognised by the HELLO with the new CRC that follows
  it (the resent COMMIT finds no upload open and is NACKed 3);
* a config the firmware refuses (NACK 6 bad image, 7 memory full, 8 busy) is not
  retried: NackError, and the previous config stays active.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from protocol import (
    CfgBegin,
    CfgBytes,
    CfgCommit,
    CfgData,
    CfgRead,
    FirmwareConfig,
    Hello,
    HelloReq,
    Message,
    NackCode,
    crc32,
)
from protocol.limits import MAX_CFG_CHUNK, MAX_CFG_READ

from host.errors import LinkError, NackError, UsageError
from host.runtime.link import Link

#: (bytes sent, image size) after each acknowledged chunk.
Progress = Callable[[int, int], None]

#: Bytes per CFG_DATA.  An ATmega328P-class part writes EEPROM at about 3.3 ms a byte,
#: so a 32-byte chunk is acknowledged within ~110 ms, well inside the host's 0.5 s
#: reply timeout (a 200-byte chunk would not be), and a lost chunk costs little.
DEFAULT_CHUNK = 32
#: Times a NACKed chunk is sent again before the upload starts over.
CHUNK_RETRIES = 3
#: Times the whole upload starts over from CFG_BEGIN before giving up.
RESTARTS = 1

_WHY = {
    NackCode.BAD_LENGTH: "a frame of the wrong size",
    NackCode.BAD_STATE: "no upload open",
    NackCode.OUT_OF_RANGE: "offset or size out of range",
    NackCode.BAD_CRC: "the bytes received do not match the image's CRC-32",
    NackCode.BAD_IMAGE: "the image's magic, version or a field is not valid for this firmware",
    NackCode.MEMORY_FULL: "its table capacities do not fit the part's RAM or EEPROM",
    NackCode.BUSY: "the robot is learning; put it in idle or work mode first",
}


@dataclasses.dataclass
class UploadStats:
    """What an upload met on the way."""

    chunks: int = 0  # CFG_DATA frames acknowledged
    resends: int = 0  # chunks sent again after a NACK
    restarts: int = 0  # uploads begun again from CFG_BEGIN
    nacks: list[int] = dataclasses.field(default_factory=list)  # every NACK code met


class _StartOver(Exception):
    """Internal: this attempt cannot finish, the upload should begin again."""


def nack_text(code: int) -> str:
    try:
        name = NackCode(code).name.lower().replace("_", " ")
    except ValueError:
        return f"NACK {code}"
    return f"NACK {code} ({name}: {_WHY[NackCode(code)]})"


def config_crc(image: bytes) -> int:
    """The CRC-32 an image carries in its last four bytes: what HELLO reports as ``config_crc``."""
    return int.from_bytes(image[-4:], "little")


def upload(link: Link, config: FirmwareConfig, chunk: int = DEFAULT_CHUNK, progress: Progress | None = None,
           chunk_retries: int = CHUNK_RETRIES, stats: UploadStats | None = None) -> Hello:
    """Flash ``config``; return the HELLO of the reboot that activated it."""
    if not 1 <= chunk <= MAX_CFG_CHUNK:
        raise UsageError(f"chunk size {chunk}: allowed 1..{MAX_CFG_CHUNK} bytes")
    image = config.to_image()
    new_crc = config_crc(image)
    stats = stats if stats is not None else UploadStats()
    hellos: list[Hello] = []

    def listener(m: Message) -> None:
        if isinstance(m, Hello):
            hellos.append(m)

    link.listeners.append(listener)
    try:
        mark = 0
        for attempt in range(RESTARTS + 1):
            try:
                _send_image(link, image, chunk, progress, chunk_retries, stats)
                mark = len(hellos)  # only a HELLO after COMMIT was sent speaks for it
                _commit(link, stats, lambda: any(h.config_crc == new_crc for h in hellos[mark:]))
                break
            except _StartOver as exc:
                if attempt == RESTARTS:
                    raise LinkError(
                        f"config upload failed: {exc}, also after starting over from CFG_BEGIN; "
                        "the previous config stays active"
                    ) from None
                stats.restarts += 1
                if progress:
                    progress(0, len(image))
        hello = _new_hello(link, hellos[mark:], new_crc)
    finally:
        link.listeners.remove(listener)
    if read_image(link, len(image)) != image:
        raise LinkError("the config read back from the firmware differs from the one uploaded")
    return hello


def _send_image(link: Link, image: bytes, chunk: int, progress: Progress | None, chunk_retries: int,
                stats: UploadStats) -> None:
    try:
        link.command(CfgBegin(len(image), crc32(image)))
    except NackError as exc:
        stats.nacks.append(exc.code)
        raise NackError(f"the firmware refused CFG_BEGIN: {nack_text(exc.code)}", exc.code) from exc
    for offset in range(0, len(image), chunk):
        data = image[offset : offset + chunk]
        for attempt in range(chunk_retries + 1):
            try:
                link.command(CfgData(offset, data))
            except NackError as exc:
                stats.nacks.append(exc.code)
                if exc.code == NackCode.BAD_STATE:
                    # The firmware has no upload open (it rebooted): resending cannot help.
                    raise _StartOver(f"the firmware lost the upload at byte {offset} ({nack_text(exc.code)})") from exc
                if attempt == chunk_retries:
                    raise _StartOver(
                        f"the chunk at byte {offset} was refused {chunk_retries + 1} times ({nack_text(exc.code)})"
                    ) from exc
                stats.resends += 1
                continue
            stats.chunks += 1
            break
        if progress:
            progress(min(offset + chunk, len(image)), len(image))


def _commit(link: Link, stats: UploadStats, switched: Callable[[], bool]) -> None:
    try:
        link.command(CfgCommit())
    except NackError as exc:
        stats.nacks.append(exc.code)
        if exc.code == NackCode.BAD_STATE and switched():
            return  # the ACK was lost; the resent COMMIT met the rebooted firmware
        if exc.code in (NackCode.BAD_STATE, NackCode.BAD_CRC):
            raise _StartOver(f"CFG_COMMIT was refused ({nack_text(exc.code)})") from exc
        raise NackError(
            f"the firmware refused the config at CFG_COMMIT: {nack_text(exc.code)}; the previous config stays active",
            exc.code,
        ) from exc


def _new_hello(link: Link, seen: list[Hello], new_crc: int) -> Hello:
    """The HELLO of the reboot into the new config; asked for if it was lost."""
    for hello in seen:
        if hello.config_crc == new_crc:
            return hello
    msg = link.wait_for(lambda m: isinstance(m, Hello) and m.config_crc == new_crc, link.reply_timeout)
    if msg is None:
        msg = link.ask(HelloReq(), Hello)
    assert isinstance(msg, Hello)
    if msg.config_crc != new_crc:
        raise LinkError(
            f"after the upload the firmware runs config CRC 0x{msg.config_crc:08X}, not 0x{new_crc:08X}"
        )
    return msg


def read_image(link: Link, size: int) -> bytes:
    """The active config image, read back with CFG_READ."""
    out = bytearray()
    while len(out) < size:
        offset, length = len(out), min(MAX_CFG_READ, size - len(out))
        reply = link.ask(CfgRead(offset, length), CfgBytes, lambda m, o=offset: m.offset == o)
        out += reply.data
    return bytes(out)
