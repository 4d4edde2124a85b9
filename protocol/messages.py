"""The message catalogue: one declarative payload format per message type.

Each message is a frozen dataclass whose ``STRUCT`` (construct) documents its payload
bytes; ``encode_payload`` / ``decode_payload`` convert between the two and raise
:class:`~protocol.errors.MessageError` carrying the NACK code of DESIGN section 3:
a payload of the wrong size is BAD_LENGTH, a field beyond its range OUT_OF_RANGE,
an unknown type UNKNOWN_TYPE.  All integers are little-endian.
"""

from __future__ import annotations

import dataclasses
import functools
import operator
import struct
from collections.abc import Callable
from typing import Any, ClassVar, TypeVar

import construct as cs

from .enums import Action, HomeReason, KbTable, Mode, MsgType, NackCode, Source
from .errors import MessageError
from .limits import ADC_MAX, MAX_CFG_CHUNK, MAX_CFG_READ, MAX_KB_ITEMS, PWM_MAX
from .records import quick_init

M = TypeVar("M", bound="Message")

_ADC = cs.Array(4, cs.Int16ul)
# Compiled construct parsers raise struct.error/IndexError where the interpreted
# ones raise ConstructError; all of them mean "the bytes do not fit the format".
_PARSE_ERRORS = (cs.ConstructError, struct.error, IndexError, ValueError, TypeError)


@dataclasses.dataclass(frozen=True, slots=True)
class Message:
    """Base of every message; subclasses set TYPE and STRUCT."""

    TYPE: ClassVar[MsgType]
    STRUCT: ClassVar[cs.Construct]

    def check(self) -> None:
        """Raise MessageError(OUT_OF_RANGE) when a field is beyond its range."""

    @property
    def name(self) -> str:
        return self.TYPE.name


_CATALOGUE: dict[int, type[Message]] = {}


def _fixed_layout(fields: tuple[Any, ...]) -> tuple[struct.Struct, tuple[int, ...]] | None:
    """A ``struct`` format equal to the construct fields, when they are all fixed-size
    integers or integer arrays; the per-tick messages take this path.  ``counts`` says
    how many values each field spans (1 for a scalar)."""
    fmt, counts = "<", []
    for field in fields:
        sub = field.subcon
        if isinstance(sub, cs.FormatField):
            fmt += sub.fmtstr[1:]
            counts.append(1)
        elif isinstance(sub, cs.Array) and isinstance(sub.subcon, cs.FormatField) and isinstance(sub.count, int):
            fmt += f"{sub.count}{sub.subcon.fmtstr[1:]}"
            counts.append(sub.count)
        else:
            return None
    return struct.Struct(fmt), tuple(counts)


def _flat_of(names: tuple[str, ...], counts: tuple[int, ...]) -> Callable[[Any], tuple[Any, ...]]:
    """The values of a fixed layout's fields in wire order, one per struct item: the
    fields themselves when all are scalars (one attrgetter), else arrays spread out."""
    if all(count == 1 for count in counts):
        if len(names) > 1:
            return operator.attrgetter(*names)
        return lambda msg: tuple(getattr(msg, name) for name in names)  # one field, or none
    # Generated, as quick_init's __init__ is: one tuple display with the arrays starred
    # (SENSORS: ``(m.t_ms, *m.adc)``) costs a quarter of a loop extending a list.
    items = "".join(f"m.{name}, " if count == 1 else f"*m.{name}, " for name, count in zip(names, counts))
    namespace: dict[str, Any] = {}
    exec(f"def flat(m):\n    return ({items})\n", {}, namespace)  # noqa: S102 (field names only)
    flat: Callable[[Any], tuple[Any, ...]] = namespace["flat"]
    return flat


def _args_of(counts: tuple[int, ...]) -> Callable[[tuple[Any, ...]], tuple[Any, ...]] | None:
    """The constructor's arguments from a fixed layout's unpacked items: None when they
    are the items themselves (all scalars), else an itemgetter of an index per scalar and
    a slice per array (SENSORS: ``flat[0], flat[1:5]``)."""
    if all(count == 1 for count in counts):
        return None
    keys: list[int | slice] = []
    i = 0
    for count in counts:
        keys.append(i if count == 1 else slice(i, i + count))
        i += count
    if len(keys) == 1:
        only = keys[0]
        return lambda flat: (flat[only],)
    args: Callable[[tuple[Any, ...]], tuple[Any, ...]] = operator.itemgetter(*keys)
    return args


