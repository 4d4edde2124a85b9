"""Session logs: every frame in both directions, every event and the robot's path, as JSON Lines.

A command opens its log with :func:`open_session_log` (``--log FILE``, or a default
gzip-compressed file under ``./logs/``, or none with ``--no-log``), hands the link to
:meth:`SessionLog.attach` before the firmware's first frame, and closes it at the end,
which prints where the log went.  :mod:`host.logs.reader` reads a log back,
compressed (``.jsonl.gz``) or not.  The record schema and the reader are
documented in ``docs/logging.md``.
"""

from __future__ import annotations

import argparse
import atexit
import dataclasses
import datetime as dt
import gzip
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import IO, Any, TextIO

from protocol import (
    Drive,
    Event,
    EventKind,
    Frame,
    Hello,
    Home,
    KbTable,
    Message,
    Mode,
    MsgType,
    Nack,
    NackCode,
    Sign,
    catalogue,
    encode_frame,
    enum_name,
)
from protocol.words import format_word
from sim import Observation

from host.errors import LogError, UsageError
from host.logs.reader import LOG_FORMAT, LOG_VERSION, Record
from host.outputs import Out, OutputPath, check_output
from host.runtime.link import Link, LinkStats
from host.runtime.session import Session

#: A crash loses at most the records of this much wall time.
FLUSH_S = 1.0
DEFAULT_LOG_DIR = Path("logs")
#: A default run's 9 MB of JSON Lines take about 1 MB at this level, for 0.15 s of CPU
#: (level 1: 1.4 MB, 0.05 s; level 9 saves little more and costs twice the time).
GZIP_LEVEL = 6
#: A pose record every this many control ticks (and at every HOME and start).
POSE_EVERY = 5

Subscriber = Callable[[Record], None]

_TYPE_NAMES = {int(t): t.name for t in MsgType}
_EVENT_NAMES = {
    EventKind.EXAMPLE: "example",
    EventKind.DUPLICATE: "duplicate",
    EventKind.HYPOTHESIS: "hypothesis",
    EventKind.TABLE_FULL: "table_full",
    EventKind.MODE: "mode",
    EventKind.RETRACTED: "retracted",
    EventKind.REVISED: "revised",
}
_SIGNS: dict[int, str] = {Sign.POS: "+", Sign.NEG: "-"}


def type_name(code: int) -> str:
    """``SENSORS`` for 0x10; ``0x9F`` for a type the catalogue does not know."""
    return _TYPE_NAMES.get(code) or f"0x{code:02X}"


@dataclasses.dataclass(frozen=True)
class _Layout:
    """How one message class goes into JSON."""

    names: tuple[str, ...]
    has_bytes: bool  # a raw-bytes field, written as hex
    # For classes of ints and 4-int arrays only: a %-template of the fields' JSON, the
    # fast path of the per-tick frames (a third of the json module's time).
    template: str | None


def _layout(cls: type[Message]) -> _Layout:
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    parts: list[str] | None = []
    for f in fields:
        kind = str(f.type)
        if parts is not None and kind == "int":
            parts.append(f'"{f.name}":%d')
        elif parts is not None and kind == "tuple[int, int, int, int]":
            parts.append(f'"{f.name}":[%d,%d,%d,%d]')
        else:
            parts = None
    return _Layout(tuple(f.name for f in fields), any(str(f.type) == "bytes" for f in fields),
                   None if parts is None else "{" + ",".join(parts) + "}")


_LAYOUTS = {cls: _layout(cls) for cls in catalogue().values()}


def message_fields(msg: Message) -> dict[str, Any]:
    """The decoded fields of a message as JSON values (bytes as hex)."""
    layout = _LAYOUTS[type(msg)]
    fields = {name: getattr(msg, name) for name in layout.names}
    if layout.has_bytes:
        for name, value in fields.items():
            if isinstance(value, bytes):
                fields[name] = value.hex()
    return fields


def _flat_values(msg: Message, names: tuple[str, ...]) -> tuple[int, ...]:
    values: list[int] = []
    for name in names:
        v = getattr(msg, name)
        if type(v) is tuple:
            values.extend(v)
        else:
            values.append(v)
    return tuple(values)


def wire_size(frame: Frame) -> int:
    """Bytes the frame takes on the wire: COBS(body) and its 0x00."""
    body = len(frame.payload) + 4
    if body < 255:
        return body + 2  # COBS adds exactly one code byte to a body under 255 bytes
    return len(encode_frame(frame.type, frame.seq, frame.payload))


