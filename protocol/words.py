"""The DJSM example/hypothesis word and how the paper prints it.

A word is 12 bits, ``S << 4 | C``.  ``S`` holds two bits per sensor, sensor k (1..4)
at printed columns ``2k-1, 2k`` of ``11223344``: ``10`` = does not see the line,
``01`` = sees it (an AND of examples may leave ``00`` = "either").  ``C`` is one-hot,
printed ``FBLR``.  So ``00010000 0010`` reads "sensor 2 sees the line: turn left".
"""

from __future__ import annotations

from collections.abc import Sequence

from .errors import ProtocolError

SENSOR_COUNT = 4
S_BITS = 8
C_BITS = 4
WORD_MASK = 0xFFF
S_MASK = 0xFF
C_MASK = 0xF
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


def make_word(s: int, action: int) -> int:
    return ((s & S_MASK) << C_BITS) | action_bit(action)


def format_word(word: int) -> str:
    """``"SSSSSSSS CCCC"`` exactly as the paper's tables print it."""
    return f"{(word >> C_BITS) & S_MASK:08b} {word & C_MASK:04b}"


def parse_word(text: str) -> int:
    """Inverse of :func:`format_word`; accepts ``"SSSSSSSS CCCC"`` or 12 bare bits."""
    bits = text.replace(" ", "")
    if len(bits) != S_BITS + C_BITS or set(bits) - {"0", "1"}:
        raise ProtocolError(
            f"bad hypothesis word {text!r}: expected 8 sensor bits, a space and 4 control bits, "
            "e.g. '00010000 0010'"
        )
    return int(bits, 2)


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
