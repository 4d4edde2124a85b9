"""The DJSM knowledge base: fact bases P(+), P(-) and their hypotheses.

A hypothesis is the AND of two or more examples of the same sign and the same action,
with a non-empty state part (sensor bits, and the memory pairs of variants with memory).  Adding an example ``e`` to a base with examples E and
hypotheses H adds ``{e & x : x in E u H}`` (the incremental closure): every new
intersection involving ``e`` is ``e`` AND some earlier intersection or example.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from protocol import KbTable, Sign
from protocol.words import C_BITS, C_MASK

from .tables import WordTable

#: Called for each hypothesis added: (sign, word).
HypothesisHook = Callable[[int, int], None]
#: Called when a table had no room: (KbTable, word that was lost).
FullHook = Callable[[int, int], None]


@dataclasses.dataclass(frozen=True)
class AddResult:
    stored: bool  # the example went into its fact base
    duplicate: bool  # it was already there
    hypotheses: int  # hypotheses added by it
    lost: int  # words that did not fit (example or hypotheses)


def _noop(_a: int, _b: int) -> None:
    pass


def _embedded(h: int, example: int) -> bool:
    """Same action, and every sensor bit of ``h`` set in ``example``."""
    return (h & C_MASK) == (example & C_MASK) and (h & example) == h


def _embedded_in_any(h: int, examples: WordTable) -> bool:
    return any(_embedded(h, e) for e in examples)


class KnowledgeBase:
    """Four fixed tables, indexed by :class:`protocol.KbTable`.

    With ``ban`` (the JSM ban on counterexamples) no hypothesis may be embedded in an
    example of the other sign with the same action: such a hypothesis is not formed,
    and one that a new example contradicts is retracted.  With ``revise`` too, a new
    example removes the same word from the other sign's examples: a move of a state
    keeps one verdict, the latest (the ban has retracted what was made from the old one).
    """

    def __init__(self, capacity: Sequence[int], ban: bool = False, revise: bool = False) -> None:
        self.tables = tuple(WordTable(c) for c in capacity)
        self.ban = ban
        self.revise = revise
        self.on_hypothesis: HypothesisHook = _noop
        self.on_retract: HypothesisHook = _noop
        #: Called for each example that ``revise`` removes: (sign, word).
        self.on_revise: HypothesisHook = _noop
        self.on_full: FullHook = _noop

    def examples(self, sign: int) -> WordTable:
        return self.tables[KbTable.POS_EXAMPLES if sign == Sign.POS else KbTable.NEG_EXAMPLES]

    def hypotheses(self, sign: int) -> WordTable:
        return self.tables[KbTable.POS_HYPOTHESES if sign == Sign.POS else KbTable.NEG_HYPOTHESES]

    def clear(self) -> None:
        for t in self.tables:
            t.clear()

    def add_example(self, sign: int, word: int) -> AddResult:
        """Store a unique example and extend the hypotheses by the closure."""
        examples, hyps = self.examples(sign), self.hypotheses(sign)
        if word in examples:
            return AddResult(False, True, 0, 0)
        if self.ban:
            self._retract_contradicted(1 - sign, word)
        if self.revise:
            self._remove_example(1 - sign, word)
        counter = self.examples(1 - sign) if self.ban else None
        added = lost = 0
        hyp_table = KbTable.POS_HYPOTHESES if sign == Sign.POS else KbTable.NEG_HYPOTHESES
        # Snapshot the counts: e & (a hypothesis made from e here) adds nothing new.
        for source in (examples, hyps):
            for i in range(source.count):
                h = word & source[i]
                if not (h & C_MASK) or not (h >> C_BITS) or h in hyps:
                    continue
                if counter is not None and _embedded_in_any(h, counter):
                    continue
                if hyps.append(h):
                    added += 1
                    self.on_hypothesis(sign, h)
                else:
                    lost += 1
                    self.on_full(hyp_table, h)
        if not examples.append(word):
            lost += 1
            ex_table = KbTable.POS_EXAMPLES if sign == Sign.POS else KbTable.NEG_EXAMPLES
            self.on_full(ex_table, word)
            return AddResult(False, False, added, lost)
        return AddResult(True, False, added, lost)

    def _retract_contradicted(self, sign: int, example: int) -> None:
        """Remove the ``sign`` hypotheses embedded in ``example`` (same action)."""
        hyps = self.hypotheses(sign)
        i = 0
        while i < hyps.count:
            h = hyps[i]
            if _embedded(h, example):
                hyps.remove_at(i)
                self.on_retract(sign, h)
            else:
                i += 1

    def _remove_example(self, sign: int, word: int) -> None:
        """Remove ``word`` from the ``sign`` examples, if it is there (at most once: they are unique)."""
        examples = self.examples(sign)
        for i in range(examples.count):
            if examples[i] == word:
                examples.remove_at(i)
                self.on_revise(sign, word)
                return

    def add_hypothesis(self, sign: int, word: int) -> bool:
        """Store a hypothesis as given (KB_WRITE); False when the table is full."""
        hyps = self.hypotheses(sign)
        return word in hyps or hyps.append(word)

    def load(self, tables: Sequence[Sequence[int]]) -> int:
        """Fill the tables from a saved copy as stored; return the words that did not fit."""
        self.clear()
        lost = 0
        for table, words in zip(self.tables, tables):
            for w in words:
                lost += not table.append(w)
        return lost

    def snapshot(self) -> tuple[tuple[int, ...], ...]:
        return tuple(tuple(t.words()) for t in self.tables)

    def counts(self) -> tuple[int, int, int, int]:
        return tuple(t.count for t in self.tables)  # type: ignore[return-value]
