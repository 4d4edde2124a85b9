"""Memory pairs in the state (DESIGN section 4) and the exact-example switch.

The memory pairs are facts the firmware keeps from earlier ticks, coded like a sensor;
what to do with them is learned like any other bit of S.  These tests hold the facts
to what their features say, and show the lost state learned, not driven by a reflex.
"""

from __future__ import annotations

from firmware_model.knowledge import KnowledgeBase
from firmware_model.learner import Learner
from firmware_model.variants import features_of
from protocol import Action, Event, EventKind, FirmwareConfig, Message, Mode, Sign, Source, feature_bits
from protocol.words import (C_BITS, S_MASK, format_word, make_word, memory_pair, parse_word, see_bit,
                            sensor_vector, word_problem)

DARK, LIGHT = 900, 100
LOST = sensor_vector((False,) * 4)


def adc(*sees: int) -> tuple[int, int, int, int]:
    return tuple(DARK if s else LIGHT for s in sees)  # type: ignore[return-value]


def make(*features: str, **kw: object) -> tuple[Learner, list[Message]]:
    bits = feature_bits(features)
    out: list[Message] = []
    config = FirmwareConfig(features=bits, boot_mode=Mode.LEARN_RL, **kw)  # type: ignore[arg-type]
    return Learner(config, KnowledgeBase(config.capacity, ban=features_of(bits).ban), out.append), out


def examples(out: list[Message]) -> list[Event]:
    return [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE]


def test_a_memory_word_fits_two_bytes_and_prints_after_the_sensors() -> None:
    word = make_word(sensor_vector((False, True, False, False)) | memory_pair(1, True) | memory_pair(2, False),
                     Action.L)
    assert word < 1 << 16 and format_word(word, 2) == "10011010 0110 0010"
    assert parse_word("10011010 0110 0010") == word and parse_word(format_word(word, 1)) == word & 0x3FFF
    assert format_word(word & 0xFFF) == "10011010 0010"  # the paper's word is the low 12 bits, unchanged
    assert word_problem(word, example=True) is None
    assert "memory pair 1 reads 11" in str(word_problem(word | 3 << 12, example=False))


def test_side_remembers_where_the_line_was_last_seen() -> None:
    learner, out = make("side", timeout_ms=200)
    learner.on_sensors(0, adc(1, 0, 0, 0))  # the line on the left: a draw is held here
    for t in range(10, 300, 10):
        learner.on_sensors(t, adc(0, 0, 0, 0))  # lost for the timeout: rule 5 on the lost state
    lost_example = [e for e in examples(out) if e.rule == 5][0]
    assert (lost_example.word >> C_BITS) & S_MASK == LOST
    assert lost_example.word >> C_BITS & ~S_MASK == memory_pair(1, True), "lost, line last seen left"
    learner.homed()
    learner.on_sensors(400, adc(0, 0, 0, 1))  # now on the right
    for t in range(410, 700, 10):
        learner.on_sensors(t, adc(0, 0, 0, 0))
    last = [e for e in examples(out) if e.rule == 5][-1]
    assert last.word >> C_BITS & ~S_MASK == memory_pair(1, False), "lost, line last seen right"


def test_sighted_is_reset_by_home_and_set_by_the_line() -> None:
    learner, _ = make("sighted")
    assert learner._memory() == memory_pair(1, False)
    learner.on_sensors(0, adc(0, 1, 0, 0))
    assert learner._memory() == memory_pair(1, True)
    learner.on_sensors(10, adc(0, 0, 0, 0))
    assert learner._memory() == memory_pair(1, True), "lost after seeing it: still sighted"
    learner.homed()
    assert learner._memory() == memory_pair(1, False)
    learner.on_sensors(20, adc(0, 1, 0, 0))
    learner.set_mode(Mode.WORK, 30)
    assert learner._memory() == memory_pair(1, False), "each start of a mode knows only what it sees"


def test_the_lost_state_is_decided_by_what_was_learned_of_it() -> None:
    # The same lost sensors, two memories, two learned moves: no reflex, source hypothesis.
    learner, _ = make("sighted", "side", "exact")
    learner.set_mode(Mode.WORK, 0)
    lost_sighted_left = LOST | memory_pair(1, True) | memory_pair(2, True)
    lost_sighted_right = LOST | memory_pair(1, False) | memory_pair(2, True)
    learner.kb.examples(Sign.POS).append(make_word(lost_sighted_left, Action.L))
    learner.kb.examples(Sign.POS).append(make_word(lost_sighted_right, Action.R))
    learner.on_sensors(10, adc(1, 0, 0, 0))
    d = learner.on_sensors(20, adc(0, 0, 0, 0))
    assert (d.action, d.source) == (Action.L, Source.HYPOTHESIS)
    learner.on_sensors(30, adc(0, 0, 0, 1))
    d = learner.on_sensors(40, adc(0, 0, 0, 0))
    assert (d.action, d.source) == (Action.R, Source.HYPOTHESIS)


def test_exact_puts_the_example_of_the_state_before_a_more_general_hypothesis() -> None:
    state = sensor_vector((False, True, True, False))
    general = make_word(see_bit(2), Action.L)  # "sensor 2 sees the line: L", embedded in the state
    for features, want in (((), Action.L), (("exact",), Action.F)):
        learner, _ = make(*features)
        learner.set_mode(Mode.WORK, 0)
        learner.kb.hypotheses(Sign.POS).append(general)
        learner.kb.examples(Sign.POS).append(make_word(state, Action.F))
        assert learner.decide(state) == want, features
    # A (-)example of the same state and move takes the example's word away.
    learner, _ = make("exact")
    learner.kb.hypotheses(Sign.POS).append(general)
    learner.kb.examples(Sign.POS).append(make_word(state, Action.F))
    learner.kb.examples(Sign.NEG).append(make_word(state, Action.F))
    assert learner.decide(state) == Action.L
