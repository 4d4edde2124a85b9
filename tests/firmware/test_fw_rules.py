"""DJSM as the firmware runs it: rules 1-5, decisions, invalid actions, modes."""

from __future__ import annotations

import pytest

from firmware_model.knowledge import KnowledgeBase
from firmware_model.learner import Learner
from protocol import (
    Action,
    ConflictPolicy,
    Drive,
    Event,
    EventKind,
    FirmwareConfig,
    Home,
    Message,
    Mode,
    Sign,
    Source,
)
from protocol.words import make_word, sensor_vector

DARK, LIGHT = 900, 100


def adc(*sees: int) -> tuple[int, int, int, int]:
    return tuple(DARK if s else LIGHT for s in sees)  # type: ignore[return-value]


def make(target: str = "P2", mode: Mode = Mode.LEARN_RL, **kw: object) -> tuple[Learner, list[Message]]:
    out: list[Message] = []
    config = FirmwareConfig(target=target, boot_mode=mode, **kw)  # type: ignore[arg-type]
    kb = KnowledgeBase(config.capacity)
    return Learner(config, kb, out.append), out


RULES = [
    # (S, S', sign, rule) with T = P2
    ((0, 0, 0, 0), (1, 0, 0, 0), Sign.NEG, 1),
    ((0, 0, 0, 0), (0, 1, 0, 0), Sign.POS, 2),
    ((0, 1, 0, 0), (0, 0, 0, 0), Sign.POS, 3),
    ((0, 1, 0, 0), (0, 1, 1, 0), Sign.POS, 4),
]


@pytest.mark.parametrize(("s0", "s1", "sign", "rule"), RULES)
def test_rules_1_to_4(s0: tuple[int, ...], s1: tuple[int, ...], sign: Sign, rule: int) -> None:
    learner, out = make()
    first = learner.on_sensors(0, adc(*s0))
    assert first.source == Source.RANDOM and first.action in (1, 2, 3, 4)
    held = learner.on_sensors(10, adc(*s0))
    assert (held.action, held.source) == (first.action, Source.RANDOM), "the random action is held"
    learner.on_sensors(20, adc(*s1))
    events = [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE]
    assert len(events) == 1
    ev = events[0]
    assert (ev.sign, ev.rule) == (sign, rule)
    assert ev.word == make_word(sensor_vector(tuple(bool(x) for x in s0)), first.action)
    assert ev.word in learner.kb.examples(sign)
    assert ev.word not in learner.kb.examples(Sign.NEG if sign == Sign.POS else Sign.POS)


def test_rule_5_timeout_sends_home_and_waits() -> None:
    learner, out = make(timeout_ms=500)
    first = learner.on_sensors(0, adc(0, 0, 0, 0))
    for t in range(10, 500, 10):
        assert learner.on_sensors(t, adc(0, 0, 0, 0)).source == Source.RANDOM
    drive = learner.on_sensors(500, adc(0, 0, 0, 0))
    assert (drive.action, drive.source) == (Action.STOP, Source.WAITING_HOME)
    assert any(isinstance(m, Home) and m.reason == 1 for m in out)
    ev = [m for m in out if isinstance(m, Event) and m.kind == EventKind.EXAMPLE][0]
    assert (ev.sign, ev.rule) == (Sign.NEG, 5)
    assert ev.word == make_word(sensor_vector((False,) * 4), first.action)
    # It keeps waiting, whatever the sensors say, until HOMED.
    assert learner.on_sensors(510, adc(0, 1, 0, 0)).source == Source.WAITING_HOME
    learner.homed()
    assert learner.on_sensors(520, adc(0, 0, 0, 0)).source == Source.RANDOM


def test_hypothesis_gives_the_action() -> None:
    learner, _ = make()
    h = 0b00010000_0010  # sensor 2 sees the line: L
    learner.kb.hypotheses(Sign.POS).append(h)
    drive = learner.on_sensors(0, adc(1, 1, 0, 0))
    assert (drive.action, drive.source) == (Action.L, Source.HYPOTHESIS)
    assert (drive.pwm_left, drive.pwm_right) == FirmwareConfig().pwm[Action.L - 1]
    assert learner.on_sensors(10, adc(0, 0, 1, 0)).source == Source.RANDOM


