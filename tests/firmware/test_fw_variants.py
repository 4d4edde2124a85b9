"""Each switch of the improved variants does what docs/djsm.md says, and paper none of it."""

from __future__ import annotations

from firmware_model.knowledge import KnowledgeBase
from firmware_model.learner import CROSSING_GAP_MS, FLEETING_MS, Learner
from firmware_model.variants import features_of
from protocol import Action, ConflictPolicy, Event, EventKind, FirmwareConfig, FEATURES, Home, Message, Mode, Sign, Source, feature_bits
from protocol.features import BY_NAME
from protocol.words import action_bit, make_word, memory_pair, sensor_vector

DARK, LIGHT = 900, 100


def adc(*sees: int) -> tuple[int, int, int, int]:
    return tuple(DARK if s else LIGHT for s in sees)  # type: ignore[return-value]


def on(*features: str) -> int:
    """The config image's feature bits of these switches."""
    return feature_bits(features)


def make(features: int, **kw: object) -> tuple[Learner, list[Message]]:
    out: list[Message] = []
    config = FirmwareConfig(features=features, boot_mode=Mode.LEARN_RL, **kw)  # type: ignore[arg-type]
    kb = KnowledgeBase(config.capacity, ban=features_of(features).ban, revise=features_of(features).revise)
    return Learner(config, kb, out.append), out


def test_paper_switches_nothing_on() -> None:
    f = features_of(on())
    assert (f.ban, f.closed, f.keep_goal, f.strict, f.lost_moves) == (False, False, False, False, None)
    assert set(f.moves) == {Action.F, Action.B, Action.L, Action.R}


def test_forward_never_draws_backward() -> None:
    for seed in range(1, 200):
        learner, _ = make(on('forward'), seed=seed)
        assert learner.draw(sensor_vector((False, True, False, False))) != Action.B


def test_retreat_draws_backward_only_when_the_line_is_lost() -> None:
    lost, seen = set(), set()
    for seed in range(1, 200):
        learner, _ = make(on('forward', 'retreat'), seed=seed)
        lost.add(learner.draw(sensor_vector((False,) * 4)))
        seen.add(learner.draw(sensor_vector((False, False, True, False))))
    assert Action.B in lost and Action.B not in seen


def test_ban_blocks_and_retracts_contradicted_hypotheses() -> None:
    kb = KnowledgeBase((16, 16, 16, 16), ban=True)
    retracted: list[int] = []
    kb.on_retract = lambda sign, word: retracted.append(word)
    a = make_word(sensor_vector((False, True, False, False)), Action.L)
    b = make_word(sensor_vector((True, True, False, False)), Action.L)
    kb.add_example(Sign.POS, a)
    kb.add_example(Sign.POS, b)
    h = a & b  # "sensor 2 sees, sensors 3 and 4 do not: L"
    assert kb.hypotheses(Sign.POS).words() == [h]
    kb.add_example(Sign.NEG, a)  # the same state and action, now seen to fail
    assert retracted == [h] and len(kb.hypotheses(Sign.POS)) == 0
    # And it is not formed again from a new positive example.
    kb.add_example(Sign.POS, make_word(sensor_vector((False, True, False, True)), Action.L))
    assert h not in kb.hypotheses(Sign.POS)


def test_without_ban_nothing_is_retracted() -> None:
    kb = KnowledgeBase((16, 16, 16, 16), ban=False)
    a = make_word(sensor_vector((False, True, False, False)), Action.L)
    kb.add_example(Sign.POS, a)
    kb.add_example(Sign.POS, make_word(sensor_vector((True, True, False, False)), Action.L))
    kb.add_example(Sign.NEG, a)
    assert len(kb.hypotheses(Sign.POS)) == 1


def test_closed_classifies_a_hypothesis_driven_action() -> None:
    for variant, judged in ((on(), False), (on('closed'), True)):
        learner, out = make(variant)
        learner.kb.hypotheses(Sign.POS).append(make_word(0b10000000, Action.F))  # "sensor 1 does not see: F"
        d = learner.on_sensors(0, adc(0, 0, 0, 0))
        assert d.source == Source.HYPOTHESIS
        learner.on_sensors(10, adc(0, 0, 0, 1))  # S changed, T = P2 false before and after: rule 1
        rules = [m.rule for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE]
        assert rules == ([1] if judged else [])


def test_keep_goal_rewards_keeping_the_target_instead_of_going_home() -> None:
    for variant, goes_home in ((on(), True), (on('goal'), False)):
        learner, out = make(variant, timeout_ms=300)
        for t in range(0, 400, 10):
            learner.on_sensors(t, adc(0, 1, 0, 0))  # T = P2 holds all along
        homes = [m for m in out if isinstance(m, Home)]
        assert bool(homes) == goes_home
        ev = [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE]
        assert ev and ev[0].sign == (Sign.NEG if goes_home else Sign.POS)


def test_strict_makes_losing_the_target_negative() -> None:
    for variant, sign in ((on(), Sign.POS), (on('strict'), Sign.NEG)):
        learner, out = make(variant)
        learner.on_sensors(0, adc(0, 1, 0, 0))
        learner.on_sensors(10, adc(0, 0, 0, 0))  # rule 3
        ev = [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE][0]
        assert (ev.rule, ev.sign) == (3, sign)


def test_every_feature_bit_switches_something_of_its_own() -> None:
    """Each bit of the image changes the runtime's switches, and no two bits the same way."""
    paper = features_of(0)
    seen = set()
    for f in FEATURES:
        # One way to meet each need ("a|b": the first), and what that needs in turn.
        needs = [need.split("|")[0] for need in f.needs]
        bits = f.mask | feature_bits(needs) | feature_bits(n.split("|")[0] for need in needs for n in BY_NAME[need].needs)
        without = bits & ~f.mask
        assert features_of(bits) != features_of(without), f.name
        seen.add(repr(features_of(bits)))
    assert len(seen) == len(FEATURES) and repr(paper) not in seen


def _examples(out: list[Message]) -> list[Event]:
    return [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE]


def test_analogy_acts_by_the_nearest_hypothesis_in_work_mode_only() -> None:
    s2_left = make_word(sensor_vector((False, True, False, False)), Action.L)  # "only sensor 2 sees: L"
    state = adc(0, 1, 1, 0)  # sensors 2 and 3 see: neither rule is embedded
    for variant, mode, source in ((on('forward', 'closed', 'ban', 'goal'), Mode.WORK, Source.RANDOM),
                                  (on('forward', 'closed', 'ban', 'goal', 'analogy'), Mode.LEARN_RL, Source.RANDOM),
                                  (on('forward', 'closed', 'ban', 'goal', 'analogy'), Mode.WORK, Source.HYPOTHESIS),
                                  (on('forward', 'closed', 'ban', 'goal', 'analogy', 'always'), Mode.LEARN_RL, Source.HYPOTHESIS)):
        learner, _ = make(variant)
        learner.kb.hypotheses(Sign.POS).append(s2_left)
        learner.kb.hypotheses(Sign.POS).append(make_word(0b01010101, Action.R))  # all four see: R
        learner.set_mode(mode, 0)
        d = learner.on_sensors(10, state)
        assert d.source == source, (variant, mode)
        if source == Source.HYPOTHESIS:
            assert d.action == Action.L  # one literal off "only sensor 2", two off "all four"
    learner, _ = make(on('forward', 'closed', 'ban', 'goal', 'analogy'))
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00000100, Action.R))  # "sensor 3 sees: R"
    learner.kb.hypotheses(Sign.NEG).append(make_word(0b10000000, Action.R))  # R is invalid where sensor 1 is dark
    learner.set_mode(Mode.WORK, 0)
    assert learner.on_sensors(10, adc(0, 0, 0, 0)).source == Source.RANDOM, "an invalid action is never taken"


