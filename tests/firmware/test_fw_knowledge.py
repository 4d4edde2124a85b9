"""The DJSM knowledge base: the incremental closure against a brute-force reference."""

from __future__ import annotations

import itertools
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.knowledge import KnowledgeBase
from protocol import KbTable, Sign
from protocol.words import C_MASK, make_word, sensor_vector


def brute_force_hypotheses(examples: list[int]) -> set[int]:
    """Every AND of two or more examples with a surviving action and sensor part."""
    out = set()
    for r in range(2, len(examples) + 1):
        for subset in itertools.combinations(examples, r):
            h = subset[0]
            for x in subset[1:]:
                h &= x
            if h & C_MASK and h >> 4:
                out.add(h)
    return out


full_word = st.builds(
    lambda sees, action: make_word(sensor_vector(sees), action),
    st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans()),
    st.integers(1, 4),
)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(full_word, max_size=9))
def test_closure_equals_brute_force(words: list[int]) -> None:
    kb = KnowledgeBase((64, 64, 600, 600))
    for w in words:
        kb.add_example(Sign.POS, w)
    unique = list(dict.fromkeys(words))
    assert sorted(kb.examples(Sign.POS).words()) == sorted(unique)
    assert set(kb.hypotheses(Sign.POS).words()) == brute_force_hypotheses(unique)
    assert len(kb.hypotheses(Sign.POS)) == len(set(kb.hypotheses(Sign.POS).words())), "hypotheses repeat"
    assert len(kb.hypotheses(Sign.NEG)) == 0


@settings(max_examples=50, derandomize=True, deadline=None)
@given(st.lists(full_word, min_size=2, max_size=8))
def test_closure_does_not_depend_on_order(words: list[int]) -> None:
    shuffled = list(words)
    random.Random(len(words)).shuffle(shuffled)
    a, b = KnowledgeBase((64, 64, 600, 600)), KnowledgeBase((64, 64, 600, 600))
    for w in words:
        a.add_example(Sign.NEG, w)
    for w in shuffled:
        b.add_example(Sign.NEG, w)
    assert set(a.hypotheses(Sign.NEG).words()) == set(b.hypotheses(Sign.NEG).words())


def test_paper_rule_from_two_examples() -> None:
    """Sensor 2 sees the line in two states, both answered by L: one rule, 'sensor 2: L'."""
    kb = KnowledgeBase((8, 8, 8, 8))
    kb.add_example(Sign.POS, make_word(sensor_vector((False, True, False, False)), 3))
    kb.add_example(Sign.POS, make_word(sensor_vector((True, True, False, False)), 3))
    # 01 01 10 10 & 10 01 10 10 = 00 01 10 10
    assert kb.hypotheses(Sign.POS).words() == [0b00011010_0010]


def test_different_actions_make_no_hypothesis() -> None:
    kb = KnowledgeBase((8, 8, 8, 8))
    s = sensor_vector((False, True, False, False))
    kb.add_example(Sign.POS, make_word(s, 3))
    kb.add_example(Sign.POS, make_word(s, 4))
    assert len(kb.hypotheses(Sign.POS)) == 0
    assert len(kb.examples(Sign.POS)) == 2


def test_duplicate_is_not_stored_twice() -> None:
    kb = KnowledgeBase((8, 8, 8, 8))
    w = make_word(sensor_vector((False, True, False, False)), 3)
    assert kb.add_example(Sign.POS, w).stored
    second = kb.add_example(Sign.POS, w)
    assert second.duplicate and not second.stored
    assert len(kb.examples(Sign.POS)) == 1


def test_tiny_tables_fill_up_and_report() -> None:
    kb = KnowledgeBase((2, 2, 1, 1))
    lost: list[tuple[int, int]] = []
    kb.on_full = lambda table, word: lost.append((table, word))
    words = [make_word(sensor_vector(s), 1) for s in ((0, 0, 0, 0), (1, 0, 0, 0), (1, 1, 0, 0), (0, 0, 1, 1))]
    results = [kb.add_example(Sign.POS, w) for w in words]
    assert len(kb.examples(Sign.POS)) == 2 and kb.examples(Sign.POS).full
    assert len(kb.hypotheses(Sign.POS)) == 1
    assert not results[2].stored and not results[3].stored
    assert (KbTable.POS_EXAMPLES, words[2]) in lost
    assert any(t == KbTable.POS_HYPOTHESES for t, _ in lost)
    # The tables are what they were: full, not grown.
    assert kb.tables[KbTable.POS_EXAMPLES].capacity == 2