def default_log_path(command: str, directory: Path = DEFAULT_LOG_DIR, now: dt.datetime | None = None) -> Path:
    """``logs/djsm-<command>-<UTC timestamp>.jsonl.gz``, with ``-2``, ``-3``... if taken."""
    stamp = (now or dt.datetime.now(dt.UTC)).strftime("%Y%m%dT%H%M%SZ")
    path = directory / f"djsm-{command}-{stamp}.jsonl.gz"
    n = 2
    while path.exists():
        path = directory / f"djsm-{command}-{stamp}-{n}.jsonl.gz"
        n += 1
    return path


def _open_text(path: Path, mode: str) -> IO[str]:
    """``path`` opened to write text (``mode`` "w" or "x"), gzip-compressed when it ends in ``.gz``."""
    if path.suffix == ".gz":
        # Each flush of the writer is a zlib sync flush: what was flushed can be read
        # back even if the process dies before the gzip trailer is written.
        return gzip.open(path, mode + "t", encoding="utf-8", compresslevel=GZIP_LEVEL)
    return open(path, mode, encoding="utf-8", buffering=1 << 16)


class JsonlWriter:
    """Writes one JSON object a line; flushes when :data:`FLUSH_S` of wall time has passed
    since the last flush (checked at each write), at close, and at interpreter exit.

    No background thread: during a session records come at least every reply timeout
    (a tick, a retry, a telemetry frame), so the check at each write is enough.

    With ``hold`` the file is not created until :meth:`open`: lines are kept in memory
    until then, and :meth:`discard` drops them, so a session that never reached its
    robot leaves no file behind (and an existing file of that name as it was).
    """

    def __init__(self, path: Path, hold: bool = False, unique: bool = False) -> None:
        self.path = path
        #: Never open over an existing file: take the next free name (``-2``, ``-3``, ...).
        self.unique = unique
        self._fh: IO[str] | None = None
        self._held: list[str] | None = [] if hold else None
        self._encode = json.JSONEncoder(separators=(",", ":"), check_circular=False).encode
        self._last_flush = time.perf_counter()
        if not hold:
            self.open()

    @property
    def holding(self) -> bool:
        """True while the lines are kept in memory, the file not yet created."""
        return self._held is not None

    def open(self) -> None:
        """Create the file (and missing folders) and write the lines held so far."""
        if self._fh is not None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = _open_new(self) if self.unique else _open_text(self.path, "w")
        except OSError as exc:
            raise LogError(f"cannot write the log {self.path}: {exc.strerror or exc}") from exc
        # Only now: a log that could not be created is still held, and so discarded.
        held, self._held = self._held or [], None
        for line in held:
            self._fh.write(line + "\n")
        atexit.register(self.close)

    def discard(self) -> None:
        """Forget the lines held: the file is never created."""
        self._held = None

    def write(self, record: Record, now: float) -> bool:
        """Append one record; True when this write flushed the file."""
        return self.write_line(self._encode(record), now)

    def write_line(self, line: str, now: float) -> bool:
        """Append one record already encoded as a line of JSON (without its newline)."""
        fh = self._fh
        if fh is None:
            if self._held is None:
                raise LogError(f"the log {self.path} is already closed")
            self._held.append(line)
            return False
        fh.write(line + "\n")
        if now - self._last_flush >= FLUSH_S:
            fh.flush()
            self._last_flush = now
            return True
        return False

    def close(self) -> None:
        if self._held is not None:
            self.open()  # a held log whose session ended normally is written whole
        if self._fh is not None:
            self._fh.close()
            self._fh = None
            atexit.unregister(self.close)


class _NoFile(JsonlWriter):
    """The writer of a session logged to no file (``--no-log``): its records still go to
    the subscribers (the dashboard is driven by them), nowhere else."""

    def __init__(self) -> None:
        super().__init__(Path(), hold=True)

    def open(self) -> None:
        pass

    def write_line(self, line: str, now: float) -> bool:
        return False

    def close(self) -> None:
        pass


def _open_new(writer: JsonlWriter) -> IO[str]:
    """Create ``writer.path``, or the first free ``NAME-n.SUFFIXES`` beside it.

    Held logs choose their default name long before they create the file, so two
    sessions started in the same second are told apart here, atomically."""
    base = writer.path
    stem, dot, suffixes = base.name.partition(".")
    n = 1
    while True:
        try:
            return _open_text(writer.path, "x")
        except FileExistsError:
            n += 1
            writer.path = base.with_name(f"{stem}-{n}{dot}{suffixes}")