def test_patient_holds_a_draw_through_off_target_states_until_the_target() -> None:
    for variant, rules in ((on('forward', 'closed', 'ban', 'goal'), [1]), (on('forward', 'closed', 'ban', 'goal', 'patient'), [2])):
        learner, out = make(variant, seed=3)
        first = learner.on_sensors(0, adc(0, 0, 0, 0))  # lost: a draw
        second = learner.on_sensors(10, adc(1, 0, 0, 0))  # sensor 1 sees: T = P2 still false
        learner.on_sensors(20, adc(1, 1, 0, 0))  # sensor 2 sees: T holds
        assert [e.rule for e in _examples(out)][:1] == rules, variant
        if variant == on('forward', 'closed', 'ban', 'goal', 'patient'):
            assert second.action == first.action and second.source == Source.RANDOM
            assert _examples(out)[0].word == make_word(sensor_vector((False,) * 4), first.action)


def test_patient_sends_home_when_the_timeout_runs_out_on_the_way() -> None:
    learner, out = make(on('forward', 'closed', 'ban', 'goal', 'patient'), timeout_ms=300)
    learner.on_sensors(0, adc(0, 0, 0, 0))
    for t in range(10, 300, 10):
        learner.on_sensors(t, adc(t // 10 % 2, 0, 0, 0))  # flickering off the target
    assert not any(isinstance(m, Home) for m in out)
    d = learner.on_sensors(300, adc(1, 0, 0, 0))
    assert d.source == Source.WAITING_HOME and any(isinstance(m, Home) for m in out)
    assert [(e.rule, e.sign) for e in _examples(out)] == [(5, Sign.NEG)]


def test_steady_judges_a_rules_move_off_the_target_as_patiently_as_a_draw() -> None:
    base = ('forward', 'closed', 'ban', 'goal', 'patient')
    lost = sensor_vector((False,) * 4)
    for variant, rules in ((on(*base), [1]), (on(*base, 'steady'), [2])):
        learner, out = make(variant)
        learner.kb.hypotheses(Sign.POS).append(make_word(lost, Action.L))  # "nothing seen: L"
        first = learner.on_sensors(0, adc(0, 0, 0, 0))
        second = learner.on_sensors(10, adc(1, 0, 0, 0))  # sensor 1 sees: T = P2 still false
        learner.on_sensors(20, adc(1, 1, 0, 0))  # sensor 2 sees: T holds
        assert first.source == Source.HYPOTHESIS and first.action == Action.L
        assert [e.rule for e in _examples(out)][:1] == rules, variant
        if rules == [2]:
            # The rule's move is held on the way, and it is still the rule that drives.
            assert (second.action, second.source) == (Action.L, Source.HYPOTHESIS)
            assert _examples(out)[0].word == make_word(lost, Action.L) and _examples(out)[0].sign == Sign.POS


def test_brief_ends_a_patient_hold_at_half_the_timeout() -> None:
    base = ('forward', 'closed', 'ban', 'goal', 'patient')
    for variant, home_at in ((on(*base), 400), (on(*base, 'brief'), 200)):
        learner, out = make(variant, timeout_ms=400)
        learner.on_sensors(0, adc(0, 0, 0, 0))  # lost: a draw
        homed = None
        for t in range(10, 500, 10):
            d = learner.on_sensors(t, adc(1 - t // 10 % 2, 0, 0, 0))  # on the way, off the target
            if d.source == Source.WAITING_HOME:
                homed = t
                break
        assert homed == home_at, variant
        assert [(e.rule, e.sign) for e in _examples(out)] == [(5, Sign.NEG)]
    # A way that reaches the target within half the timeout is good under brief too.
    learner, out = make(on(*base, 'brief'), timeout_ms=400)
    learner.on_sensors(0, adc(0, 0, 0, 0))
    learner.on_sensors(100, adc(1, 0, 0, 0))
    learner.on_sensors(190, adc(1, 1, 0, 0))
    assert [(e.rule, e.sign) for e in _examples(out)] == [(2, Sign.POS)]


def test_ahead_draws_forward_first_among_the_untried_moves_on_the_target_only() -> None:
    on_target = sensor_vector((False, True, True, False))  # sensors 2 and 3: P2 holds
    off_target = sensor_vector((False, False, True, False))  # sensor 3 alone: P2 does not
    for variant in (on('forward', 'untried'), on('forward', 'untried', 'eager'), on('forward', 'untried', 'ahead')):
        firsts = {learner.draw(on_target) for learner, _ in (make(variant, seed=seed) for seed in range(1, 60))}
        assert (firsts == {Action.F}) == bool(variant & BY_NAME['ahead'].mask), variant
    firsts = {learner.draw(off_target) for learner, _ in (make(on('forward', 'untried', 'ahead'), seed=seed)
                                                         for seed in range(1, 60))}
    assert firsts == {Action.F, Action.L, Action.R}
    # Once F has an example in the state, the other untried moves are drawn as before.
    learner, _ = make(on('forward', 'untried', 'ahead'), seed=5)
    learner.kb.examples(Sign.NEG).append(make_word(on_target, Action.F))
    assert learner.draw(on_target) in (Action.L, Action.R)


def test_approach_drives_forward_from_home_to_the_line_learning_nothing() -> None:
    learner, out = make(on('forward', 'retreat', 'closed', 'ban', 'goal', 'approach'), timeout_ms=300)
    for t in range(0, 200, 10):
        d = learner.on_sensors(t, adc(0, 0, 0, 0))  # lost, on the way from home
        assert (d.action, d.source) == (Action.F, Source.RANDOM)
    learner.on_sensors(200, adc(1, 0, 0, 0))  # the line: learning starts here
    assert not _examples(out) and not any(isinstance(m, Home) for m in out)
    for t in range(210, 800, 10):  # lost again, on the track: draws are judged, rule 5 sends home
        learner.on_sensors(t, adc(0, 0, 0, 0))
    assert any(isinstance(m, Home) for m in out)
    learner.homed()
    assert learner.on_sensors(900, adc(0, 0, 0, 0)).action == Action.F, "each way from home is an approach"
    # Without the switch, the first lost state is a draw and is judged.
    learner, out = make(on('forward', 'retreat', 'closed', 'ban', 'goal'), timeout_ms=300, seed=5)
    for t in range(0, 400, 10):
        learner.on_sensors(t, adc(0, 0, 0, 0))
    assert [e.rule for e in _examples(out)] == [5]


def test_approach_gives_up_at_the_timeout_when_forward_finds_no_line() -> None:
    learner, out = make(on('forward', 'retreat', 'closed', 'ban', 'goal', 'approach'), timeout_ms=300, seed=7)
    sources = [learner.on_sensors(t, adc(0, 0, 0, 0)).source for t in range(0, 1000, 10)]
    assert Source.WAITING_HOME in sources, "after the approach, learning draws and rule 5 applies"


def test_analogy_ignores_negative_knowledge_that_rules_out_every_move() -> None:
    learner, _ = make(on('forward', 'closed', 'ban', 'goal', 'analogy'))
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00000100, Action.R))  # "sensor 3 sees: R"
    for action in (Action.F, Action.L, Action.R):  # where sensor 1 is dark, every forward move failed
        learner.kb.hypotheses(Sign.NEG).append(make_word(0b10000000, action))
    learner.set_mode(Mode.WORK, 0)
    d = learner.on_sensors(10, adc(0, 0, 0, 0))
    assert (d.action, d.source) == (Action.R, Source.HYPOTHESIS)


def test_analogy_answers_afresh_whenever_a_base_changes() -> None:
    learner, _ = make(on('forward', 'closed', 'ban', 'goal', 'analogy'))
    learner.set_mode(Mode.WORK, 0)
    pos, neg = learner.kb.hypotheses(Sign.POS), learner.kb.hypotheses(Sign.NEG)
    pos.append(make_word(0b01010101, Action.L))  # all four see: L (four literals off the lost state)
    state = adc(0, 0, 0, 0)
    assert learner.on_sensors(10, state).action == Action.L
    pos.append(make_word(0b00000001, Action.R))  # sensor 4 sees: R (one literal off)
    assert learner.on_sensors(20, state).action == Action.R
    neg.append(make_word(0b00000010, Action.R))  # R is invalid where sensor 4 is dark
    assert learner.on_sensors(30, state).action == Action.L
    neg.clear()
    assert learner.on_sensors(40, state).action == Action.R
    pos.remove_at(1)
    assert learner.on_sensors(50, state).action == Action.L



def test_the_answer_follows_the_mode_and_the_rules_in_the_same_state() -> None:
    # The knowledge base's last answer is kept while the state, the mode and the tables
    # stay: each of the three changing must give a fresh answer.
    learner, _ = make(on('forward', 'closed', 'ban', 'goal', 'analogy'))
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00000001, Action.R))  # sensor 4 sees: R
    state = adc(0, 1, 0, 0)  # sensor 2 sees: no rule embedded, R the nearest
    learner.set_mode(Mode.WORK, 0)
    assert (learner.on_sensors(10, state).source, learner.answer(sensor_vector((False, True, False, False)))) == (
        Source.HYPOTHESIS, (Action.R, False))
    learner.set_mode(Mode.LEARN_RL, 20)  # while learning, analogy infers nothing
    assert learner.answer(sensor_vector((False, True, False, False))) == (0, False)
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00010000, Action.L))  # sensor 2 sees: L
    assert learner.answer(sensor_vector((False, True, False, False))) == (Action.L, True)
    learner.set_mode(Mode.WORK, 30)
    assert learner.on_sensors(40, state).action == Action.L


