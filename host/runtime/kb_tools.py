"""The robot's knowledge base from the PC: read, write, clear and save it over the link.

A knowledge-base file is JSON with the keys ``djsm run --json`` writes, so the result
of a run is a knowledge-base file too::

    {"positive": ["00010000 0010", ...],            (+)hypotheses
     "negative": ["10100000 0001", ...],            (-)hypotheses
     "examples": {"positive": [...], "negative": [...]}}   optional

Words are printed as in the paper's tables (``SSSSSSSS CCCC``).  Other keys are kept
for the reader and ignored here.  Writing a base puts the hypotheses in first and the
examples after them: the firmware runs the closure for each example it is given, and
for a base that came from learning that closure finds every hypothesis already there,
so what is read back is what was written, in the same order.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from protocol import (
    FirmwareConfig,
    FlashStatus,
    Hello,
    HelloReq,
    KbClear,
    KbSave,
    KbTable,
    KbWrite,
    Mode,
    NackCode,
    ProtocolError,
    SetMode,
    StatusReq,
    Telemetry,
)
from protocol.config_image import IMAGE_SIZE
from protocol.limits import MAX_KB_ITEMS
from protocol.words import format_word, memory_pairs_in, parse_word, word_problem

from host.errors import LinkError, NackError, UsageError
from host.outputs import write_text_whole
from host.runtime import flasher
from host.runtime.firmware_process import firmware_link
from host.runtime.link import Link
from host.runtime.session import KbSnapshot, read_kb

#: The file's keys for each table, in KbTable order.
FILE_KEYS = (("examples", "positive"), ("examples", "negative"), ("positive",), ("negative",))
TABLE_TITLES = ("P(+) examples", "P(-) examples", "(+)hypotheses", "(-)hypotheses")
#: The config's [memory] key that sizes each table.
CAPACITY_KEYS = ("examples_pos", "examples_neg", "hypotheses_pos", "hypotheses_neg")

FLASH_STATUS_TEXT = {
    FlashStatus.SLOT_A_BAD: "config slot A damaged, not used",
    FlashStatus.SLOT_B_BAD: "config slot B damaged, not used",
    FlashStatus.NO_VALID_CONFIG: "no valid config in flash: factory defaults in use",
    FlashStatus.KB_BAD: "a saved knowledge-base copy damaged, not used",
    FlashStatus.FORMATTED: "flash file missing or of the wrong size: formatted, readable regions kept",
}


def flash_status_text(bits: int) -> str:
    """What boot found in flash, in words ("ok" when nothing was wrong)."""
    found = [text for bit, text in FLASH_STATUS_TEXT.items() if bits & bit]
    return "; ".join(found) if found else "ok"


def flash_problems(flash_status: int, kb: KbSnapshot | None = None) -> list[str]:
    """What boot found wrong in flash, and an empty ``kb``, in words (none: all well)."""
    found = [text for bit, text in FLASH_STATUS_TEXT.items() if flash_status & bit]
    if kb is not None and not any(kb.tables()):
        found.append("no knowledge base: none was saved, or an empty one")
    return found


# --- over the link ---------------------------------------------------------------------


def status(link: Link) -> Telemetry:
    reply = link.ask(StatusReq(), Telemetry)
    return reply


def read_config(link: Link) -> FirmwareConfig:
    """The active config, read back with CFG_READ."""
    return config_from_image(flasher.read_image(link, IMAGE_SIZE))


def config_from_image(image: bytes) -> FirmwareConfig:
    """The config of an image read back from the robot."""
    try:
        return FirmwareConfig.from_image(image)
    except ProtocolError as exc:
        raise LinkError(f"the config read back from the firmware does not parse: {exc}") from exc


@contextmanager
def changes_allowed(link: Link) -> Iterator[None]:
    """Stop a learning robot (the firmware refuses KB changes then) and restart it after."""
    mode = status(link).mode
    learning = mode in (Mode.LEARN_RL, Mode.LEARN_TEACHER)
    if learning:
        link.command(SetMode(Mode.IDLE))
    try:
        yield
    finally:
        if learning:
            link.command(SetMode(mode))


def clear_kb(link: Link, save: bool = True) -> None:
    """Empty the four tables; with ``save`` the empty base goes to flash too."""
    with changes_allowed(link):
        link.command(KbClear())
        if save:
            link.command(KbSave())


def save_kb(link: Link) -> None:
    link.command(KbSave())


def write_kb(link: Link, kb: KbSnapshot, save: bool = True) -> KbSnapshot:
    """Replace the robot's knowledge base by ``kb``; return what it holds afterwards.

    Nothing is written when a table of ``kb`` is larger than the robot's capacity.
    """
    config = read_config(link)
    for title, key, words, cap in zip(TABLE_TITLES, CAPACITY_KEYS, kb.tables(), config.capacity):
        if len(words) > cap:
            raise UsageError(
                f"{len(words)} {title} do not fit the robot's table of {cap} ([memory] {key}); nothing was written"
            )
    with changes_allowed(link):
        link.command(KbClear())
        order = (KbTable.POS_HYPOTHESES, KbTable.NEG_HYPOTHESES, KbTable.POS_EXAMPLES, KbTable.NEG_EXAMPLES)
        given = kb.tables()
        for table in order:
            words = given[table]
            for start in range(0, len(words), MAX_KB_ITEMS):
                try:
                    link.command(KbWrite(table, tuple(words[start : start + MAX_KB_ITEMS])))
                except NackError as exc:
                    if exc.code == NackCode.MEMORY_FULL:
                        raise NackError(
                            f"the robot's {TABLE_TITLES[table]} table is full (NACK 7) while writing "
                            f"{len(words)} words: the closure of the examples needs more room than "
                            f"[memory] {CAPACITY_KEYS[table]} gives; the robot holds part of the base, "
                            "nothing was saved", exc.code,
                        ) from exc
                    raise
        got = read_kb(link)
        for table in KbTable:
            want, have = given[table], got.tables()[table]
            # Hypotheses the closure of the examples adds come after the ones given.
            if have[: len(want)] != tuple(want) or (table in (KbTable.POS_EXAMPLES, KbTable.NEG_EXAMPLES)
                                                     and len(have) != len(want)):
                raise LinkError(f"the {TABLE_TITLES[table]} read back differ from those written; nothing was saved")
        if save:
            link.command(KbSave())
    return got


# --- the file ---------------------------------------------------------------------------


def kb_json(kb: KbSnapshot, pairs: int | None = None) -> dict[str, Any]:
    """The knowledge base as a run's JSON has it: hypotheses as ``positive``/``negative``
    (words with ``pairs`` memory pairs printed ``SSSSSSSS MM CCCC``; by default as
    many as the words use, so nothing is lost).  A KB file has the same keys, so
    either loads back."""
    if pairs is None:
        pairs = pairs_of(kb)
    return {
        "positive": [format_word(w, pairs) for w in kb.hypotheses_pos],
        "negative": [format_word(w, pairs) for w in kb.hypotheses_neg],
        "examples": {
            "positive": [format_word(w, pairs) for w in kb.examples_pos],
            "negative": [format_word(w, pairs) for w in kb.examples_neg],
        },
    }


def pairs_of(kb: KbSnapshot) -> int:
    """How many memory pairs the words of ``kb`` carry."""
    return memory_pairs_in(w for table in kb.tables() for w in table)


def kb_from_json(data: Any, source: str = "knowledge base") -> KbSnapshot:
    """A KbSnapshot from a parsed KB file (UsageError naming the entry)."""
    if not isinstance(data, dict):
        raise UsageError(f"{source}: must be a JSON object with 'positive' and 'negative' lists")
    found: list[tuple[int, ...]] = []
    for keys in FILE_KEYS:
        name = ".".join(keys)
        node: Any = data
        for i, key in enumerate(keys):
            if not isinstance(node, dict) or key not in node:
                if keys[0] == "examples":  # examples are optional
                    node = []
                    break
                raise UsageError(f"{source}: no {name!r} list (the (+) or (-) hypotheses, may be empty)")
            node = node[key]
        if not isinstance(node, list):
            raise UsageError(f"{source}: {name} must be a list of words like \"00010000 0010\"")
        words: list[int] = []
        for i, text in enumerate(node):
            where = f"{source}: {name}[{i}] = {json.dumps(text)}"
            if not isinstance(text, str):
                raise UsageError(f"{where}: must be a word like \"00010000 0010\"")
            try:
                word = parse_word(text)
            except ProtocolError as exc:
                raise UsageError(f"{where}: 8 sensor bits, a space and 4 action bits, e.g. \"00010000 0010\"") from exc
            why = word_problem(word, example=keys[0] == "examples")
            if why:
                raise UsageError(f"{where}: {why}")
            if word not in words:  # a repeat adds nothing to the base
                words.append(word)
        found.append(tuple(words))
    return KbSnapshot(*found)


def load_kb_file(path: str | Path) -> KbSnapshot:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"cannot read knowledge-base file {path}: {exc.strerror}") from exc
    except (ValueError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: not valid JSON: {exc}") from exc
    return kb_from_json(data, str(path))


def write_kb_file(path: str | Path, kb: KbSnapshot, info: dict[str, Any] | None = None) -> None:
    data = kb_json(kb)
    if info:
        data.update(info)
    write_text_whole(path, json.dumps(data, indent=2) + "\n")


# --- reaching the robot -------------------------------------------------------------------


@contextmanager
def robot_link(port: str | None = None, flash: str | Path | None = None,
               attach: Callable[[Link], None] | None = None) -> Iterator[tuple[Link, Hello]]:
    """The link to a robot on ``port``, or to the firmware booted from a copy of ``flash``.

    ``attach`` sees the link before its first frame (a session log).

    The firmware boots from a copy of ``flash`` (:func:`flash_copy`): a look at a
    flash file never changes it.
    """
    if (port is None) == (flash is None):
        raise UsageError("give either --port DEVICE (a robot on a serial port) or --flash FILE (a flash file)")
    if port is not None:
        with firmware_link(port, attach=attach) as link:
            yield link, _hello(link)
        return
    with flash_copy(flash) as copy:  # type: ignore[arg-type]
        with firmware_link("inprocess", str(copy), attach=attach) as link:
            yield link, _hello(link)


@contextmanager
def flash_copy(flash: str | Path) -> Iterator[Path]:
    """A temporary copy of the flash file ``flash``, for a firmware that only reads it.

    Boot formats a missing or short file and writes the factory config into an empty
    slot; on the copy that changes nothing the user keeps.
    """
    source = Path(flash)
    if not source.is_file():
        raise UsageError(f"no flash file {source}")
    with tempfile.TemporaryDirectory(prefix="djsm-") as tmp:
        copy = Path(tmp) / "robot.flash"
        try:
            shutil.copyfile(source, copy)
        except OSError as exc:
            raise UsageError(f"cannot read flash file {source}: {exc.strerror}") from exc
        yield copy


def _hello(link: Link) -> Hello:
    reply = link.ask(HelloReq(), Hello)
    return reply