class SessionLog:
    """The log of one session: frames from the link's taps, events, poses from ``on_tick``.

    Subscribers (:meth:`subscribe`) see every record as it is written; the live
    dashboard is one.  With ``hold`` the file is created when a link is attached (or
    at a normal close); a session that ends in an error before that writes no file.
    With ``path`` None there is no file at all, only the subscribers.
    """

    def __init__(self, path: str | Path | None, command: str, argv: list[str] | None = None,
                 mcap_path: str | Path | None = None, pose_every: int = POSE_EVERY,
                 announce: TextIO | None = None, hold: bool = False, unique: bool = False) -> None:
        self.command = command
        self.mcap_path = Path(mcap_path) if mcap_path else None
        self.pose_every = max(1, pose_every)
        self.announce = announce
        self.subscribers: list[Subscriber] = []
        self.links: list[Link] = []  # the training robot's, then one per evaluation start
        self._robot = 0  # whose frames the last frame record was
        self._writer = _NoFile() if path is None else JsonlWriter(Path(path), hold, unique)
        self._t0 = time.perf_counter()
        self._config_crc: int | None = None
        self._phase = ""
        self._start = -1
        self._last_robot_ms = -1
        self._ticks_since_pose = 0
        self._pose_next = True
        self._homes = 0
        self._pairs = 0
        self._closed = False
        header = {
            "rec": "header",
            "t": 0.0,
            "format": LOG_FORMAT,
            "version": LOG_VERSION,
            "command": command,
            "started_utc": dt.datetime.now(dt.UTC).isoformat(timespec="milliseconds"),
            "argv": list(sys.argv[1:] if argv is None else argv),
        }
        self._preamble: list[Record] = [header]
        self._emit(header, self._t0)

    @property
    def path(self) -> Path | None:
        """The log file (a held log with a default name may still move to ``-2``...);
        None for a session logged to no file."""
        return None if isinstance(self._writer, _NoFile) else self._writer.path

    @property
    def watching(self) -> bool:
        """Whether anything takes this log's records: a file, or a subscriber (a dashboard).

        A run with nothing watching can skip the log's tick and taps altogether, and so
        run its evaluation starts side by side (``host.lab.starts``).  An MCAP export
        does not count of its own: it is made from the file, so without one there is none."""
        return not isinstance(self._writer, _NoFile) or bool(self.subscribers)

    # --- writing ------------------------------------------------------------------------

    def _emit(self, record: Record, now: float) -> None:
        self._written(record, self._writer.write(record, now), now)

    def _written(self, record: Record | None, flushed: bool, now: float) -> None:
        """Show a written record to the subscribers (``None`` when there are none)."""
        for subscriber in self.subscribers:
            subscriber(record)  # type: ignore[arg-type]
        if flushed and self.links:
            # Link counters ride along with each flush: at most a second apart.
            link = self._link_record(now)
            self._writer.write(link, now)
            for subscriber in self.subscribers:
                subscriber(link)

    def _link_record(self, now: float) -> Record:
        # A run whose evaluation starts had robots of their own used several links: the
        # counters are of all of them, as the run's JSON has them.
        stats = LinkStats.total(link.stats for link in self.links)
        return {"rec": "event", "t": round(now - self._t0, 6), "event": "link", **stats.as_json()}

    def event(self, kind: str, **fields: Any) -> None:
        """One event record: ``{"rec": "event", "event": kind, ...fields}``."""
        now = time.perf_counter()
        self._emit({"rec": "event", "t": round(now - self._t0, 6), "event": kind, **fields}, now)

    def meta(self, **fields: Any) -> None:
        """What the session is about (spec, track, config), once it is known."""
        now = time.perf_counter()
        record = {"rec": "meta", "t": round(now - self._t0, 6), **fields}
        # Words print with the variant's memory pairs (SSSSSSSS MM CCCC) once they are known.
        self._pairs = len(fields.get("memory", ())) if "memory" in fields else self._pairs
        self._preamble.append(record)
        self._emit(record, now)

    def subscribe(self, subscriber: Subscriber) -> None:
        """Have ``subscriber`` see every record from now on, after the header and meta
        records written so far (what a dashboard needs to start from)."""
        for record in self._preamble:
            subscriber(record)
        self.subscribers.append(subscriber)

    # --- the link -------------------------------------------------------------------------

    def attach(self, link: Link) -> None:
        """Record every frame of ``link`` from now on (call before its first frame); a run
        attaches each robot it uses, one for training and one per evaluation start."""
        self._writer.open()  # the robot is reached: from here on the session is worth a file
        robot = len(self.links)
        self.links.append(link)
        link.taps.append(lambda direction, frame, msg: self._tap(direction, frame, msg, robot))

    def _tap(self, direction: str, frame: Frame, msg: Message | None, robot: int = 0) -> None:
        if not self.watching:
            return  # --no-log and no dashboard: nobody would see the record
        if robot != self._robot:
            # Another robot's frames follow (an evaluation start's, or the training's
            # again), each robot numbering its own.
            self._robot = robot
            self.event("robot", robot=robot)
        now = time.perf_counter()
        t = round(now - self._t0, 6)
        if msg is None:
            # Checked its CRC but did not decode as its type: the link counts it in
            # bad_messages, not frames_rx.
            self._emit({"rec": "frame", "t": t, "dir": direction, "type": type_name(frame.type), "seq": frame.seq,
                        "n": wire_size(frame), "bad": True, "code": frame.type, "payload": frame.payload.hex()}, now)
            self._emit({"rec": "event", "t": t, "event": "bad_frame", "dir": direction,
                        "type": type_name(frame.type), "seq": frame.seq}, now)
            return
        name, n, layout = _TYPE_NAMES[frame.type], wire_size(frame), _LAYOUTS[type(msg)]
        if layout.template is None:
            self._emit({"rec": "frame", "t": t, "dir": direction, "type": name, "seq": frame.seq, "n": n,
                        "fields": message_fields(msg)}, now)
        else:
            # The same line json would write for the record below, written directly.
            fields = layout.template % _flat_values(msg, layout.names)
            flushed = self._writer.write_line(
                f'{{"rec":"frame","t":{t},"dir":"{direction}","type":"{name}","seq":{frame.seq},"n":{n},'
                f'"fields":{fields}}}', now)
            if self.subscribers or flushed:
                record = {"rec": "frame", "t": t, "dir": direction, "type": name, "seq": frame.seq, "n": n,
                          "fields": message_fields(msg)} if self.subscribers else None
                self._written(record, flushed, now)
        if direction == "rx" and not isinstance(msg, Drive):
            derived = self._derived_event(msg)
            if derived is not None:
                self._emit({"rec": "event", "t": t, **derived}, now)

    def _derived_event(self, msg: Message) -> Record | None:
        """The event a received message stands for, if any."""
        if isinstance(msg, Event):
            try:
                kind = EventKind(msg.kind)
            except ValueError:
                return {"event": f"event_{msg.kind}", "robot_ms": msg.t_ms, "sign": msg.sign, "rule": msg.rule,
                        "word": msg.word}
            rec: Record = {"event": _EVENT_NAMES[kind], "robot_ms": msg.t_ms}
            if kind == EventKind.MODE:
                rec["mode"] = enum_name(Mode, msg.rule)
            elif kind == EventKind.TABLE_FULL:
                rec["table"] = enum_name(KbTable, msg.rule)
                rec["word"] = format_word(msg.word, self._pairs)
            else:
                rec["sign"] = _SIGNS.get(msg.sign, str(msg.sign))
                if kind in (EventKind.EXAMPLE, EventKind.DUPLICATE):
                    rec["rule"] = msg.rule
                rec["word"] = format_word(msg.word, self._pairs)
            return rec
        if isinstance(msg, Home):
            return {"event": "home", "robot_ms": msg.t_ms, "reason": msg.reason, "rule": 5}
        if isinstance(msg, Hello):
            previous, self._config_crc = self._config_crc, msg.config_crc
            if previous is not None and previous != msg.config_crc:
                return {"event": "config", "config_crc": f"0x{msg.config_crc:08X}",
                        "previous_crc": f"0x{previous:08X}"}
            return {"event": "hello", "config_crc": f"0x{msg.config_crc:08X}", "mode": enum_name(Mode, msg.mode)}
        if isinstance(msg, Nack):
            return {"event": "nack", "type": type_name(msg.acked_type), "seq": msg.acked_seq,
                    "code": enum_name(NackCode, msg.code)}
        return None

    # --- the world ------------------------------------------------------------------------

    def on_tick(self, phase: str, session: Session, obs: Observation, drive: Drive) -> None:
        """``run_experiment``'s ``on_tick``: phase changes and the robot's pose."""
        if not self.watching:
            return
        robot_ms = obs.t_ms
        if phase != self._phase or robot_ms < self._last_robot_ms:
            # A new phase, or a new evaluation start (the world's clock was reset).
            self._start = 0 if phase != self._phase else self._start + 1
            self._phase = phase
            self._homes = session.counters.homes  # a start may have a session of its own
            self.event("phase", phase=phase, start=self._start)
            self._pose_next = True
        self._last_robot_ms = robot_ms
        self._ticks_since_pose += 1
        # run_experiment calls back after the tick, once a HOME has been answered: the
        # count says whether this tick ended in one (obs is still where it happened).
        homes = session.counters.homes
        home = homes != self._homes
        self._homes = homes
        if home or self._pose_next or self._ticks_since_pose >= self.pose_every:
            self._ticks_since_pose = 0
            # The tick after a HOME shows the robot at the home pose: log it too.
            self._pose_next = home
            x, y, theta = obs.pose
            now = time.perf_counter()
            self._emit({
                "rec": "pose", "t": round(now - self._t0, 6), "phase": phase, "start": self._start,
                "robot_ms": robot_ms, "x": round(x, 4), "y": round(y, 4), "theta": round(theta, 4),
                "laps": round(obs.progress_m / session.track.length, 4), "cross_m": round(obs.cross_track_m, 4),
                "home": home,
            }, now)

    # --- the end --------------------------------------------------------------------------

    def close(self, error: BaseException | None = None) -> None:
        """Write the final link counters (and the error that ended the session), flush,
        export MCAP if asked, and say where the log is."""
        if self._closed:
            return
        self._closed = True
        if error is not None and not self.links and self._writer.holding:
            # It ended before reaching a robot (a port that would not open): nothing of a
            # session to keep, and the error is the command's to print.
            self._writer.discard()
            return
        now = time.perf_counter()
        if error is not None:
            self._emit({"rec": "event", "t": round(now - self._t0, 6), "event": "error",
                        "error": type(error).__name__, "message": str(error)}, now)
        if self.links:
            self._emit(self._link_record(now), now)
        self._writer.close()
        if self.path is None:
            return
        if self.mcap_path is not None:
            from host.logs.mcap import export_mcap  # only sessions that ask for MCAP load it

            export_mcap(self.path, self.mcap_path)
        if self.announce is not None:
            print(f"log: {self.path}" + (f", MCAP: {self.mcap_path}" if self.mcap_path else ""),
                  file=self.announce, flush=True)

    def __enter__(self) -> SessionLog:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close(e)



