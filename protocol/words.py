"""The DJSM example/hypothesis word and how the paper prints it.

A word is 12 bits, ``S << 4 | C``.  ``S`` holds two bits per sensor, sensor k (1..4)
at printed columns ``2k-1, 2k`` of ``11223344``: ``10`` = does not see the line,
``01`` = sees it (an AND of examples may leave ``00`` = "either").  ``C`` is one-hot,
printed ``FBLR``.  So ``00010000 0010`` reads "sensor 2 sees the line: turn left".

Memory pairs (DESIGN section 4, variants with memory) extend the state above the
paper's 12 bits: pair j (1, 2) sits at word bits ``12 + 2(j-1)`` (holds, ``01``) and
``13 + 2(j-1)`` (does not hold, ``10``), so a word still fits two bytes and a word of
``paper`` is unchanged.  They are printed after the sensors, pair 1 first:
``SSSSSSSS MM CCCC`` under ``11223344 LL FBLR`` (what each pair remembers is the
variant's: :data:`MEMORY_HEADERS`).  The *state* of a word is everything above C: the
sensor bits and the memory bits.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from .errors import ProtocolError

SENSOR_COUNT = 4
S_BITS = 8
C_BITS = 4
WORD_MASK = 0xFFF
S_MASK = 0xFF
C_MASK = 0xF
#: Memory pairs a word can hold above the paper's 12 bits (two bytes in all).
MAX_MEMORY_PAIRS = 2
#: The state part of a word (``word >> C_BITS``): sensors, then the memory pairs above.
STATE_MASK = (1 << (S_BITS + 2 * MAX_MEMORY_PAIRS)) - 1
#: The column header of a memory pair in a printed table, by what it remembers.
MEMORY_HEADERS = {"side": "LL", "sighted": "HH"}
SENSOR_HEADER = "11223344"
ACTION_HEADER = "FBLR"
#: Action code (1 F, 2 B, 3 L, 4 R, as on the wire) -> its one-hot C bit.
ACTION_LETTERS = "FBLR"


def see_bit(k: int) -> int:
    """The S bit that says sensor ``k`` (1..4) sees the line."""
    return 1 << (S_BITS - 2 * k)


def miss_bit(k: int) -> int:
    """The S bit that says sensor ``k`` (1..4) does not see the line."""
    return 1 << (S_BITS + 1 - 2 * k)


def sensor_vector(sees: Sequence[bool]) -> int:
    """S for four booleans, sensor 1 first."""
    s = 0
    for k, seen in enumerate(sees, start=1):
        s |= see_bit(k) if seen else miss_bit(k)
    return s


def seen_mask(s: int) -> int:
    """4-bit index into a target truth table: bit ``k-1`` set when sensor k sees."""
    mask = 0
    for k in range(1, SENSOR_COUNT + 1):
        if s & see_bit(k):
            mask |= 1 << (k - 1)
    return mask


def action_bit(action: int) -> int:
    """The one-hot C bits of action code 1..4 (F, B, L, R)."""
    if not 1 <= action <= 4:
        raise ProtocolError(f"action {action} has no control bit; allowed 1..4 (F, B, L, R)")
    return 1 << (C_BITS - action)


def word_action(word: int) -> int:
    """Action code 1..4 of a word with exactly one C bit, else 0."""
    c = word & C_MASK
    return {8: 1, 4: 2, 2: 3, 1: 4}.get(c, 0)


def memory_holds_bit(j: int) -> int:
    """The state bit that says memory pair ``j`` (1..2) holds (``01``)."""
    return 1 << (S_BITS + 2 * (j - 1))


def memory_pair(j: int, holds: bool) -> int:
    """The state bits of memory pair ``j``: ``01`` when it holds, ``10`` when not."""
    bit = memory_holds_bit(j)
    return bit if holds else bit << 1


def memory_pairs_in(words: Iterable[int]) -> int:
    """How many memory pairs the words use: enough to print every one of them without
    losing a bit (a variant's examples state every pair, so a base with examples shows
    its variant's count)."""
    top = 0
    for w in words:
        top |= w >> (C_BITS + S_BITS)
    return 2 if top >> 2 else 1 if top else 0


def make_word(s: int, action: int) -> int:
    """The word of state ``s`` (sensors and memory pairs) and an action code."""
    return ((s & STATE_MASK) << C_BITS) | action_bit(action)


def word_state(word: int) -> int:
    """The state part of a word: sensor bits, and memory pairs above them."""
    return (word >> C_BITS) & STATE_MASK


def format_word(word: int, pairs: int = 0) -> str:
    """``"SSSSSSSS CCCC"`` exactly as the paper's tables print it; with memory pairs
    ``"SSSSSSSS MM CCCC"`` (``pairs`` of them, pair 1 first)."""
    sensors = f"{(word >> C_BITS) & S_MASK:08b}"
    memory = "".join(f"{(word >> (C_BITS + S_BITS + 2 * j)) & 3:02b}" for j in range(pairs))
    return f"{sensors} {memory} {word & C_MASK:04b}" if pairs else f"{sensors} {word & C_MASK:04b}"


def parse_word(text: str) -> int:
    """Inverse of :func:`format_word`; accepts ``"SSSSSSSS CCCC"``, ``"SSSSSSSS MM CCCC"``,
    ``"SSSSSSSS MMMM CCCC"`` or the same bits without spaces."""
    parts = text.split()
    bits = "".join(parts)
    pairs = (len(bits) - S_BITS - C_BITS) // 2
    if (set(bits) - {"0", "1"} or len(bits) % 2 or not 0 <= pairs <= MAX_MEMORY_PAIRS
            or (len(parts) > 1 and (len(parts[0]) != S_BITS or len(parts[-1]) != C_BITS))):
        raise ProtocolError(
            f"bad hypothesis word {text!r}: expected 8 sensor bits, optionally 2 or 4 memory bits, "
            "and 4 control bits, separated by spaces, e.g. '00010000 0010' or '00010000 01 0010'"
        )
    memory = int(bits[S_BITS:S_BITS + 2 * pairs] or "0", 2)
    # Printed pair 1 first; in the word pair 1 is the lower one.
    swapped = sum(((memory >> (2 * (pairs - 1 - j))) & 3) << (2 * j) for j in range(pairs))
    return (swapped << (C_BITS + S_BITS)) | (int(bits[:S_BITS], 2) << C_BITS) | int(bits[-C_BITS:], 2)


def word_problem(word: int, example: bool) -> str | None:
    """Why a DJSM table may not hold ``word``, or None: one action bit, no pair (sensor
    or memory) read as both ``01`` and ``10``, and a state that says something (every
    sensor for an example, at least one sensor or memory bit for a hypothesis)."""
    if word < 0 or word >> (C_BITS + S_BITS + 2 * MAX_MEMORY_PAIRS):
        return "the word has more than 16 bits"
    if bin(word & C_MASK).count("1") != 1:
        return "the action part FBLR must have exactly one 1"
    s = (word >> C_BITS) & S_MASK
    for k in range(1, SENSOR_COUNT + 1):
        sees, misses = bool(s & see_bit(k)), bool(s & miss_bit(k))
        if sees and misses:
            return f"sensor {k} reads 11 (sees and does not see the line)"
        if example and not (sees or misses):
            return f"sensor {k} reads 00; an example states every sensor (10 or 01)"
    state = word_state(word)
    for j in range(1, MAX_MEMORY_PAIRS + 1):
        holds = memory_holds_bit(j)
        if state & holds and state & (holds << 1):
            return f"memory pair {j} reads 11"
    if not state:
        return "a hypothesis needs at least one sensor or memory bit"
    return None


def describe_word(word: int) -> str:
    """A readable rule: ``"sensor 2 sees the line: L"``."""
    s = (word >> C_BITS) & S_MASK
    parts = []
    for k in range(1, SENSOR_COUNT + 1):
        if s & see_bit(k) and s & miss_bit(k):
            parts.append(f"sensor {k} contradictory")
        elif s & see_bit(k):
            parts.append(f"sensor {k} sees the line")
        elif s & miss_bit(k):
            parts.append(f"sensor {k} does not see it")
    action = word_action(word)
    what = ACTION_LETTERS[action - 1] if action else f"C={word & C_MASK:04b}"
    return f"{', '.join(parts) or 'always'}: {what}"
