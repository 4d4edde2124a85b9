"""Target expressions T(S) (DESIGN §6): compile_target against a reference evaluator.

The reference translates the text token by token into a Python expression and
evaluates it over all 16 seen-masks; Python's ``not`` > ``and`` > ``or`` is the
precedence of the grammar.  Bit m of a table is T for seen-mask m, where bit k-1 of m
is set when sensor k sees the line.
"""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import ProtocolError, TargetExpressionError, compile_target, normalise, truth

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=400)

_REF_TOKEN = re.compile(r"\s*(P[1-4]|NOT|AND|OR|TRUE|FALSE|[!&|()])", re.IGNORECASE)
_REF_WORD = {
    "NOT": "not",
    "!": "not",
    "AND": "and",
    "&": "and",
    "OR": "or",
    "|": "or",
    "TRUE": "True",
    "FALSE": "False",
    "(": "(",
    ")": ")",
}


def ref_table(text: str) -> int:
    pieces = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _REF_TOKEN.match(text, pos)
        assert m, f"reference cannot read {text!r}"
        tok = m.group(1).upper()
        pieces.append(f"p{tok[1]}" if tok.startswith("P") else _REF_WORD[tok])
        pos = m.end()
    source = " ".join(pieces)
    table = 0
    for mask in range(16):
        env = {f"p{k}": bool(mask >> (k - 1) & 1) for k in range(1, 5)}
        if eval(source, {"__builtins__": {}}, env):  # noqa: S307 - our own token list
            table |= 1 << mask
    return table


# --- random expression trees ----------------------------------------------------------


def random_case(draw, word: str) -> str:
    flips = draw(st.lists(st.booleans(), min_size=len(word), max_size=len(word)))
    return "".join(c.lower() if f else c.upper() for c, f in zip(word, flips))


space = st.sampled_from(["", " ", "  ", "\t", " \n "])
some_space = st.sampled_from([" ", "  ", "\t", " \t "])


@st.composite
def leaf(draw) -> str:
    word = draw(st.sampled_from(["P1", "P2", "P3", "P4", "P1", "P2", "P3", "P4", "TRUE", "FALSE"]))
    return random_case(draw, word)


def extend(children):
    @st.composite
    def not_(draw):
        inner = draw(children)
        if draw(st.booleans()):
            return "!" + draw(space) + inner
        return random_case(draw, "NOT") + draw(some_space) + inner

    @st.composite
    def binary(draw):
        a, b = draw(children), draw(children)
        symbol, word = draw(st.sampled_from([("&", "AND"), ("|", "OR")]))
        if draw(st.booleans()):
            op = draw(space) + symbol + draw(space)
        else:
            op = draw(some_space) + random_case(draw, word) + draw(some_space)
        return a + op + b

    @st.composite
    def paren(draw):
        return "(" + draw(space) + draw(children) + draw(space) + ")"

    return st.one_of(not_(), binary(), paren())


expressions = st.recursive(leaf(), extend, max_leaves=12)


@SETTINGS
@given(expr=expressions, lead=space, trail=space)
def test_compile_matches_reference_on_random_trees(expr, lead, trail):
    text = lead + expr + trail
    table = compile_target(text)
    assert 0 <= table <= 0xFFFF
    assert table == ref_table(text)
    for mask in range(16):
        assert truth(table, mask) == bool(table >> mask & 1)


@SETTINGS
@given(expr=expressions)
def test_normalised_text_compiles_the_same(expr):
    assert compile_target(normalise(expr)) == compile_target(expr)
    assert compile_target(expr.upper()) == compile_target(expr.lower()) == compile_target(expr)


@SETTINGS
@given(a=expressions, b=expressions)
def test_operators_combine_tables(a, b):
    ta, tb = compile_target(a), compile_target(b)
    assert compile_target(f"({a}) AND ({b})") == ta & tb
    assert compile_target(f"({a}) | ({b})") == ta | tb
    assert compile_target(f"NOT ({a})") == ~ta & 0xFFFF
    assert compile_target(f"!({a})") == ~ta & 0xFFFF


# --- by hand --------------------------------------------------------------------------

HAND = [
    ("P1", 0xAAAA),
    ("P2", 0xCCCC),
    ("P3", 0xF0F0),
    ("P4", 0xFF00),
    ("P1 OR P2 OR P3 OR P4", 0xFFFE),
    ("TRUE", 0xFFFF),
    ("FALSE", 0x0000),
    ("NOT P2", 0x3333),
    ("P1 AND P2", 0x8888),
    ("P1 AND P2 AND P3 AND P4", 0x8000),
    ("NOT (P1 OR P2 OR P3 OR P4)", 0x0001),
    ("!p1 & (P2 | p3)", 0x5454),
    ("P1 OR P2 AND P3", 0xEAEA),  # AND binds tighter than OR
    ("(P1 OR P2) AND P3", 0xE0E0),
    ("NOT P1 AND P2", 0x4444),  # NOT binds tighter than AND
    ("NOT NOT P2", 0xCCCC),
    ("p2", 0xCCCC),
    ("  P2  ", 0xCCCC),
    ("((P2))", 0xCCCC),
    ("true or p1", 0xFFFF),
]


@pytest.mark.parametrize("text, table", HAND)
def test_tables_by_hand(text, table):
    assert compile_target(text) == table
    assert ref_table(text) == table


def test_p2_is_true_exactly_where_sensor_2_sees():
    table = compile_target("P2")
    assert [truth(table, m) for m in range(16)] == [bool(m & 0b0010) for m in range(16)]


# --- errors ---------------------------------------------------------------------------

BAD = [
    # (text, fragments the message must hold)
    ("", ["empty"]),
    ("   ", ["empty"]),
    ("P5", ["column 1", "P1..P4"]),
    ("P0 OR P1", ["column 1"]),
    ("P1 XOR P2", ["column 4", "XOR"]),
    ("P1 AND", ["expected", "the end"]),
    ("P1 OR OR P2", ["expected", "column 7"]),
    ("(P1 OR P2", ["')'", "the end"]),
    ("P1 OR P2)", ["AND, OR or the end", "column 9"]),
    ("P1 P2", ["AND, OR or the end", "column 4"]),
    ("()", ["expected", "column 2"]),
    ("NOT", ["expected", "the end"]),
    ("P1 && P2", ["expected", "column 5"]),
    ("P1 OR P2 + P3", ["column 10"]),
    ("NOTP1", ["column 1"]),
    ("P1 = 1", ["column 4"]),
]


@pytest.mark.parametrize("text, fragments", BAD, ids=[repr(b[0]) for b in BAD])
def test_bad_expressions_are_clear_errors(text, fragments):
    with pytest.raises(TargetExpressionError) as info:
        compile_target(text)
    assert isinstance(info.value, ProtocolError)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message


@SETTINGS
@given(st.text(alphabet="pP12345 ()!&|NOTANDRUEFLS\t=", max_size=30))
def test_arbitrary_text_compiles_or_raises_target_error(text):
    try:
        table = compile_target(text)
    except TargetExpressionError as exc:
        assert str(exc)
    else:
        assert 0 <= table <= 0xFFFF
        assert table == ref_table(text)


def test_normalise_collapses_whitespace():
    assert normalise("  P1   OR\tP2 \n") == "P1 OR P2"
    assert normalise("P2") == "P2"