def test_a_random_conflict_policy_draws_on_every_tick() -> None:
    learner, _ = make(on('forward'), conflict=ConflictPolicy.RANDOM)
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00010000, Action.L))  # sensor 2 sees: L
    learner.kb.hypotheses(Sign.POS).append(make_word(0b00000100, Action.R))  # sensor 3 sees: R
    learner.set_mode(Mode.WORK, 0)
    actions = {learner.on_sensors(10 * i, adc(0, 1, 1, 0)).action for i in range(1, 41)}
    assert actions == {Action.L, Action.R}  # one answer kept would drive one move only

RECOVER = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover')


def test_recover_turns_to_the_side_where_the_line_was_last_seen_learning_nothing() -> None:
    learner, out = make(RECOVER, timeout_ms=300)
    learner.set_mode(Mode.WORK, 0)
    for sees, side in (((1, 0, 0, 0), Action.L), ((0, 0, 0, 1), Action.R), ((0, 1, 0, 0), Action.L),
                       ((0, 0, 1, 0), Action.R), ((1, 1, 1, 1), Action.R), ((1, 0, 0, 1), Action.R)):
        learner.on_sensors(10, adc(*sees))
        unknown = learner.unknown_states
        for t in range(20, 2000, 10):  # work mode: lost for any time, the turn goes on
            d = learner.on_sensors(t, adc(0, 0, 0, 0))
            assert (d.action, d.source) == (side, Source.RANDOM), sees
        assert learner.unknown_states == unknown, "the lost state is not a state to learn"
        learner.set_mode(Mode.WORK, 0)
    # An outer sensor outranks an inner one: the line is further out that way.
    learner.on_sensors(10, adc(0, 1, 0, 1))
    assert learner.on_sensors(20, adc(0, 0, 0, 0)).action == Action.R
    assert not _examples(out)


def test_recover_sends_home_only_while_learning_and_only_at_the_timeout() -> None:
    learner, out = make(RECOVER, timeout_ms=300)
    learner.on_sensors(0, adc(0, 1, 0, 0))  # the line: the approach is over, a draw is held
    sources = [learner.on_sensors(t, adc(0, 0, 0, 0)).source for t in range(10, 300, 10)]
    assert Source.WAITING_HOME not in sources and not any(isinstance(m, Home) for m in out)
    assert learner.on_sensors(320, adc(0, 0, 0, 0)).source == Source.WAITING_HOME
    assert sum(isinstance(m, Home) for m in out) == 1 and learner.homes == 1
    # What the held draw did (the line lost from sensor 2) is judged; the lost state is not.
    assert [(e.sign, e.word >> 4) for e in _examples(out)] == [(Sign.NEG, sensor_vector((False, True, False, False)))]
    learner.homed()
    assert learner.on_sensors(400, adc(0, 0, 0, 0)).action == Action.F, "from home: the approach again"
    # Without the switch the lost state is a draw like any other.
    learner, _ = make(on('forward', 'closed', 'strict', 'ban', 'goal', 'analogy'), timeout_ms=300)
    learner.on_sensors(0, adc(0, 0, 0, 0))
    assert learner.unknown_states == 1


def test_eager_tries_forward_first_on_the_target_only() -> None:
    eager = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'eager')
    seen, off = sensor_vector((False, True, False, False)), sensor_vector((False, False, True, False))
    on_draws, off_draws, plain = set(), set(), set()
    for seed in range(1, 100):
        learner, _ = make(eager, seed=seed, target="P2")
        on_draws.add(learner.draw(seen))
        off_draws.add(learner.draw(off))
        plain.add(make(RECOVER, seed=seed, target="P2")[0].draw(seen))
    assert on_draws == {Action.F} and len(off_draws) > 1 and len(plain) > 1
    learner, _ = make(eager, seed=3, target="P2")
    learner.kb.hypotheses(Sign.NEG).append(make_word(seen, Action.F))  # F lost the target here before
    assert learner.draw(seen) != Action.F


CASES = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases')
UNTRIED = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'untried')
NEG_CASES = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'negcases')


def test_cases_acts_by_the_nearest_positive_example_only_when_no_hypothesis_answers() -> None:
    state = adc(0, 1, 1, 0)
    for variant, expected in ((RECOVER, Source.RANDOM), (CASES, Source.HYPOTHESIS)):
        learner, _ = make(variant)
        learner.kb.examples(Sign.POS).append(make_word(sensor_vector((False, True, False, False)), Action.L))
        learner.set_mode(Mode.WORK, 0)
        d = learner.on_sensors(10, state)
        assert d.source == expected, variant
        if expected == Source.HYPOTHESIS:
            assert d.action == Action.L  # one literal off "only sensor 2 sees: L"
    learner, _ = make(CASES)
    learner.kb.examples(Sign.POS).append(make_word(sensor_vector((False, True, False, False)), Action.L))
    learner.kb.hypotheses(Sign.POS).append(make_word(0b01010101, Action.R))  # all four see: R (two off)
    learner.set_mode(Mode.WORK, 0)
    assert learner.on_sensors(10, state).action == Action.R, "a hypothesis, however far, goes before a case"


