"""Reading session logs back: records in order, the header checked, the whole log in memory.

The writer is :mod:`host.logs.writer`; the record schema is documented in
``docs/logging.md``.  A log reads the same whether it is gzip-compressed or not: the
reader goes by the file's first bytes, not by its name.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from host.errors import LogError

LOG_FORMAT = "djsm-log"
LOG_VERSION = 1
#: The first two bytes of every gzip file.
GZIP_MAGIC = b"\x1f\x8b"

Record = dict[str, Any]


def iter_records(path: str | Path) -> Iterator[Record]:
    """Every record of a log in order, header first; gzip-compressed or plain text.

    A last line cut short (the process died mid-write) is skipped; a broken line
    anywhere else is a LogError, and so is a file that does not start with a header
    (an empty file, text that is not JSON, bytes that are not text).
    """
    path = Path(path)
    not_a_log = f"{path} is not a djsm session log (it does not start with a {LOG_FORMAT} header)"
    try:
        with open(path, "rb") as probe:
            compressed = probe.read(2) == GZIP_MAGIC
        # By content, not by name: a log renamed either way still reads.
        fh: IO[str] = gzip.open(path, "rt", encoding="utf-8") if compressed else open(path, encoding="utf-8")
    except OSError as exc:
        raise LogError(f"cannot read the log {path}: {exc.strerror or exc}") from exc
    with fh:
        pending: tuple[int, str] | None = None
        number = 0
        try:
            for number, line in enumerate(fh, start=1):
                if pending is not None:
                    raise LogError(f"{path} line {pending[0]} is not a JSON record: {pending[1][:60]!r}")
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    if number == 1:
                        raise LogError(not_a_log) from None
                    if not line.endswith("\n"):
                        return  # the cut-short tail of a crashed session
                    pending = (number, line)
                    continue
                if number == 1:
                    _check_header(record, path, not_a_log)
                yield record
        except UnicodeDecodeError as exc:
            raise LogError(f"{path} is not a djsm session log (not UTF-8 text)") from exc
        except EOFError:
            # A compressed log without its trailer: the session died; what was flushed is read.
            if number == 0:
                raise LogError(f"{path} is empty: not a djsm session log") from None
            return
        except (gzip.BadGzipFile, zlib.error) as exc:
            raise LogError(f"{path} is a damaged gzip file after line {number}: {exc}") from exc
        if number == 0:
            raise LogError(f"{path} is empty: not a djsm session log")


def _check_header(record: Any, path: Path, not_a_log: str) -> None:
    if not (isinstance(record, dict) and record.get("rec") == "header" and record.get("format") == LOG_FORMAT):
        raise LogError(not_a_log)
    if record.get("version", 0) > LOG_VERSION:
        raise LogError(f"{path} is log version {record.get('version')}; this djsm reads up to {LOG_VERSION}")


def check_log(path: str | Path) -> None:
    """LogError unless ``path`` starts as a djsm session log (reads its first record only)."""
    records = iter_records(path)
    try:
        next(records, None)  # a file without records raises in the reader
    finally:
        records.close()


@dataclasses.dataclass
class LogData:
    """A whole log in memory, with the queries the replay, report and export need."""

    path: Path
    header: Record
    records: list[Record]

    @property
    def meta(self) -> Record:
        """Every meta record merged, later keys winning."""
        merged: Record = {}
        for r in self.records:
            if r["rec"] == "meta":
                merged.update({k: v for k, v in r.items() if k not in ("rec", "t")})
        return merged

    def frames(self, direction: str | None = None, type: str | None = None,
               robot: int | None = None) -> list[Record]:
        """The frame records, of one direction, message type and robot if given (a frame
        is the robot's of the last ``robot`` event before it; 0 before any)."""
        out, now = [], 0
        for r in self.records:
            if r["rec"] == "event" and r["event"] == "robot":
                now = r["robot"]
            elif (r["rec"] == "frame" and (direction is None or r["dir"] == direction)
                  and (type is None or r["type"] == type) and (robot is None or robot == now)):
                out.append(r)
        return out

    @property
    def robots(self) -> int:
        """How many robots (links) the session used: the training's, then one per start."""
        return 1 + max((r["robot"] for r in self.events("robot")), default=0)

    def events(self, name: str | None = None) -> list[Record]:
        return [r for r in self.records if r["rec"] == "event" and (name is None or r["event"] == name)]

    def poses(self) -> list[Record]:
        return [r for r in self.records if r["rec"] == "pose"]

    @property
    def result(self) -> Record | None:
        """The run's result (the JSON of ``djsm run --json``), if the session logged one."""
        found = self.events("result")
        return found[-1]["result"] if found else None

    @property
    def last_link(self) -> Record | None:
        """The last link counters logged (at close, for a session that ended normally)."""
        found = self.events("link")
        return found[-1] if found else None


def read_log(path: str | Path) -> LogData:
    """Read a whole log (LogError if it is not one)."""
    records = list(iter_records(path))
    if not records:
        raise LogError(f"{path} is empty: not a djsm session log")
    return LogData(Path(path), records[0], records)