class _Compiled:
    """A message class's compiled construct parser, made on first use: compiling every
    declaration costs a process tens of milliseconds at import (a firmware process is
    started per robot), and the messages of the control tick never need it."""

    def __init__(self, declared: cs.Construct) -> None:
        self.declared = declared

    def __get__(self, obj: object, cls: type) -> cs.Construct:
        compiled = self.declared.compile()
        setattr(cls, "STRUCT", compiled)  # from now on a plain class attribute
        return compiled


def _register(type_code: MsgType, *fields: Any) -> Any:
    declared = cs.Struct(*fields, cs.Terminated)

    def wrap(cls: type[M]) -> type[M]:
        quick_init(cls)
        cls.TYPE = type_code
        setattr(cls, "STRUCT", _Compiled(declared))
        cls._FIELDS = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[attr-defined]
        fixed = _fixed_layout(fields)
        cls._FIXED = fixed  # type: ignore[attr-defined]
        if fixed is not None:
            # The per-tick messages' paths, derived once from the declaration.
            cls._FLAT = staticmethod(_flat_of(cls._FIELDS, fixed[1]))  # type: ignore[attr-defined]
            cls._ARGS = staticmethod(gather) if (gather := _args_of(fixed[1])) else None  # type: ignore[attr-defined]
        _CATALOGUE[type_code] = cls
        return cls

    return wrap


def _range(name: str, value: int, lo: int, hi: int) -> None:
    if not lo <= value <= hi:
        raise MessageError(f"{name}={value} out of range {lo}..{hi}", NackCode.OUT_OF_RANGE)


def _check_adc(adc: tuple[int, ...]) -> None:
    for v in adc:
        if not 0 <= v <= ADC_MAX:  # every tick passes here: the message is made only for a fault
            for k, value in enumerate(adc, start=1):
                _range(f"adc[{k}]", value, 0, ADC_MAX)


@functools.cache
def _values(enum: type) -> frozenset[int]:
    # A set lookup: calling the enum costs more than the rest of a DRIVE's encoding.
    return frozenset(m.value for m in enum)  # type: ignore[attr-defined]


# The sets of every DRIVE's check, looked up once rather than on each tick.
_ACTIONS = _values(Action)
_SOURCES = _values(Source)


def _enum(name: str, value: int, enum: type) -> None:
    if value not in _values(enum):
        allowed = ", ".join(f"{m.value} {m.name}" for m in enum)  # type: ignore[attr-defined]
        raise MessageError(f"{name}={value} is not one of {allowed}", NackCode.OUT_OF_RANGE)