def test_untried_draws_a_move_never_tried_in_exactly_this_state_first() -> None:
    s = sensor_vector((False, True, False, False))
    for seed in range(1, 40):
        learner, _ = make(UNTRIED, seed=seed, target="P2")
        learner.kb.examples(Sign.POS).append(make_word(s, Action.F))
        learner.kb.examples(Sign.NEG).append(make_word(s, Action.L))
        learner.kb.examples(Sign.POS).append(make_word(sensor_vector((True, True, False, False)), Action.R))
        learner.kb.hypotheses(Sign.NEG).append(make_word(0b00010000, Action.R))  # R invalid where sensor 2 sees
        assert learner.draw(s) == Action.R, "the only move never tried here, though a (-)hypothesis bans it"
        learner.kb.examples(Sign.NEG).append(make_word(s, Action.R))
        assert learner.draw(s) in (Action.F, Action.L), "all tried: the paper's draw among the valid moves"
    learner, _ = make(UNTRIED, seed=5, target="P2")
    learner.kb.hypotheses(Sign.NEG).append(make_word(0b00010000, Action.R))
    learner.set_mode(Mode.WORK, 0)
    assert {learner.draw(s) for _ in range(30)} == {Action.F, Action.L}, "work mode learns nothing: no trying"


def test_neg_cases_makes_the_move_of_an_exact_negative_example_invalid() -> None:
    s = sensor_vector((True, False, False, False))
    near = sensor_vector((True, True, False, False))
    for variant, invalid in ((RECOVER, 0), (NEG_CASES, action_bit(Action.F))):
        learner, _ = make(variant)
        learner.kb.examples(Sign.NEG).append(make_word(s, Action.F))
        assert learner.invalid_bits(s) == invalid, variant
        assert learner.invalid_bits(near) == 0, "only in exactly that state"


def test_wide_side_reads_the_side_only_while_two_or_more_sensors_see() -> None:
    wide = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'wide')
    # A 90° corner to the right: sensors 2-4 cross the line, sensor 1 at its edge goes dark last.
    corner = ((0, 1, 1, 1), (1, 1, 1, 1), (1, 0, 0, 0))
    for variant, side in ((RECOVER, Action.L), (wide, Action.R)):
        learner, _ = make(variant)
        learner.set_mode(Mode.WORK, 0)
        for t, sees in enumerate(corner):
            learner.on_sensors(10 * t, adc(*sees))
        assert learner.on_sensors(100, adc(0, 0, 0, 0)).action == side, variant
    learner, _ = make(wide)
    learner.set_mode(Mode.WORK, 0)
    for t, sees in enumerate(((0, 1, 1, 0), (1, 1, 0, 0), (1, 0, 0, 0))):  # the line leaves on the left
        learner.on_sensors(10 * t, adc(*sees))
    assert learner.on_sensors(100, adc(0, 0, 0, 0)).action == Action.L


def test_crossing_reads_all_four_after_a_narrow_line_as_a_turn_to_the_other_side() -> None:
    wide = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'wide')
    crossing = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'wide', 'crossing')
    # The line runs under sensors 3-4, then a segment to the left crosses the whole row.
    left_turn = ((0, 0, 1, 1), (0, 0, 0, 1), (1, 1, 1, 1), (1, 1, 1, 1), (0, 1, 1, 0))
    # Sensors 2-4 already saw the segment to the right before sensor 1 touched its end.
    right_turn = ((0, 1, 1, 0), (0, 1, 1, 1), (1, 1, 1, 1), (0, 1, 1, 0))
    for variant, sides in ((wide, (Action.R, Action.R)), (crossing, (Action.L, Action.R))):
        for pattern, side in zip((left_turn, right_turn), sides):
            learner, _ = make(variant)
            learner.set_mode(Mode.WORK, 0)
            for t, sees in enumerate(pattern):
                learner.on_sensors(10 * t, adc(*sees))
            assert learner.on_sensors(100, adc(0, 0, 0, 0)).action == side, (variant, pattern)
    learner, _ = make(crossing)
    learner.set_mode(Mode.WORK, 0)
    for t, sees in enumerate(((0, 0, 1, 1), (0, 0, 0, 0), (1, 1, 1, 1))):  # found again after being lost
        learner.on_sensors(10 * t, adc(*sees))
    assert learner.on_sensors(100, adc(0, 0, 0, 0)).action == Action.R, "no narrow line just before: no turn"


def _side_after(variant: int, pattern: tuple[tuple[int, int, int, int], ...], step_ms: int = 10) -> Action:
    """The reflex turn of a robot in work mode that saw ``pattern``, one tick each, then nothing."""
    learner, _ = make(variant)
    learner.set_mode(Mode.WORK, 0)
    for t, sees in enumerate(pattern):
        learner.on_sensors(step_ms * t, adc(*sees))
    return learner.on_sensors(step_ms * len(pattern), adc(0, 0, 0, 0)).action


CROSSING = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'wide', 'crossing')
HOLD = on('forward', 'closed', 'strict', 'ban', 'goal', 'approach', 'analogy', 'recover', 'cases', 'untried', 'wide', 'crossing', 'hold')


def test_crossing_hold_keeps_the_side_while_the_row_turns_off_the_segment() -> None:
    # The line under sensors 3-4 (side R), a segment to the left across the row; a rule turns
    # the robot right, so the segment leaves sensor 1 first and sensors 3-4 last.
    leaving = ((0, 0, 1, 1), (0, 0, 0, 1), (1, 1, 1, 1), (1, 1, 1, 1), (0, 1, 1, 1), (0, 0, 1, 1))
    assert _side_after(CROSSING, leaving) == Action.R  # sensor 4, outermost, set the side back
    assert _side_after(HOLD, leaving) == Action.L
    # A narrow line on the held side ends the hold: what is seen after it counts again.
    found = ((0, 0, 1, 1), (0, 0, 0, 1), (1, 1, 1, 1), (1, 1, 0, 0), (0, 0, 1, 1))
    assert _side_after(HOLD, found) == Action.R
    assert _side_after(HOLD, found[:4]) == Action.L


def test_crossing_hold_turns_to_the_side_the_line_grew_on() -> None:
    # The row tilted onto a segment to the left: sensors 2-3 came on before sensor 1.
    left = ((0, 0, 1, 1), (0, 0, 0, 1), (0, 1, 1, 1), (1, 1, 1, 1), (0, 1, 1, 0))
    assert _side_after(CROSSING, left) == Action.R  # three sensors are not "at most two"
    assert _side_after(HOLD, left) == Action.L
    # Centred on the line (side L from before), the segment to the right reached sensor 4 first.
    right = ((1, 1, 0, 0), (0, 1, 1, 0), (0, 1, 1, 1), (1, 1, 1, 1), (0, 1, 1, 0))
    assert _side_after(HOLD, right) == Action.R


def test_crossing_hold_remembers_the_line_through_a_short_loss_only() -> None:
    # One tick without the line between sensor 4 alone and all four: the loss lasts one step.
    flicker = ((0, 0, 1, 1), (0, 0, 0, 1), (0, 0, 0, 0), (1, 1, 1, 1), (0, 1, 1, 0))
    assert _side_after(CROSSING, flicker) == Action.R  # lost just before: no turn
    assert _side_after(HOLD, flicker, step_ms=10) == Action.L
    assert _side_after(HOLD, flicker, step_ms=CROSSING_GAP_MS + 10) == Action.R  # a new line


