"""xorshift32 (Marsaglia 2003): the firmware's reproducible random source."""

from __future__ import annotations

#: A zero state would stay zero forever; seed 0 maps to this constant instead.
ZERO_SEED_REPLACEMENT = 0x9E3779B9


class XorShift32:
    __slots__ = ("state",)

    def __init__(self, seed: int) -> None:
        self.state = (seed & 0xFFFFFFFF) or ZERO_SEED_REPLACEMENT

    def next(self) -> int:
        x = self.state
        x ^= (x << 13) & 0xFFFFFFFF
        x ^= x >> 17
        x ^= (x << 5) & 0xFFFFFFFF
        self.state = x
        return x

    def below(self, n: int) -> int:
        """A value in 0..n-1 (modulo bias is below 1e-9 for the n <= 4 used here)."""
        return self.next() % n
