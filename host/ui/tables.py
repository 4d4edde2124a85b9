"""The knowledge base printed as the paper's tables (Table 1 and 2), the line of a
run's figures that ``djsm run`` prints under it, and ``djsm kb show``'s report."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from protocol.features import MEMORY_FEATURES
from protocol.words import ACTION_HEADER, MEMORY_HEADERS, SENSOR_HEADER, format_word, parse_word

from host.runtime.kb_tools import TABLE_TITLES, flash_status_text, pairs_of
from host.runtime.session import KbSnapshot

LABEL_WIDTH = 12


def format_kb(positive: Sequence[int], negative: Sequence[int], result: str | None = None,
              memory: Sequence[str] = ()) -> str:
    """Rows of ``SSSSSSSS CCCC`` under the ``11223344 FBLR`` header, (+) then (-); with
    memory pairs (``memory``: what each remembers, pair 1 first) ``SSSSSSSS MM CCCC``
    under ``11223344 LL FBLR`` (``MM`` for a pair whose meaning is not known)."""
    header = "".join(MEMORY_HEADERS.get(m, "MM") for m in memory)  # "": a pair whose meaning is not known
    lines = [f"{'':<{LABEL_WIDTH}}{SENSOR_HEADER} {header + ' ' if header else ''}{ACTION_HEADER}"]
    for sign, words in (("(+)", positive), ("(-)", negative)):
        if not words:
            lines.append(f"{sign:<{LABEL_WIDTH}}{'(none)'}")
        for i, word in enumerate(words):
            label = sign if i == 0 else ("hypotheses" if i == 1 else "")
            lines.append(f"{label:<{LABEL_WIDTH}}{format_word(word, len(memory))}")
    if result is not None:
        lines.append(f"{'result':<{LABEL_WIDTH}}{result}")
    return "\n".join(lines)


def memory_of(run: dict[str, Any]) -> tuple[str, ...]:
    """The memory pairs of a run's state, from its ``features`` (none in older runs)."""
    return tuple(m for m in MEMORY_FEATURES if m in run.get("features", ()))


def format_run_kb(run: dict[str, Any], with_result: bool = True) -> str:
    """The hypotheses of a run's JSON as the paper's table, with its verdict."""
    return format_kb([parse_word(w) for w in run["positive"]], [parse_word(w) for w in run["negative"]],
                     run["result"] if with_result else None, memory_of(run))


def summary_line(result: dict[str, Any]) -> str:
    """Training and evaluation of a ``djsm run`` result in one line (no wall time: the
    rest is a function of the run's spec)."""
    t, e = result["training"], result["evaluation"]
    line = (f"training: {t['sim_seconds']:.1f} s simulated, {t['laps']:.2f} laps, "
            f"{t['examples_pos']} (+) / {t['examples_neg']} (-) examples, {t['homes']} homes"
            f"{'' if t['complete'] else ' (stopped by the training budget, learning not complete)'}; "
            f"evaluation: {e['starts_passed']}/{len(e['starts'])} starts passed")
    match = result.get("teacher_match")
    if match:  # teacher mode: how close the rules came to the moves they were taught
        line += (f"; teacher match: a rule decides {match['by_rule']} of the {match['states']} line states, "
                 f"{match['same']} of them with the teacher's move")
    return line


def format_examples(positive: Sequence[int], negative: Sequence[int], pairs: int = 0) -> str:
    """The examples in the layout of the paper's tables (with ``pairs`` memory pairs)."""
    lines = []
    for sign, words in (("P(+)", positive), ("P(-)", negative)):
        if not words:
            lines.append(f"{sign:<{LABEL_WIDTH}}(none)")
        for i, word in enumerate(words):
            label = sign if i == 0 else ("examples" if i == 1 else "")
            lines.append(f"{label:<{LABEL_WIDTH}}{format_word(word, pairs)}")
    return "\n".join(lines)


def format_report(kb: KbSnapshot, flash_status: int | None = None, config_crc: int | None = None) -> str:
    """The knowledge base as the paper's table, its examples, and what the flash said."""
    # The robot's words say how many memory pairs they carry, not what each remembers.
    pairs = pairs_of(kb)
    out = [format_kb(kb.hypotheses_pos, kb.hypotheses_neg, memory=("",) * pairs),
           format_examples(kb.examples_pos, kb.examples_neg, pairs)]
    counts = ", ".join(f"{len(t)} {title}" for t, title in zip(kb.tables(), TABLE_TITLES))
    out.append(counts)
    if config_crc is not None:
        out.append(f"config CRC 0x{config_crc:08X}")
    if flash_status is not None:
        out.append(f"flash: {flash_status_text(flash_status)}")
    return "\n".join(out)