def test_revise_keeps_only_the_latest_verdict_of_a_move_in_a_state() -> None:
    a = make_word(sensor_vector((False, True, False, False)), Action.L)
    b = make_word(sensor_vector((True, True, False, False)), Action.L)
    for revise in (False, True):
        kb = KnowledgeBase((16, 16, 16, 16), ban=True, revise=revise)
        revised: list[tuple[int, int]] = []
        kb.on_revise = lambda sign, word: revised.append((sign, word))
        kb.add_example(Sign.POS, a)
        kb.add_example(Sign.POS, b)
        kb.add_example(Sign.NEG, a)  # a later outcome of the same move in the same state
        assert (a in kb.examples(Sign.POS)) == (not revise), revise
        assert a in kb.examples(Sign.NEG) and b in kb.examples(Sign.POS)
        assert not kb.hypotheses(Sign.POS), "the ban retracts what the old verdict made, either way"
        kb.add_example(Sign.POS, a)  # and good again
        assert (a in kb.examples(Sign.NEG)) == (not revise), revise
        # Revised, the hypothesis of a and b forms again: no (-)example contradicts it now.
        assert (kb.hypotheses(Sign.POS).words() == [a & b]) == revise, revise
        # Each removal is reported (EVENT REVISED), so a host counting events counts the tables.
        assert revised == ([(Sign.POS, a), (Sign.NEG, a)] if revise else []), revise
    learner, _ = make(on('forward', 'ban', 'revise'))
    assert learner.kb.revise and not make(on('forward', 'ban'))[0].kb.revise


def test_astern_draws_backward_first_when_lost_after_the_line_was_seen() -> None:
    base = ('forward', 'retreat', 'untried', 'sighted')
    lost = adc(0, 0, 0, 0)
    for variant in (on(*base), on(*base, 'astern')):
        firsts = set()
        for seed in range(1, 60):
            learner, _ = make(variant, seed=seed, timeout_ms=300)
            learner.on_sensors(0, adc(0, 1, 0, 0))  # the line in sight: drawn there, held
            firsts.add(learner.on_sensors(10, lost).action)  # S changed: judged, then lost
        assert (firsts == {Action.B}) == bool(variant & BY_NAME['astern'].mask), variant
    # From home (the line not seen yet) the lost state draws as untried draws.
    firsts = {make(on(*base, 'astern'), seed=seed)[0].on_sensors(0, lost).action for seed in range(1, 60)}
    assert firsts == {Action.F, Action.B, Action.L, Action.R}
    # Once B has an example there, the other untried moves come as before.
    learner, _ = make(on(*base, 'astern'), seed=5)
    learner.on_sensors(0, adc(0, 1, 0, 0))
    s = sensor_vector((False,) * 4) | learner._memory()
    learner.kb.examples(Sign.NEG).append(make_word(s, Action.B))
    learner._clear_hold()
    assert learner.on_sensors(10, lost).action in (Action.F, Action.L, Action.R)



def test_central_puts_forward_first_only_while_an_inner_sensor_sees() -> None:
    soft = "P1 OR P2 OR P3 OR P4"
    inner = sensor_vector((False, False, True, True))  # sensors 3 and 4: on the target
    edge = sensor_vector((False, False, False, True))  # sensor 4 alone: on the target too
    base = ('forward', 'untried', 'ahead')
    for variant in (on(*base), on(*base, 'central')):
        at_edge = {make(variant, seed=seed, target=soft)[0].draw(edge) for seed in range(1, 60)}
        inside = {make(variant, seed=seed, target=soft)[0].draw(inner) for seed in range(1, 60)}
        assert inside == {Action.F}, variant
        central = bool(variant & BY_NAME['central'].mask)
        assert at_edge == ({Action.F, Action.L, Action.R} if central else {Action.F}), variant


def test_settle_judges_the_move_before_a_one_tick_state_by_the_state_after_it() -> None:
    # The far edge of a corner: "sensors 1 and 2", then "sensor 2 alone" for one tick, then
    # nothing.  P2 holds in the first two, so only the move that lost sensor 2 is bad.
    both, alone, lost = adc(1, 1, 0, 0), adc(0, 1, 0, 0), adc(0, 0, 0, 0)
    for variant in (on('forward', 'strict'), on('forward', 'strict', 'settle')):
        settle = bool(variant & BY_NAME['settle'].mask)
        learner, _ = make(variant, seed=3)
        into = learner.on_sensors(0, both).action  # drawn in "sensors 1 and 2", held
        there = learner.on_sensors(10, alone).action  # one tick of "sensor 2 alone"
        learner.on_sensors(20, lost)
        pos, neg = learner.kb.examples(Sign.POS), learner.kb.examples(Sign.NEG)
        w_into = make_word(sensor_vector((True, True, False, False)), into)
        w_there = make_word(sensor_vector((False, True, False, False)), there)
        if settle:
            # Judged by where it led: the line lost (rule 3, strict); the passage's move is not judged.
            assert w_into in neg and w_into not in pos, variant
            assert w_there not in neg and w_there not in pos, variant
        else:
            assert w_into in pos and w_there in neg, variant
    # A state that lasts two ticks is an outcome as before: the move into it is judged by it.
    learner, _ = make(on('forward', 'strict', 'settle'), seed=3)
    into = learner.on_sensors(0, both).action
    there = learner.on_sensors(10, alone).action
    learner.on_sensors(20, alone)
    learner.on_sensors(30, lost)
    learner.on_sensors(40, lost)  # the verdict of the move in "sensor 2 alone" waits a tick
    assert make_word(sensor_vector((True, True, False, False)), into) in learner.kb.examples(Sign.POS)
    assert make_word(sensor_vector((False, True, False, False)), there) in learner.kb.examples(Sign.NEG)


def test_spent_draws_every_move_where_each_was_judged_bad() -> None:
    # Sensors 1 and 2 at a corner's vertex: F, L and R each a (-)example there, L and R
    # also ruled out by (-)hypotheses. Without spent F, the one move no hypothesis rules
    # out, is drawn every time; with it all three are.
    s = sensor_vector((True, True, False, False))
    bases = on('forward', 'untried')

    def firsts(variant: int) -> set[int]:
        drawn = set()
        for seed in range(1, 60):
            learner, _ = make(variant, seed=seed, target="P2")
            for move in (Action.F, Action.L, Action.R):
                learner.kb.examples(Sign.NEG).append(make_word(s, move))
            learner.kb.hypotheses(Sign.NEG).append(make_word(0b00010000, Action.L))
            learner.kb.hypotheses(Sign.NEG).append(make_word(0b00010000, Action.R))
            drawn.add(learner.draw(s))
        return drawn

    assert firsts(bases) == {Action.F}
    assert firsts(bases | on('spent')) == {Action.F, Action.L, Action.R}
    # While the move no hypothesis rules out has no (-)example there, it is still the
    # only one drawn, spent or not.
    learner, _ = make(bases | on('spent'), seed=3, target="P2")
    for move in (Action.L, Action.R):
        learner.kb.examples(Sign.NEG).append(make_word(s, move))
        learner.kb.hypotheses(Sign.NEG).append(make_word(0b00010000, move))
    learner.kb.examples(Sign.POS).append(make_word(s, Action.F))
    assert {learner.draw(s) for _ in range(30)} == {Action.F}


def test_toward_turns_toward_a_lone_outer_sensor_first_on_the_target_only() -> None:
    soft = "P1 OR P2 OR P3 OR P4"
    variant = on('forward', 'untried', 'ahead', 'toward')
    for sees, turn in (((True, False, False, False), Action.L), ((False, False, False, True), Action.R)):
        s = sensor_vector(sees)
        assert {make(variant, seed=seed, target=soft)[0].draw(s) for seed in range(1, 40)} == {turn}
        without = {make(on('forward', 'untried', 'ahead'), seed=seed, target=soft)[0].draw(s) for seed in range(1, 40)}
        assert without == {Action.F}, "ahead's F first without toward"
        # Off the target (P2 with sensor 1 or 4 alone) the untried moves are drawn as before.
        learner, _ = make(variant, seed=7, target="P2")
        assert {learner.draw(s) for _ in range(40)} == {Action.F, Action.L, Action.R}
        # Once the turn has a verdict there, ahead's F comes next.
        learner, _ = make(variant, seed=2, target=soft)
        learner.kb.examples(Sign.NEG).append(make_word(s, turn))
        assert learner.draw(s) == Action.F
    # Two sensors, or an inner one alone: F first, as ahead has it.
    for sees in ((True, True, False, False), (False, True, False, False)):
        assert {make(variant, seed=seed, target=soft)[0].draw(sensor_vector(sees)) for seed in range(1, 40)} == {Action.F}


