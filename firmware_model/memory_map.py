"""The memory map: every fixed buffer of the firmware model with its declared size.

This is the one place where sizes are fixed.  ``ram_used`` is the sum of the RAM
regions, as a linker map would count the static data of the real part
(ATmega328P class: 2048 bytes of RAM, 1024 bytes of EEPROM).  The DJSM tables are
sized from the config's capacities, everything else is constant.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from protocol import FrameDecoder
from protocol.config_image import IMAGE_SIZE
from protocol.limits import MAX_BODY_SIZE

RAM_TOTAL = 2048
EEPROM_TOTAL = 1024

#: UART receive ring: a few SENSORS frames of slack between two superloop passes.
UART_RX_RING = 128
#: UART transmit ring: one largest reply (CFG_BYTES of 200 bytes is 209 on the wire).
UART_TX_RING = 256
#: Frame receive buffer of the push decoder (COBS is decoded in place).
FRAME_RX_BUFFER = FrameDecoder.BUFFER_BYTES
#: Scratch where an outgoing body is built before COBS encoding into the TX ring.
FRAME_TX_SCRATCH = MAX_BODY_SIZE
#: The active config, copied out of flash at boot.
CONFIG_COPY = IMAGE_SIZE
#: Bytes per stored DJSM word (12 bits used).
WORD_BYTES = 2
#: Learner state: pending example (word 2, t0 4), hold action 1, last S 1 (variant
#: crossing: which sensors saw the line at the last tick in bits 0-3; crossing_hold: the
#: side held in bit 4, the side the line grew on in bits 5-6), when the line
#: was lost 4 (the approach from home, variant approach, or the lost state, variant
#: recover: never both at once), the last answer of the knowledge base (S 1, action 1),
#: flags 1 (mode, waiting for home, approaching, tables or mode changed since that
#: answer, the side where the line was last seen: also memory pair LL of variant side),
#: and 6 more bits of flags: memory pair HH of variant sighted (the line seen since
#: home), whether that answer was an embedded rule's or the nearest's, the move
#: driven at the last tick (variant carry, 3 bits) and whether a rule drove it (variant
#: onward).  The memory pairs
#: are computed into the state on each tick, not stored: the word is two bytes anyway.
LEARNER_STATE = 16
#: Variant passed: the states a pivot held on its way to the target passed, a word
#: each, and their count; and their copy while the hold's verdict waits a tick
#: (settle).  Only states with the line on one half of the row count, and a half has
#: three patterns: sensor 1, 2 or both (3, 4 or both).  The sighted pair holds while the
#: line is in sight, and the side pair names that half, so the default's states do not
#: pass more; a fourth state of another composition is not noted, in the C build alike.
PASSED_STATES = 3
PASSED_STATE = 2 * (PASSED_STATES * WORD_BYTES + 1)
#: Sensor hysteresis state: one "sees" flag per sensor.
SENSOR_STATE = 4
#: xorshift32 state.
RNG_STATE = 4
#: Timers: last t_ms, next telemetry, boot time.
TIMER_STATE = 12
#: Telemetry and link counters (16-bit and 32-bit, see the TELEMETRY message).
COUNTERS = 40
#: Last DRIVE sent, replayed for a repeated t_ms (a resent SENSORS).
LAST_DRIVE = 12
#: Config upload state: size, CRC, bytes received, active flag.
UPLOAD_STATE = 12
#: Stack reserve: what a small superloop with shallow calls needs on such a part.
STACK_RESERVE = 256

#: EEPROM: two config slots (A, B), then two knowledge-base slots (A, B), each pair
#: written alternately so that a write cut short leaves the other copy good.
SLOT_SIZE = 128
SLOT_A_OFFSET = 0
SLOT_B_OFFSET = SLOT_SIZE
#: Config slot header: generation u32 (0 and 0xFFFFFFFF = empty) and its complement.
SLOT_HEADER = 8
SLOT_IMAGE_MAX = SLOT_SIZE - SLOT_HEADER
KB_SLOT_SIZE = 384
KB_A_OFFSET = 2 * SLOT_SIZE
KB_B_OFFSET = KB_A_OFFSET + KB_SLOT_SIZE
#: KB slot header: magic u32, generation u32, 4 counts u16; CRC-32 trailer.
KB_HEADER = 4 + 4 + 4 * 2
KB_TRAILER = 4

TABLE_NAMES = ("examples_pos", "examples_neg", "hypotheses_pos", "hypotheses_neg")


@dataclasses.dataclass(frozen=True)
class Region:
    name: str
    size: int
    memory: str  # "ram" or "eeprom"


def ram_regions(capacity: Sequence[int]) -> list[Region]:
    """The RAM map for the given table capacities (P(+), P(-) examples; (+), (-) hyps)."""
    fixed = [
        ("uart_rx_ring", UART_RX_RING),
        ("uart_tx_ring", UART_TX_RING),
        ("frame_rx_buffer", FRAME_RX_BUFFER),
        ("frame_tx_scratch", FRAME_TX_SCRATCH),
        ("config_copy", CONFIG_COPY),
    ]
    tables = [(f"table_{name}", cap * WORD_BYTES) for name, cap in zip(TABLE_NAMES, capacity)]
    state = [
        ("learner_state", LEARNER_STATE),
        ("passed_state", PASSED_STATE),
        ("sensor_state", SENSOR_STATE),
        ("rng_state", RNG_STATE),
        ("timer_state", TIMER_STATE),
        ("counters", COUNTERS),
        ("last_drive", LAST_DRIVE),
        ("upload_state", UPLOAD_STATE),
        ("stack_reserve", STACK_RESERVE),
    ]
    return [Region(n, s, "ram") for n, s in fixed + tables + state]


def kb_copy_size(capacity: Sequence[int]) -> int:
    """Bytes of one saved copy of a full knowledge base of these capacities."""
    return KB_HEADER + WORD_BYTES * sum(capacity) + KB_TRAILER


def eeprom_regions(capacity: Sequence[int]) -> list[Region]:
    """What the persisted config slots and the two saved KB copies occupy."""
    kb = kb_copy_size(capacity)
    return [
        Region("config_slot_a", SLOT_SIZE, "eeprom"),
        Region("config_slot_b", SLOT_SIZE, "eeprom"),
        Region("kb_copy_a", kb, "eeprom"),
        Region("kb_copy_b", kb, "eeprom"),
    ]


def ram_used(capacity: Sequence[int]) -> int:
    return sum(r.size for r in ram_regions(capacity))


def eeprom_used(capacity: Sequence[int]) -> int:
    return sum(r.size for r in eeprom_regions(capacity))


def check_budget(capacity: Sequence[int]) -> str | None:
    """None when the capacities fit the part, else a sentence saying what overflows."""
    ram, eeprom = ram_used(capacity), eeprom_used(capacity)
    if kb_copy_size(capacity) > KB_SLOT_SIZE:
        return (
            f"tables of capacity {tuple(capacity)} need {kb_copy_size(capacity)} bytes per saved "
            f"knowledge base; a KB slot holds {KB_SLOT_SIZE}"
        )
    if ram > RAM_TOTAL:
        return f"tables of capacity {tuple(capacity)} need {ram} bytes of RAM; the part has {RAM_TOTAL}"
    if eeprom > EEPROM_TOTAL:
        return (
            f"tables of capacity {tuple(capacity)} need {eeprom} bytes of EEPROM; "
            f"the part has {EEPROM_TOTAL}"
        )
    return None


def format_map(capacity: Sequence[int]) -> str:
    """The map as a linker would print it: offset, size, name; totals at the end."""
    lines = ["RAM                          offset   size"]
    offset = 0
    for r in ram_regions(capacity):
        lines.append(f"  {r.name:<26} 0x{offset:04X} {r.size:6d}")
        offset += r.size
    lines.append(f"  {'ram_used':<26}        {offset:6d} / {RAM_TOTAL}")
    lines.append("EEPROM                       offset   size")
    offsets = (SLOT_A_OFFSET, SLOT_B_OFFSET, KB_A_OFFSET, KB_B_OFFSET)
    for r, offset in zip(eeprom_regions(capacity), offsets):
        lines.append(f"  {r.name:<26} 0x{offset:04X} {r.size:6d}")
    lines.append(f"  {'eeprom_used':<26}        {eeprom_used(capacity):6d} / {EEPROM_TOTAL}")
    return "\n".join(lines)
