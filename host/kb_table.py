"""The knowledge base printed as the paper's tables (Table 1 and 2)."""

from __future__ import annotations

from collections.abc import Sequence

from protocol.words import ACTION_HEADER, SENSOR_HEADER, format_word

LABEL_WIDTH = 12


def format_kb(positive: Sequence[int], negative: Sequence[int], result: str | None = None) -> str:
    """Rows of ``SSSSSSSS CCCC`` under the ``11223344 FBLR`` header, (+) then (-)."""
    lines = [f"{'':<{LABEL_WIDTH}}{SENSOR_HEADER} {ACTION_HEADER}"]
    for sign, words in (("(+)", positive), ("(-)", negative)):
        if not words:
            lines.append(f"{sign:<{LABEL_WIDTH}}{'(none)'}")
        for i, word in enumerate(words):
            label = sign if i == 0 else ("hypotheses" if i == 1 else "")
            lines.append(f"{label:<{LABEL_WIDTH}}{format_word(word)}")
    if result is not None:
        lines.append(f"{'result':<{LABEL_WIDTH}}{result}")
    return "\n".join(lines)