def test_fleeting_leaves_a_rules_move_unjudged_that_ended_within_a_few_ticks_on_a_wide_line() -> None:
    # A rule "sensor 2 sees: F" drives; the line is then lost.  Under a target any sensor
    # meets, that is rule 3, a (-)example with strict, unless the move ended too soon to
    # have lost a line that two sensors saw.
    soft = "P1 OR P2 OR P3 OR P4"
    lost = adc(0, 0, 0, 0)

    def verdicts(variant: int, sees: tuple[int, int, int, int], lost_at: int, rule: bool = True) -> list[int]:
        learner, out = make(variant, seed=5, target=soft)
        if rule:
            learner.kb.hypotheses(Sign.POS).append(make_word(0b00010000, Action.F))
        t = 0
        while t < lost_at:
            move = learner.on_sensors(t, adc(*sees)).action
            t += 10
        learner.on_sensors(t, lost)
        word = make_word(sensor_vector(tuple(bool(x) for x in sees)), move)  # type: ignore[arg-type]
        return [e.sign for e in _examples(out) if e.word == word]

    base = on('forward', 'closed', 'strict')
    fleeting = base | on('fleeting')
    wide, alone = (0, 1, 1, 0), (0, 1, 0, 0)
    soon = FLEETING_MS - 30
    assert verdicts(base, wide, soon) == [Sign.NEG]
    assert verdicts(fleeting, wide, soon) == []
    # Held long enough, with one sensor only on the line, or drawn: judged as before.
    assert verdicts(fleeting, wide, FLEETING_MS + 10) == [Sign.NEG]
    assert verdicts(fleeting, alone, soon) == [Sign.NEG]
    assert verdicts(fleeting, wide, soon, rule=False) == [Sign.NEG]


def test_away_judges_a_pivot_that_lost_the_line_it_turned_away_from_at_the_loss() -> None:
    # Under P4 a rule pivots in a state off the target, the line is lost, and then it is
    # met again at the row's right end, on the target.  Held patiently that is rule 2, a
    # (+)example; a pivot away from a line seen on one half only met it again turned
    # round, so with away it is judged at the loss: rule 1, a (-)example.
    lost, found = (0, 0, 0, 0), (0, 0, 1, 1)

    def verdicts(variant: int, sees: tuple[int, int, int, int], move: int) -> list[tuple[int, int]]:
        learner, out = make(variant, seed=5, target="P4")
        s = sensor_vector(tuple(bool(x) for x in sees))  # type: ignore[arg-type]
        learner.kb.hypotheses(Sign.POS).append(make_word(s, move))
        t = 0
        for frame in (sees,) * 3 + (lost,) * 20 + (found,) * 2:
            learner.on_sensors(t, adc(*frame))
            t += 10
        return [(e.sign, e.rule) for e in _examples(out) if e.word == make_word(s, move)]

    base = on('forward', 'closed', 'strict', 'patient', 'steady')
    away = base | on('away')
    for sees, move in (((1, 0, 0, 0), Action.R), ((1, 1, 0, 0), Action.R), ((0, 1, 0, 0), Action.R)):
        assert verdicts(base, sees, move) == [(Sign.POS, 2)]
        assert verdicts(away, sees, move) == [(Sign.NEG, 1)]
    # Toward the line's half, with the line on both halves, or not a pivot: held as before.
    for sees, move in (((1, 0, 0, 0), Action.L), ((0, 1, 1, 0), Action.R), ((0, 1, 1, 0), Action.L),
                       ((1, 1, 0, 0), Action.F)):
        assert verdicts(away, sees, move) == [(Sign.POS, 2)], (sees, move)


def _verdicts_of_a_rules_move(variant: int, target: str, before: tuple[int, int, int, int],
                              after: tuple[int, int, int, int], move: int) -> list[tuple[int, int]]:
    """The (sign, rule) of each example of a (+)hypothesis's ``move`` in state ``before``,
    held for three ticks there and three in ``after``."""
    learner, out = make(variant, seed=5, target=target)
    s = sensor_vector(tuple(bool(x) for x in before))  # type: ignore[arg-type]
    learner.kb.hypotheses(Sign.POS).append(make_word(s, move))
    for t, frame in enumerate((before,) * 3 + (after,) * 3):
        learner.on_sensors(10 * t, adc(*frame))
    return [(e.sign, e.rule) for e in _examples(out) if e.word == make_word(s, move)]


LOST = (0, 0, 0, 0)


def test_inward_calls_a_pivot_that_leaves_the_target_with_the_line_on_its_own_side_good() -> None:
    # Under P2 a rule pivots in "sensors 1 and 2" (on the target), and the next state is
    # off it.  With strict that is rule 3, a (-)example.  With inward, a pivot that left
    # the line on the half it turns to only met a line turning that way: a (+)example.
    def verdicts(variant: int, after: tuple[int, int, int, int], move: int) -> list[tuple[int, int]]:
        return _verdicts_of_a_rules_move(variant, "P2", (1, 1, 0, 0), after, move)

    strict = on('forward', 'closed', 'strict')
    inward = strict | on('inward')
    for after, move in (((1, 0, 0, 0), Action.L), ((0, 0, 1, 1), Action.R), ((0, 0, 0, 1), Action.R)):
        assert verdicts(strict, after, move) == [(Sign.NEG, 3)], (after, move)
        assert verdicts(inward, after, move) == [(Sign.POS, 3)], (after, move)
    # The line on the other half, on both, lost, or no pivot: rule 3 as strict has it.
    for after, move in (((1, 0, 0, 0), Action.R), ((1, 0, 0, 1), Action.L), (LOST, Action.L),
                        ((1, 0, 0, 0), Action.F)):
        assert verdicts(inward, after, move) == [(Sign.NEG, 3)], (after, move)
    # Without strict, rule 3 is a (+)example anyway: inward needs strict.
    assert verdicts(on('forward', 'closed'), (1, 0, 0, 0), Action.R) == [(Sign.POS, 3)]


def test_chase_calls_a_pivot_that_loses_the_line_from_its_own_side_good() -> None:
    # Under the soft target a rule pivots in a state on the target and the line is lost.
    # With strict that is rule 3, a (-)example.  With chase, a pivot that began with the
    # line on the half it turns to only (a straight would have brought it into sight) lost
    # it past that edge, at a corner's vertex: a (+)example.
    def verdicts(variant: int, before: tuple[int, int, int, int], move: int) -> list[tuple[int, int]]:
        return _verdicts_of_a_rules_move(variant, "P1 OR P2 OR P3 OR P4", before, LOST, move)

    strict = on('forward', 'closed', 'strict')
    chase = strict | on('chase')
    for before, move in (((1, 0, 0, 0), Action.L), ((1, 1, 0, 0), Action.L), ((0, 0, 0, 1), Action.R),
                         ((0, 0, 1, 1), Action.R)):
        assert verdicts(strict, before, move) == [(Sign.NEG, 3)], (before, move)
        assert verdicts(chase, before, move) == [(Sign.POS, 3)], (before, move)
    # The line on the other half or on both before, or no pivot: rule 3 as strict has it.
    for before, move in (((1, 0, 0, 0), Action.R), ((0, 1, 1, 0), Action.L), ((1, 1, 0, 0), Action.F)):
        assert verdicts(chase, before, move) == [(Sign.NEG, 3)], (before, move)
    # chase judges only the loss; a pivot that keeps the line in sight is inward's.
    assert _verdicts_of_a_rules_move(chase, "P2", (1, 1, 0, 0), (1, 0, 0, 0), Action.L) == [(Sign.NEG, 3)]