# --- what commands call ----------------------------------------------------------------------


def add_log_options(parser: argparse.ArgumentParser, by_default: bool = True) -> None:
    """``--log FILE``, ``--no-log`` and ``--mcap FILE`` on a command that runs a session.

    A command that only reads (``kb show``, ``config show``, ``kb dump``) passes
    ``by_default=False``: it writes a log only when ``--log`` or ``--mcap`` asks for one."""
    where = f"{DEFAULT_LOG_DIR}/djsm-<command>-<UTC time>.jsonl.gz"
    parser.add_argument("--log", metavar="FILE", action=OutputPath, kind=Out.FILE_IN_NEW_DIRS,
                        help="write the session log (JSON Lines; gzip-compressed when FILE ends in .gz) to FILE "
                             + (f"(default {where})" if by_default else
                                f"(default: none, this command only reads; with --mcap alone, {where})"))
    parser.add_argument("--no-log", action="store_true",
                        help="write no session log" + ("" if by_default else " (the default here)"))
    parser.add_argument("--mcap", metavar="FILE", action=OutputPath, help="also export the log as MCAP to FILE")
    parser.set_defaults(log_by_default=by_default)


def open_session_log(args: argparse.Namespace, command: str) -> SessionLog:
    """The session log a command's ``--log``/``--no-log``/``--mcap`` ask for; its path is
    printed on stderr at close."""
    given = getattr(args, "log", None)
    if getattr(args, "no_log", False):
        if given or getattr(args, "mcap", None):
            raise UsageError(f"--no-log cannot go with {'--log' if given else '--mcap'}: the MCAP export is made "
                             "from the log; give one or the other")
        return SessionLog(None, command)
    if not given and not getattr(args, "mcap", None) and not getattr(args, "log_by_default", True):
        return SessionLog(None, command)  # a command that only reads writes nothing unasked
    path = Path(given) if given else default_log_path(command)
    check_output(path, "--log" if given else "the log", Out.FILE_IN_NEW_DIRS)
    # Held until the robot is reached: a port that does not open leaves no log file.
    return SessionLog(path, command, mcap_path=getattr(args, "mcap", None), announce=sys.stderr, hold=True,
                      unique=not given)
