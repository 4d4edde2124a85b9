"""Line sensors: ADC readings to the 8-bit DJSM sensor vector, with hysteresis.

A sensor starts seeing the line when its reading rises above ``threshold_on`` and
stops when it falls below ``threshold_off``; in between it keeps its last state, so
noise at the line's edge does not make S flicker.
"""

from __future__ import annotations

from collections.abc import Sequence

from protocol.words import miss_bit, see_bit

_SEE = tuple(see_bit(k) for k in range(1, 5))
_MISS = tuple(miss_bit(k) for k in range(1, 5))


class LineSensors:
    __slots__ = ("on", "off", "seen")

    def __init__(self, threshold_on: Sequence[int], threshold_off: Sequence[int]) -> None:
        self.on = tuple(threshold_on)
        self.off = tuple(threshold_off)
        self.seen = [False, False, False, False]

    def reset(self) -> None:
        self.seen = [False, False, False, False]

    def update(self, adc: Sequence[int]) -> int:
        """Apply one reading of the four sensors; return S."""
        s = 0
        seen = self.seen
        for k in range(4):
            v = adc[k]
            if v > self.on[k]:
                seen[k] = True
            elif v < self.off[k]:
                seen[k] = False
            s |= _SEE[k] if seen[k] else _MISS[k]
        return s