def test_vertex_calls_a_pivot_that_loses_the_line_from_a_corners_vertex_good() -> None:
    # Under P2 a rule pivots where three sensors see the line (a segment across the row,
    # a corner's vertex) and the line is lost.  With strict, and with chase (the line was
    # on both halves), that is rule 3, a (-)example.  With vertex, a pivot toward the half
    # with two of the three is following the segment that goes on: a (+)example.
    def verdicts(variant: int, before: tuple[int, int, int, int], move: int) -> list[tuple[int, int]]:
        return _verdicts_of_a_rules_move(variant, "P2", before, LOST, move)

    chase = on('forward', 'closed', 'strict', 'chase')
    vertex = on('forward', 'closed', 'strict', 'vertex')
    for before, move in (((0, 1, 1, 1), Action.R), ((1, 1, 1, 0), Action.L)):
        assert verdicts(chase, before, move) == [(Sign.NEG, 3)], (before, move)
        assert verdicts(vertex, before, move) == [(Sign.POS, 3)], (before, move)
    # Toward the half with one of the three, all four seeing, two sensors, no pivot, or
    # the line on one half only (chase's, not vertex's): rule 3 as strict has it.
    for before, move in (((0, 1, 1, 1), Action.L), ((1, 1, 1, 0), Action.R), ((1, 1, 1, 1), Action.L),
                         ((1, 1, 1, 1), Action.R), ((0, 1, 1, 0), Action.R), ((0, 1, 1, 1), Action.F),
                         ((1, 1, 0, 0), Action.L)):
        assert verdicts(vertex, before, move) == [(Sign.NEG, 3)], (before, move)
    # A pivot from the vertex that keeps the line in sight is judged as before (rule 3 here).
    assert _verdicts_of_a_rules_move(vertex, "P2", (0, 1, 1, 1), (0, 0, 1, 1), Action.L) == [(Sign.NEG, 3)]


def test_seek_turns_toward_a_line_on_one_half_first_off_the_target_only() -> None:
    # Under P2 (sensor 2 sees) a state with the line under sensors of one half only and
    # not sensor 2 is off the target; seek draws the pivot toward that half first.
    variant = on('forward', 'untried', 'seek')
    for sees, turn in (((True, False, False, False), Action.L), ((False, False, True, False), Action.R),
                       ((False, False, False, True), Action.R), ((False, False, True, True), Action.R)):
        s = sensor_vector(sees)
        assert {make(variant, seed=seed, target="P2")[0].draw(s) for seed in range(1, 40)} == {turn}, sees
        learner, _ = make(on('forward', 'untried'), seed=7, target="P2")
        assert {learner.draw(s) for _ in range(40)} == {Action.F, Action.L, Action.R}, "untried's draw without seek"
        # Once the turn has a verdict there, the other untried moves are drawn as before.
        learner, _ = make(variant, seed=2, target="P2")
        learner.kb.examples(Sign.NEG).append(make_word(s, turn))
        assert {learner.draw(s) for _ in range(40)} == {Action.F, Action.L, Action.R} - {turn}
    # The line on both halves, or the state on the target: untried's draw, as before.
    for sees, target in (((True, False, False, True), "P2"), ((False, False, True, True), "P3")):
        learner, _ = make(variant, seed=7, target=target)
        assert {learner.draw(sensor_vector(sees)) for _ in range(40)} == {Action.F, Action.L, Action.R}, sees


def test_blind_lets_only_the_lost_states_rules_decide_there() -> None:
    lost = sensor_vector((False,) * 4)
    sighted, unsighted = memory_pair(1, True), memory_pair(1, False)
    # "lost before the line was seen: F" (the way from home) and "sensor 1 sees: F" make
    # the hypothesis "sensors 2, 3 and 4 dark: F", embedded in the lost state.
    words = (make_word(lost | unsighted, Action.F), make_word(sensor_vector((True, False, False, False)) | sighted,
                                                              Action.F))
    for blind, answer in ((False, Action.F), (True, 0)):
        learner, _ = make(on('sighted', *(('blind',) if blind else ())))
        for w in words:
            learner.kb.add_example(Sign.POS, w)
        assert learner.decide(lost | sighted) == answer, blind
        # Where a sensor sees the line, the general rule decides with the switch too.
        assert learner.decide(sensor_vector((True, False, False, False)) | unsighted) == Action.F
    # A rule of the lost state itself ("lost, seen or not: B") decides with the switch.
    learner, _ = make(on('sighted', 'blind'))
    for w in words + (make_word(lost | sighted, Action.B), make_word(lost | unsighted, Action.B)):
        learner.kb.add_example(Sign.POS, w)
    assert learner.decide(lost | sighted) == Action.B


def _good_after_a_patient_pivot(variant: int, path: tuple[tuple[int, int, int, int], ...]) -> set[int]:
    """The (+)examples stored (rule 2) after a draw held along ``path`` under P2, the
    first state drawn in (seek: the pivot toward the line's half) and the last on the target."""
    learner, out = make(variant, target="P2")
    for i, sees in enumerate(path + (path[-1],)):  # one tick more: settle judges a tick late
        learner.on_sensors(10 * i, adc(*sees))
    assert {e.rule for e in _examples(out)} == {2}
    return {e.word for e in _examples(out) if e.sign == Sign.POS}


#: R drawn in "sensors 3 and 4", held through "sensor 4 alone", the lost state and
#: "sensor 3 alone" (all off P2) to "sensors 2 and 3", on the target.
_PIVOT_RIGHT = ((0, 0, 1, 1), (0, 0, 0, 1), (0, 0, 0, 0), (0, 0, 1, 0), (0, 1, 1, 0))


def test_passed_makes_a_pivot_good_in_the_states_it_passed_on_its_half() -> None:
    r = lambda *sees: make_word(sensor_vector(sees), Action.R)  # noqa: E731
    l = lambda *sees: make_word(sensor_vector(sees), Action.L)  # noqa: E731
    # The states with the line on the right half only share the verdict; the lost state
    # says nothing of a half.
    right = _PIVOT_RIGHT
    for settle in ((), ('settle',)):
        base = ('forward', 'patient', 'untried', 'seek', *settle)
        assert _good_after_a_patient_pivot(on(*base), right) == {r(0, 0, 1, 1)}, settle
        assert _good_after_a_patient_pivot(on(*base, 'passed'), right) == {
            r(0, 0, 1, 1), r(0, 0, 0, 1), r(0, 0, 1, 0)}, settle
    # L drawn in "sensor 1 alone" that passes "sensor 4 alone" (the half it turns from)
    # and "sensor 1 alone" again: nothing shares its verdict.
    left = ((1, 0, 0, 0), (0, 0, 0, 1), (1, 0, 0, 0), (1, 1, 0, 0))
    assert _good_after_a_patient_pivot(on('forward', 'patient', 'untried', 'seek', 'passed'), left) == {l(1, 0, 0, 0)}
    # A hold that times out on its way shares nothing: rule 5 judges the state it began in.
    learner, out = make(on('forward', 'patient', 'untried', 'seek', 'passed'), target="P2", timeout_ms=100)
    for i, sees in enumerate(((0, 0, 1, 1),) + ((0, 0, 0, 1),) * 12):
        learner.on_sensors(10 * i, adc(*sees))
    assert [(e.rule, e.sign, e.word) for e in _examples(out)] == [(5, Sign.NEG, r(0, 0, 1, 1))]