def test_negative_hypotheses_ban_actions() -> None:
    """With F, B and L banned for 'nothing seen', the random choice is always R."""
    for seed in range(1, 30):
        learner, _ = make(seed=seed)
        for action in (Action.F, Action.B, Action.L):
            learner.kb.hypotheses(Sign.NEG).append(make_word(0b10100000, action))
        assert learner.on_sensors(0, adc(0, 0, 0, 0)).action == Action.R


def test_all_banned_falls_back_to_all_moves() -> None:
    learner, _ = make()
    for action in (Action.F, Action.B, Action.L, Action.R):
        learner.kb.hypotheses(Sign.NEG).append(make_word(0b10000000, action))
    seen = set()
    for t in range(0, 3000, 10):
        learner._clear_hold()
        seen.add(learner.on_sensors(t, adc(0, 0, 0, 0)).action)
    assert seen == {1, 2, 3, 4}


def test_same_seed_same_draws() -> None:
    a, _ = make(seed=7)
    b, _ = make(seed=7)
    c, _ = make(seed=8)
    draws = lambda l: [l.draw(0b10101010) for _ in range(50)]  # noqa: E731
    da, db, dc = draws(a), draws(b), draws(c)
    assert da == db
    assert da != dc


@pytest.mark.parametrize(
    ("policy", "expected"),
    [(ConflictPolicy.SPECIFIC, Action.R), (ConflictPolicy.FIRST, Action.L), (ConflictPolicy.VOTE, Action.F)],
)
def test_conflict_policies(policy: ConflictPolicy, expected: Action) -> None:
    learner, _ = make(conflict=policy)
    hyps = learner.kb.hypotheses(Sign.POS)
    hyps.append(make_word(0b00010000, Action.L))  # oldest, 1 bit
    hyps.append(make_word(0b00011010, Action.R))  # most specific, 3 bits
    hyps.append(make_word(0b00000010, Action.F))
    hyps.append(make_word(0b00001000, Action.F))  # F has two votes
    s = sensor_vector((False, True, False, False))
    assert learner.decide(s) == expected


def test_work_mode_does_not_learn_or_go_home() -> None:
    learner, out = make(mode=Mode.WORK, timeout_ms=100)
    for t in range(0, 1000, 10):
        d = learner.on_sensors(t, adc(0, 0, 0, 0))
        assert d.source == Source.RANDOM
    assert not any(isinstance(m, (Home, Event)) for m in out)
    assert all(len(t) == 0 for t in learner.kb.tables)


def test_idle_mode_stops() -> None:
    learner, _ = make(mode=Mode.IDLE)
    d = learner.on_sensors(0, adc(0, 1, 0, 0))
    assert (d.action, d.source, d.pwm_left, d.pwm_right) == (0, Source.IDLE, 0, 0)


def test_teacher_examples_are_positive() -> None:
    learner, out = make(mode=Mode.LEARN_TEACHER)
    d = learner.on_teach(0, adc(0, 1, 0, 0), Action.L)
    assert isinstance(d, Drive) and (d.action, d.source) == (Action.L, Source.TEACHER)
    learner.on_teach(10, adc(0, 1, 0, 0), Action.L)  # a duplicate: not reported
    learner.on_teach(20, adc(1, 1, 0, 0), Action.L)
    assert len(learner.kb.examples(Sign.POS)) == 2
    assert learner.kb.hypotheses(Sign.POS).words() == [0b00011010_0010]
    assert sum(isinstance(m, Event) and m.kind == EventKind.EXAMPLE for m in out) == 2


def test_hysteresis_keeps_state_between_thresholds() -> None:
    learner, _ = make(mode=Mode.WORK)
    sensors = learner.sensors
    assert sensors.update((700, 100, 100, 100)) == sensor_vector((True, False, False, False))
    assert sensors.update((500, 100, 100, 100)) == sensor_vector((True, False, False, False))
    assert sensors.update((399, 100, 100, 100)) == sensor_vector((False, False, False, False))
    assert sensors.update((500, 100, 100, 100)) == sensor_vector((False, False, False, False))
