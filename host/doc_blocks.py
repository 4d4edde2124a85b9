"""Generated blocks in Markdown files, so that no figure in the README is typed by hand.

A block is the text between ``<!-- djsm:NAME -->`` and ``<!-- /djsm:NAME -->``; the
command that measures its figures (``djsm bench --readme``, ``djsm results --readme``)
replaces it whole and leaves the rest of the file as it was.  A check that the block
still equals what the command would write from its stored output keeps the two in step.
"""

from __future__ import annotations

import re
from pathlib import Path

from host.errors import UsageError


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- djsm:{name} -->", f"<!-- /djsm:{name} -->"


def _span(text: str, name: str, where: str) -> tuple[int, int]:
    """Start and end of the block's body in ``text``."""
    begin, end = _markers(name)
    starts = [m.end() for m in re.finditer(re.escape(begin), text)]
    ends = [m.start() for m in re.finditer(re.escape(end), text)]
    if len(starts) != 1 or len(ends) != 1 or ends[0] < starts[0]:
        raise UsageError(f"{where} needs exactly one block '{begin}' ... '{end}' (found {len(starts)} "
                         f"opening and {len(ends)} closing markers)")
    return starts[0], ends[0]


def read_block(text: str, name: str, where: str = "the file") -> str:
    """The body of block ``name`` (without the newlines next to the markers)."""
    start, end = _span(text, name, where)
    return text[start:end].strip("\n")


def replace_block(text: str, name: str, body: str, where: str = "the file") -> str:
    start, end = _span(text, name, where)
    return text[:start] + "\n" + body.strip("\n") + "\n" + text[end:]


def read_text(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc


def update_file(path: str | Path, name: str, body: str) -> None:
    """Rewrite block ``name`` of ``path``; the file is untouched when it has no such block."""
    path = Path(path)
    text = read_text(path)
    new = replace_block(text, name, body, str(path))
    if new != text:
        path.write_text(new, encoding="utf-8")
