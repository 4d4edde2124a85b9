"""The DJSM word of DESIGN §4 and the paper's tables: ``SSSSSSSS CCCC``.

Sensor k owns printed columns 2k-1, 2k of ``11223344``: ``10`` does not see the line,
``01`` sees it, ``00`` (after an AND) either.  C is one-hot, printed ``FBLR``.
"""

from __future__ import annotations

import itertools

import pytest

from protocol import Action, ProtocolError, compile_target, truth
from protocol.words import (
    action_bit,
    describe_word,
    format_word,
    make_word,
    miss_bit,
    parse_word,
    see_bit,
    seen_mask,
    sensor_vector,
    word_action,
)

ALL_SEES = list(itertools.product((False, True), repeat=4))


def pair(s: int, k: int) -> str:
    """Printed columns 2k-1, 2k of S."""
    return f"{s:08b}"[2 * k - 2 : 2 * k]


def test_format_parse_round_trip_for_every_word():
    for word in range(0x1000):
        text = format_word(word)
        assert len(text) == 13 and text[8] == " "
        assert set(text.replace(" ", "")) <= {"0", "1"}
        assert parse_word(text) == word
        assert parse_word(text.replace(" ", "")) == word


def test_format_word_by_hand():
    assert format_word(0x102) == "00010000 0010"
    assert format_word(0xFFF) == "11111111 1111"
    assert format_word(0x000) == "00000000 0000"
    assert format_word(0x6A8) == "01101010 1000"


@pytest.mark.parametrize(
    "text",
    ["1000000 0010", "00010000 00100", "0001000x 0010", "", "00010000-0010", "0b0001000000"],
)
def test_parse_word_rejects_malformed(text):
    # "1000000 0010" is the misprint (7 sensor bits) of the paper's Table 2.
    with pytest.raises(ProtocolError):
        parse_word(text)


def test_paper_example_sensor_2_sees_turn_left():
    word = parse_word("00010000 0010")
    assert word == 0b0001_0000_0010
    # The example where only sensor 2 sees, with sensors 1, 3, 4 masked to "either".
    others = 0
    for k in (1, 3, 4):
        others |= see_bit(k) | miss_bit(k)
    s = sensor_vector((False, True, False, False)) & ~others
    assert make_word(s, Action.L) == word
    # The same hypothesis as the AND of two (+)examples of action L.
    e1 = make_word(sensor_vector((False, True, False, False)), Action.L)
    e2 = make_word(sensor_vector((True, True, True, True)), Action.L)
    assert e1 & e2 == word
    assert format_word(e1 & e2) == "00010000 0010"
    assert word_action(word) == Action.L
    assert describe_word(word) == "sensor 2 sees the line: L"


def test_paper_hypothesis_is_embedded_exactly_where_sensor_2_sees():
    hyp_s = parse_word("00010000 0010") >> 4
    for sees in ALL_SEES:
        s = sensor_vector(sees)
        assert (hyp_s & s == hyp_s) == sees[1]


PAPER_WORDS = [
    # Tables 1 and 2 of the paper, as printed (the 7-bit misprint left out).
    "01001010 0001", "10010010 0010", "00010110 0010", "10010010 0010", "00100010 0001",
    "00010000 0001", "00010000 0001", "00010000 1000", "00000010 0001", "10000101 1000",
    "10100000 0010", "10100001 0001", "10100001 0001", "10100001 1000", "10100001 0010",
    "10100000 0001", "10100001 1000", "10101000 1000", "00101001 1000", "01100001 1000",
    "00010000 1000", "01000000 0001", "01000000 0001", "00100000 0010", "00000101 0001",
    "00100000 0001", "00010000 0010",
]


@pytest.mark.parametrize("text", sorted(set(PAPER_WORDS)))
def test_paper_words_round_trip_and_are_well_formed(text):
    word = parse_word(text)
    assert format_word(word) == text
    assert word_action(word) in (1, 2, 3, 4)  # exactly one control bit
    s = word >> 4
    for k in range(1, 5):
        assert pair(s, k) != "11"  # never both "sees" and "does not see"


def test_describe_paper_words():
    assert describe_word(parse_word("01001010 0001")) == (
        "sensor 1 sees the line, sensor 3 does not see it, sensor 4 does not see it: R"
    )
    assert describe_word(parse_word("10100000 1000")) == (
        "sensor 1 does not see it, sensor 2 does not see it: F"
    )
    assert describe_word(parse_word("00000000 0100")) == "always: B"


def test_sensor_vector_columns():
    for sees in ALL_SEES:
        s = sensor_vector(sees)
        assert 0 <= s <= 0xFF
        for k in range(1, 5):
            assert pair(s, k) == ("01" if sees[k - 1] else "10")


def test_sensor_vector_by_hand():
    assert sensor_vector((False, False, False, False)) == 0b10101010
    assert sensor_vector((True, True, True, True)) == 0b01010101
    assert sensor_vector((True, False, False, False)) == 0b01101010
    assert sensor_vector((False, False, False, True)) == 0b10101001


def test_see_and_miss_bits_by_hand():
    assert [see_bit(k) for k in range(1, 5)] == [0x40, 0x10, 0x04, 0x01]
    assert [miss_bit(k) for k in range(1, 5)] == [0x80, 0x20, 0x08, 0x02]


def test_seen_mask_is_the_target_table_index():
    for sees in ALL_SEES:
        s = sensor_vector(sees)
        mask = seen_mask(s)
        assert mask == sum(1 << (k - 1) for k in range(1, 5) if sees[k - 1])
        for k in range(1, 5):
            assert truth(compile_target(f"P{k}"), mask) == sees[k - 1]


def test_seen_mask_of_hypothesis_sensor_parts():
    # Only "sees" bits count; a "00" pair is not seen.
    assert seen_mask(parse_word("00010000 0010") >> 4) == 0b0010
    assert seen_mask(0) == 0
    assert seen_mask(0b10101010) == 0


def test_action_bits_follow_fblr():
    assert [format_word(action_bit(a))[-4:] for a in (1, 2, 3, 4)] == ["1000", "0100", "0010", "0001"]
    assert [action_bit(a) for a in (Action.F, Action.B, Action.L, Action.R)] == [8, 4, 2, 1]
    for a in (1, 2, 3, 4):
        assert word_action(make_word(0x55, a)) == a


@pytest.mark.parametrize("action", [0, 5, -1])
def test_action_bit_rejects_non_moves(action):
    with pytest.raises(ProtocolError):
        action_bit(action)


def test_word_action_of_zero_or_several_control_bits_is_0():
    assert word_action(0x550) == 0
    assert word_action(0x553) == 0
    assert word_action(0x55F) == 0


def test_make_word_layout():
    for sees in ALL_SEES:
        s = sensor_vector(sees)
        for a in (1, 2, 3, 4):
            w = make_word(s, a)
            assert w >> 4 == s and w & 0xF == action_bit(a)
            assert format_word(w) == f"{s:08b} {action_bit(a):04b}"
