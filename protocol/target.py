"""Target expressions T(S): parsed, checked and compiled to a 16-entry truth table.

Grammar (case-insensitive; ``!``, ``&``, ``|`` stand for NOT, AND, OR)::

    expr   := term ("OR" term)*
    term   := factor ("AND" factor)*
    factor := "NOT" factor | "(" expr ")" | "P1".."P4" | "TRUE" | "FALSE"

Bit ``m`` of the table is T for the sensor state whose seen-mask is ``m`` (bit k-1 of
``m`` set when sensor k sees the line), see :func:`protocol.words.seen_mask`.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from .errors import TargetExpressionError

_TOKEN = re.compile(r"\s*(?:(P[1-4])\b|(NOT|AND|OR|TRUE|FALSE)\b|([!&|()]))", re.IGNORECASE)
_SYMBOL = {"!": "NOT", "&": "AND", "|": "OR"}

Predicate = Callable[[int], bool]


def _tokens(text: str) -> list[tuple[str, int]]:
    out: list[tuple[str, int]] = []
    pos = 0
    stripped = text.rstrip()
    while pos < len(stripped):
        m = _TOKEN.match(stripped, pos)
        if not m:
            col = pos + len(stripped[pos:]) - len(stripped[pos:].lstrip()) + 1
            raise TargetExpressionError(
                f"target {text!r}: unexpected {stripped[col - 1:col + 5]!r} at column {col}; "
                "allowed: P1..P4, NOT, AND, OR, !, &, |, (, ), TRUE, FALSE"
            )
        tok = (m.group(1) or m.group(2) or m.group(3)).upper()
        out.append((_SYMBOL.get(tok, tok), m.start(m.lastindex or 0) + 1))
        pos = m.end()
    return out


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks = _tokens(text)
        self.i = 0

    def _peek(self) -> str | None:
        return self.toks[self.i][0] if self.i < len(self.toks) else None

    def _fail(self, expected: str) -> TargetExpressionError:
        if self.i < len(self.toks):
            tok, col = self.toks[self.i]
            where = f"{tok!r} at column {col}"
        else:
            where = "the end"
        return TargetExpressionError(f"target {self.text!r}: expected {expected}, found {where}")

    def parse(self) -> Predicate:
        if not self.toks:
            raise TargetExpressionError("target expression is empty; e.g. 'P2' or 'P1 OR P2'")
        fn = self._expr()
        if self._peek() is not None:
            raise self._fail("AND, OR or the end")
        return fn

    def _expr(self) -> Predicate:
        fn = self._term()
        while self._peek() == "OR":
            self.i += 1
            a, b = fn, self._term()
            fn = lambda m, a=a, b=b: a(m) or b(m)  # noqa: E731
        return fn

    def _term(self) -> Predicate:
        fn = self._factor()
        while self._peek() == "AND":
            self.i += 1
            a, b = fn, self._factor()
            fn = lambda m, a=a, b=b: a(m) and b(m)  # noqa: E731
        return fn

    def _factor(self) -> Predicate:
        tok = self._peek()
        if tok == "NOT":
            self.i += 1
            inner = self._factor()
            return lambda m: not inner(m)
        if tok == "(":
            self.i += 1
            inner = self._expr()
            if self._peek() != ")":
                raise self._fail("')'")
            self.i += 1
            return inner
        if tok is not None and tok.startswith("P"):
            self.i += 1
            bit = 1 << (int(tok[1]) - 1)
            return lambda m: bool(m & bit)
        if tok in ("TRUE", "FALSE"):
            self.i += 1
            value = tok == "TRUE"
            return lambda m: value
        raise self._fail("P1..P4, NOT, '(', TRUE or FALSE")


def compile_target(text: str) -> int:
    """The 16-bit truth table of a target expression (TargetExpressionError if bad)."""
    fn = _Parser(text).parse()
    table = 0
    for mask in range(16):
        if fn(mask):
            table |= 1 << mask
    return table


def normalise(text: str) -> str:
    """The expression with single spaces, as it is stored in the config image."""
    return " ".join(text.split())


def truth(table: int, mask: int) -> bool:
    """T for the seen-mask ``mask`` (0..15)."""
    return bool((table >> mask) & 1)