@_register(MsgType.PING, "nonce" / cs.Int32ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Ping(Message):
    nonce: int


@_register(MsgType.PONG, "nonce" / cs.Int32ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Pong(Message):
    nonce: int


@_register(MsgType.HELLO_REQ)
@dataclasses.dataclass(frozen=True, slots=True)
class HelloReq(Message):
    pass


@_register(
    MsgType.HELLO,
    "proto_version" / cs.Int8ul,
    "fw_version" / cs.Int16ul,
    "config_crc" / cs.Int32ul,
    "ram_used" / cs.Int16ul,
    "ram_total" / cs.Int16ul,
    "eeprom_used" / cs.Int16ul,
    "eeprom_total" / cs.Int16ul,
    "mode" / cs.Int8ul,
)
@dataclasses.dataclass(frozen=True, slots=True)
class Hello(Message):
    proto_version: int
    fw_version: int
    config_crc: int
    ram_used: int
    ram_total: int
    eeprom_used: int
    eeprom_total: int
    mode: int

    def check(self) -> None:
        _enum("mode", self.mode, Mode)


@_register(MsgType.SENSORS, "t_ms" / cs.Int32ul, "adc" / _ADC)
@dataclasses.dataclass(frozen=True, slots=True)
class Sensors(Message):
    t_ms: int
    adc: tuple[int, int, int, int]

    def check(self) -> None:
        _check_adc(self.adc)


@_register(
    MsgType.DRIVE,
    "t_ms" / cs.Int32ul,
    "action" / cs.Int8ul,
    "pwm_left" / cs.Int16sl,
    "pwm_right" / cs.Int16sl,
    "source" / cs.Int8ul,
)
@dataclasses.dataclass(frozen=True, slots=True)
class Drive(Message):
    t_ms: int
    action: int
    pwm_left: int
    pwm_right: int
    source: int

    def check(self) -> None:
        if (self.action in _ACTIONS and self.source in _SOURCES and -PWM_MAX <= self.pwm_left <= PWM_MAX
                and -PWM_MAX <= self.pwm_right <= PWM_MAX):
            return  # every tick passes here: the checks that name the fault only for one
        _enum("action", self.action, Action)
        _range("pwm_left", self.pwm_left, -PWM_MAX, PWM_MAX)
        _range("pwm_right", self.pwm_right, -PWM_MAX, PWM_MAX)
        _enum("source", self.source, Source)


@_register(MsgType.TEACH, "t_ms" / cs.Int32ul, "adc" / _ADC, "action" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Teach(Message):
    t_ms: int
    adc: tuple[int, int, int, int]
    action: int

    def check(self) -> None:
        _check_adc(self.adc)
        _enum("action", self.action, Action)


@_register(MsgType.HOME, "t_ms" / cs.Int32ul, "reason" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Home(Message):
    t_ms: int
    reason: int

    def check(self) -> None:
        _enum("reason", self.reason, HomeReason)


@_register(MsgType.HOMED, "t_ms" / cs.Int32ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Homed(Message):
    t_ms: int


@_register(MsgType.SET_MODE, "mode" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class SetMode(Message):
    mode: int

    def check(self) -> None:
        _enum("mode", self.mode, Mode)


@_register(MsgType.CFG_BEGIN, "size" / cs.Int16ul, "crc32" / cs.Int32ul)
@dataclasses.dataclass(frozen=True, slots=True)
class CfgBegin(Message):
    size: int
    crc32: int


@_register(MsgType.CFG_DATA, "offset" / cs.Int16ul, "data" / cs.GreedyBytes)
@dataclasses.dataclass(frozen=True, slots=True)
class CfgData(Message):
    offset: int
    data: bytes

    def check(self) -> None:
        if not 1 <= len(self.data) <= MAX_CFG_CHUNK:
            raise MessageError(
                f"CFG_DATA carries {len(self.data)} bytes; allowed 1..{MAX_CFG_CHUNK}",
                NackCode.BAD_LENGTH,
            )


@_register(MsgType.CFG_COMMIT)
@dataclasses.dataclass(frozen=True, slots=True)
class CfgCommit(Message):
    pass


@_register(MsgType.CFG_READ, "offset" / cs.Int16ul, "length" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class CfgRead(Message):
    offset: int
    length: int

    def check(self) -> None:
        _range("length", self.length, 1, MAX_CFG_READ)


@_register(MsgType.CFG_BYTES, "offset" / cs.Int16ul, "data" / cs.GreedyBytes)
@dataclasses.dataclass(frozen=True, slots=True)
class CfgBytes(Message):
    offset: int
    data: bytes


@_register(MsgType.ACK, "acked_type" / cs.Int8ul, "acked_seq" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Ack(Message):
    acked_type: int
    acked_seq: int


@_register(MsgType.NACK, "acked_type" / cs.Int8ul, "acked_seq" / cs.Int8ul, "code" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class Nack(Message):
    acked_type: int
    acked_seq: int
    code: int

    def check(self) -> None:
        _enum("code", self.code, NackCode)


# --- project-defined messages (free ranges of DESIGN section 3; docs/protocol.md) ---


@_register(MsgType.KB_READ, "table" / cs.Int8ul, "index" / cs.Int16ul, "count" / cs.Int8ul)
@dataclasses.dataclass(frozen=True, slots=True)
class KbRead(Message):
    table: int
    index: int
    count: int

    def check(self) -> None:
        _enum("table", self.table, KbTable)
        _range("count", self.count, 1, MAX_KB_ITEMS)


@_register(
    MsgType.KB_ITEMS,
    "table" / cs.Int8ul,
    "index" / cs.Int16ul,
    "total" / cs.Int16ul,
    "words" / cs.GreedyRange(cs.Int16ul),
)
@dataclasses.dataclass(frozen=True, slots=True)
class KbItems(Message):
    table: int
    index: int
    total: int
    words: tuple[int, ...]

    def check(self) -> None:
        _enum("table", self.table, KbTable)
        if len(self.words) > MAX_KB_ITEMS:
            raise MessageError(
                f"KB_ITEMS carries {len(self.words)} words; at most {MAX_KB_ITEMS}", NackCode.BAD_LENGTH
            )


@_register(MsgType.KB_CLEAR)
@dataclasses.dataclass(frozen=True, slots=True)
class KbClear(Message):
    pass


@_register(MsgType.KB_WRITE, "table" / cs.Int8ul, "words" / cs.GreedyRange(cs.Int16ul))
@dataclasses.dataclass(frozen=True, slots=True)
class KbWrite(Message):
    table: int
    words: tuple[int, ...]

    def check(self) -> None:
        _enum("table", self.table, KbTable)
        if not 1 <= len(self.words) <= MAX_KB_ITEMS:
            raise MessageError(
                f"KB_WRITE carries {len(self.words)} words; allowed 1..{MAX_KB_ITEMS}",
                NackCode.BAD_LENGTH,
            )
        for w in self.words:
            _range("word", w, 1, 0xFFFF)


@_register(MsgType.KB_SAVE)
@dataclasses.dataclass(frozen=True, slots=True)
class KbSave(Message):
    pass


@_register(MsgType.STATUS_REQ)
@dataclasses.dataclass(frozen=True, slots=True)
class StatusReq(Message):
    pass


@_register(
    MsgType.TELEMETRY,
    "t_ms" / cs.Int32ul,
    "mode" / cs.Int8ul,
    "examples_pos" / cs.Int16ul,
    "examples_neg" / cs.Int16ul,
    "hypotheses_pos" / cs.Int16ul,
    "hypotheses_neg" / cs.Int16ul,
    "unknown_states" / cs.Int32ul,
    "homes" / cs.Int16ul,
    "table_full" / cs.Int16ul,
    "rx_bad_frames" / cs.Int16ul,
    "rx_dropped_bytes" / cs.Int32ul,
    "rx_overflow" / cs.Int16ul,
    "tx_overflow" / cs.Int16ul,
    "nacks" / cs.Int16ul,
    "flash_status" / cs.Int8ul,
    "ram_used" / cs.Int16ul,
)
@dataclasses.dataclass(frozen=True, slots=True)
class Telemetry(Message):
    t_ms: int
    mode: int
    examples_pos: int
    examples_neg: int
    hypotheses_pos: int
    hypotheses_neg: int
    unknown_states: int
    homes: int
    table_full: int
    rx_bad_frames: int
    rx_dropped_bytes: int
    rx_overflow: int
    tx_overflow: int
    nacks: int
    flash_status: int
    ram_used: int


@_register(
    MsgType.EVENT,
    "t_ms" / cs.Int32ul,
    "kind" / cs.Int8ul,
    "sign" / cs.Int8ul,
    "rule" / cs.Int8ul,
    "word" / cs.Int16ul,
)
@dataclasses.dataclass(frozen=True, slots=True)
class Event(Message):
    t_ms: int
    kind: int
    sign: int
    rule: int
    word: int


def message_class(type_code: int) -> type[Message]:
    """The class of a message type; MessageError(UNKNOWN_TYPE) for others."""
    try:
        return _CATALOGUE[type_code]
    except KeyError:
        raise MessageError(f"unknown message type 0x{type_code:02X}", NackCode.UNKNOWN_TYPE) from None


def catalogue() -> dict[int, type[Message]]:
    """Every known message type and its class (a copy)."""
    return dict(_CATALOGUE)


def encode_payload(msg: Message) -> bytes:
    """The payload bytes of ``msg`` (range-checked first)."""
    msg.check()
    fixed = msg._FIXED  # type: ignore[attr-defined]
    if fixed is not None:
        flat = msg._FLAT(msg)  # type: ignore[attr-defined]
        try:
            return fixed[0].pack(*flat)
        except struct.error as exc:
            raise MessageError(f"{msg.name}: cannot encode {list(flat)}: {exc}", NackCode.OUT_OF_RANGE) from exc
    values = {name: getattr(msg, name) for name in msg._FIELDS}  # type: ignore[attr-defined]
    try:
        return msg.STRUCT.build(values)
    except (*_PARSE_ERRORS, OverflowError) as exc:
        raise MessageError(f"{msg.name}: cannot encode {values}: {exc}", NackCode.OUT_OF_RANGE) from exc


def decode_payload(type_code: int, payload: bytes) -> Message:
    """Parse ``payload`` as a message of ``type_code`` and range-check it."""
    cls = message_class(type_code)
    fixed = cls._FIXED  # type: ignore[attr-defined]
    if fixed is not None:
        layout, counts = fixed
        if len(payload) != layout.size:
            raise MessageError(
                f"{cls.TYPE.name}: payload of {len(payload)} bytes does not fit its format "
                f"({layout.size} bytes)",
                NackCode.BAD_LENGTH,
            )
        flat = layout.unpack(payload)
        gather = cls._ARGS  # type: ignore[attr-defined]
        msg = cls(*(flat if gather is None else gather(flat)))
        msg.check()
        return msg
    try:
        parsed = cls.STRUCT.parse(payload)
    except _PARSE_ERRORS as exc:
        raise MessageError(
            f"{cls.TYPE.name}: payload of {len(payload)} bytes does not fit its format",
            NackCode.BAD_LENGTH,
        ) from exc
    values = {}
    for name in cls._FIELDS:  # type: ignore[attr-defined]
        v = parsed[name]
        values[name] = tuple(v) if isinstance(v, list) else v
    msg = cls(**values)
    msg.check()
    return msg