def test_grounded_shares_the_passed_states_verdict_only_once_the_lost_state_has_a_way_back() -> None:
    seen = memory_pair(1, True)  # sighted is the only memory pair: the line was seen
    word = lambda action, *sees: make_word(sensor_vector(sees) | seen, action)  # noqa: E731
    way_back = word(Action.B, 0, 0, 0, 0)
    right = _PIVOT_RIGHT
    shared = {word(Action.R, 0, 0, 1, 1), word(Action.R, 0, 0, 0, 1), word(Action.R, 0, 0, 1, 0)}
    base = ('forward', 'retreat', 'sighted', 'patient', 'untried', 'seek', 'settle', 'passed')
    for features, known, stored in (
            (base, (), shared),  # passed alone shares the verdict at once
            ((*base, 'grounded'), (), {word(Action.R, 0, 0, 1, 1)}),  # no way back learned yet
            ((*base, 'grounded'), (way_back,), shared | {way_back}),
            # A way back from the lost state before the line was seen is not one after it.
            ((*base, 'grounded'), (make_word(sensor_vector((0, 0, 0, 0)) | memory_pair(1, False), Action.F),),
             {word(Action.R, 0, 0, 1, 1), make_word(sensor_vector((0, 0, 0, 0)) | memory_pair(1, False), Action.F)})):
        learner, out = make(on(*features), target="P2")
        for w in known:
            learner.kb.add_example(Sign.POS, w)
        for i, sees in enumerate(right + (right[-1],)):  # one tick more: settle judges a tick late
            learner.on_sensors(10 * i, adc(*sees))
        assert set(learner.kb.examples(Sign.POS)) == stored, features


def _drawn_after(features: int, target: str, before: tuple[int, int, int, int], move: int,
                 after: tuple[int, int, int, int], seed: int = 1, tried: int = 0) -> tuple[int, int]:
    """The move and source of the tick in ``after``, unknown, right after a rule (an exact
    (+)example) drove ``move`` in ``before``; ``tried``: a move with a (-)example in ``after``."""
    learner, _ = make(features, seed=seed, target=target)
    learner.kb.add_example(Sign.POS, make_word(sensor_vector(before), move))
    if tried:
        learner.kb.add_example(Sign.NEG, make_word(sensor_vector(after), tried))
    assert learner.on_sensors(0, adc(*before)).action == move
    drive = learner.on_sensors(10, adc(*after))
    return drive.action, drive.source


def test_carry_goes_on_with_the_pivot_that_brought_three_sensors_onto_the_line() -> None:
    base = ('forward', 'untried', 'exact', 'ahead')
    carry, ahead = on(*base, 'carry'), on(*base)
    # L under a rule in "sensors 1 and 2", then "sensors 1, 2 and 3", unknown, on P2: ahead
    # tries F first, carry the pivot that was under way; R into "all four" likewise.
    for before, move, after in (((1, 1, 0, 0), Action.L, (1, 1, 1, 0)), ((0, 0, 1, 1), Action.R, (1, 1, 1, 1)),
                                ((0, 1, 1, 0), Action.R, (0, 1, 1, 1))):
        assert _drawn_after(ahead, "P2", before, move, after) == (Action.F, Source.RANDOM)
        assert _drawn_after(carry, "P2", before, move, after) == (move, Source.RANDOM), (before, after)
        # Once the pivot has a verdict there, the next untried move comes first, as before.
        assert _drawn_after(carry, "P2", before, move, after, tried=move) == (Action.F, Source.RANDOM)
    # F under way, or two sensors seeing: ahead's F.
    assert _drawn_after(carry, "P2", (0, 1, 1, 0), Action.F, (1, 1, 1, 0)) == (Action.F, Source.RANDOM)
    assert _drawn_after(carry, "P2", (1, 1, 0, 0), Action.L, (0, 1, 1, 0)) == (Action.F, Source.RANDOM)
    # Off the target ("sensors 1, 2 and 3" under P4): untried's uniform draw, over seeds
    # spread across the range (xorshift32's first draw of a small seed is always low).
    assert {_drawn_after(carry, "P4", (1, 1, 0, 0), Action.L, (1, 1, 1, 0), seed=seed)[0]
            for seed in range(1, 2**32, 2**27)} == {Action.F, Action.L, Action.R}


def test_onward_goes_on_with_a_rules_pivot_into_three_sensors_as_the_rules_move() -> None:
    base = ('forward', 'closed', 'untried', 'exact', 'ahead', 'carry')
    onward, carry = on(*base, 'onward'), on(*base)
    # L under a rule in "sensors 1 and 2", then "sensors 1, 2 and 3", which no rule
    # answers, on P2: carry draws the pivot (an unknown state), onward drives it as the
    # rule's move; R into "all four" likewise.
    for before, move, after in (((1, 1, 0, 0), Action.L, (1, 1, 1, 0)), ((0, 0, 1, 1), Action.R, (1, 1, 1, 1))):
        assert _drawn_after(carry, "P2", before, move, after) == (move, Source.RANDOM)
        assert _drawn_after(onward, "P2", before, move, after) == (move, Source.HYPOTHESIS), (before, after)
        # A (-)example of the pivot there: drawn as without the switch.
        assert _drawn_after(onward, "P2", before, move, after, tried=move) == (Action.F, Source.RANDOM)
    # F under way, two sensors seeing, or off the target ("sensors 1, 2 and 3" under P4): drawn.
    assert _drawn_after(onward, "P2", (0, 1, 1, 0), Action.F, (1, 1, 1, 0)) == (Action.F, Source.RANDOM)
    assert _drawn_after(onward, "P2", (1, 1, 0, 0), Action.L, (0, 1, 1, 0)) == (Action.F, Source.RANDOM)
    assert _drawn_after(onward, "P4", (1, 1, 0, 0), Action.L, (1, 1, 1, 0))[1] == Source.RANDOM


def test_onward_is_judged_where_it_went_on_and_never_carries_a_draw() -> None:
    features = on('forward', 'closed', 'untried', 'exact', 'ahead', 'onward')
    right, all_four, three = (0, 0, 1, 1), (1, 1, 1, 1), (0, 1, 1, 1)
    learner, out = make(features, target="P2")
    learner.kb.add_example(Sign.POS, make_word(sensor_vector(right), Action.R))
    drives = [learner.on_sensors(10 * i, adc(*sees)) for i, sees in enumerate((right, all_four, all_four, three))]
    assert [(d.action, d.source) for d in drives[:3]] == [(Action.R, Source.HYPOTHESIS)] * 3
    assert learner.unknown_states == 0
    # Held from "all four" into "sensors 2, 3 and 4", both on P2: rule 4, a (+)example there.
    assert (4, Sign.POS, make_word(sensor_vector(all_four), Action.R)) in [
        (e.rule, e.sign, e.word) for e in _examples(out)]
    # A pivot drawn into "all four" is not the knowledge base's: the state is drawn.
    learner, _ = make(features, target="P2")
    for move in (Action.F, Action.L):  # only R is untried in "sensors 3 and 4"
        learner.kb.add_example(Sign.NEG, make_word(sensor_vector(right), move))
    first = learner.on_sensors(0, adc(*right))
    assert (first.action, first.source) == (Action.R, Source.RANDOM)
    assert learner.on_sensors(10, adc(*all_four)).source == Source.RANDOM
    assert learner.unknown_states == 2
