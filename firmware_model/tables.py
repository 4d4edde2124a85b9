"""Fixed-capacity word tables: the DJSM fact and hypothesis bases live in these.

A table is allocated once with its capacity and never grows; ``append`` on a full
table returns False and the caller reports it.  Membership uses ``array.index`` so
the linear scan a small MCU would do runs at C speed here.
"""

from __future__ import annotations

import itertools
from array import array
from collections.abc import Iterator

# Stamps are unique across every table, so (table stamps) names one state of the bases.
_STAMPS = itertools.count(1)


class WordTable:
    """An append-only array of 16-bit words with a fixed capacity."""

    __slots__ = ("capacity", "count", "_words", "stamp")

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.count = 0
        self._words = array("H", bytes(2 * capacity))
        #: Changes with every change of the table: what was derived from it under an
        #: older stamp no longer holds (on a part, a "dirty" flag does this job).
        self.stamp = next(_STAMPS)

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[int]:
        # A copy made in C, then iterated: several times faster than a generator over
        # indices, and the per-tick decide walks the hypothesis tables.
        return iter(self._words[: self.count])

    def __getitem__(self, i: int) -> int:
        if not 0 <= i < self.count:
            raise IndexError(i)
        return self._words[i]

    def words(self) -> list[int]:
        return self._words[: self.count].tolist()

    def __contains__(self, word: int) -> bool:
        if not self.count:
            return False
        try:
            self._words.index(word, 0, self.count)
        except ValueError:
            return False
        return True

    @property
    def full(self) -> bool:
        return self.count >= self.capacity

    def append(self, word: int) -> bool:
        if self.count >= self.capacity:
            return False
        self._words[self.count] = word
        self.count += 1
        self.stamp = next(_STAMPS)
        return True

    def remove_at(self, i: int) -> None:
        """Drop entry ``i`` keeping the order of the rest (improved variants retract)."""
        words = self._words
        words[i : self.count - 1] = words[i + 1 : self.count]
        self.count -= 1
        self.stamp = next(_STAMPS)

    def clear(self) -> None:
        self.count = 0
        self.stamp = next(_STAMPS)
