"""Named values of the wire protocol: message types, actions, modes, NACK codes."""

from __future__ import annotations

from enum import IntEnum


def enum_name(enum: type[IntEnum], value: int) -> str:
    """``value``'s name in ``enum``, lower case, or the number itself when it has none
    (a newer firmware may send a value this host does not know)."""
    try:
        return enum(value).name.lower()
    except ValueError:
        return str(value)


class MsgType(IntEnum):
    PING = 0x01
    HELLO_REQ = 0x02
    SENSORS = 0x10
    TEACH = 0x11
    HOMED = 0x12
    SET_MODE = 0x20
    CFG_BEGIN = 0x30
    CFG_DATA = 0x31
    CFG_COMMIT = 0x32
    CFG_READ = 0x33
    KB_READ = 0x40
    KB_CLEAR = 0x41
    KB_WRITE = 0x42
    KB_SAVE = 0x43
    STATUS_REQ = 0x44
    HELLO = 0x80
    PONG = 0x81
    DRIVE = 0x90
    TELEMETRY = 0x91
    HOME = 0x92
    EVENT = 0x93
    CFG_BYTES = 0xB3
    KB_ITEMS = 0xC0
    ACK = 0xE0
    NACK = 0xE1


class Action(IntEnum):
    STOP = 0
    F = 1
    B = 2
    L = 3
    R = 4


#: The four moves DJSM chooses from (STOP is never learned).
MOVES = (Action.F, Action.B, Action.L, Action.R)


class Source(IntEnum):
    """Why the firmware sent this DRIVE."""

    IDLE = 0
    HYPOTHESIS = 1
    RANDOM = 2
    TEACHER = 3
    WAITING_HOME = 4


class Mode(IntEnum):
    IDLE = 0
    LEARN_RL = 1
    LEARN_TEACHER = 2
    WORK = 3


class NackCode(IntEnum):
    BAD_LENGTH = 1
    UNKNOWN_TYPE = 2
    BAD_STATE = 3
    OUT_OF_RANGE = 4
    BAD_CRC = 5
    BAD_IMAGE = 6
    MEMORY_FULL = 7
    BUSY = 8


class HomeReason(IntEnum):
    TIMEOUT = 1


class KbTable(IntEnum):
    """The four DJSM tables, as KB_READ / KB_WRITE / KB_ITEMS name them."""

    POS_EXAMPLES = 0
    NEG_EXAMPLES = 1
    POS_HYPOTHESES = 2
    NEG_HYPOTHESES = 3


class Sign(IntEnum):
    POS = 0
    NEG = 1


class EventKind(IntEnum):
    """What an EVENT frame reports (see docs/protocol.md)."""

    EXAMPLE = 1  # an example was classified and stored; rule = 1..5 (0 = teacher)
    DUPLICATE = 2  # an example was classified but already known; rule as above
    HYPOTHESIS = 3  # a hypothesis was added to the sign's base
    TABLE_FULL = 4  # a table had no room; rule = KbTable code, word = what was lost
    MODE = 5  # the mode changed; rule = new mode
    RETRACTED = 6  # a hypothesis was removed (improved variants only)
    REVISED = 7  # an example was removed: a later outcome of its move went to the other sign (variant revise)


class FlashStatus(IntEnum):
    """What the firmware found in its flash at boot (bit set per region repaired)."""

    OK = 0
    SLOT_A_BAD = 1
    SLOT_B_BAD = 2
    NO_VALID_CONFIG = 4  # defaults in use
    KB_BAD = 8  # knowledge base region damaged, started empty
    FORMATTED = 16  # flash file absent or wrong size: created from defaults


class ConflictPolicy(IntEnum):
    """How work mode picks among embedded (+)hypotheses of different actions."""

    SPECIFIC = 0  # the most specific hypothesis (most S bits) wins; ties: the oldest
    FIRST = 1  # the oldest embedded hypothesis wins
    VOTE = 2  # the action with the most embedded hypotheses wins; ties: the oldest
    RANDOM = 3  # a uniformly random one of the embedded hypotheses
