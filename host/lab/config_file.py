"""The robot's config file (TOML): read and check it, write it back, compile it.

One documented schema (``docs/config.md``, ``examples/robot.toml``) covers every
setting of :class:`protocol.FirmwareConfig`.  A key left out takes its factory
default, except ``variant``, which takes ``djsm run``'s (the ``default`` preset); an unknown section or key, a value of the wrong type or out of its range
is one :class:`~host.errors.UsageError` that names the key, the value and what is
allowed, raised before anything is compiled or uploaded.

:func:`format_config` writes a config as the same schema with a comment (unit,
range) above each key, so ``djsm config show`` prints a file that reads back.
:func:`write_image` / :func:`read_image_file` keep the compiled image as raw bytes
(``.bin``) or Intel HEX (``.hex``).
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Mapping, Sequence
from enum import IntEnum
from pathlib import Path
from typing import Any

from intelhex import IntelHex, IntelHexError  # type: ignore[import-untyped]

from protocol import ConfigImageError, ConflictPolicy, FirmwareConfig, Mode, TargetExpressionError
from protocol import compile_target, normalise
from protocol.config_image import MAX_CAPACITY, TARGET_TEXT_SIZE
from protocol.limits import ADC_MAX, PWM_MAX

from host.errors import UsageError
from host.lab.presets import DEFAULT, parse_variant, variant_of_bits

#: Names of the boot modes in the file; the same words as ``djsm run --mode``.
MODE_NAMES: dict[str, Mode] = {
    "idle": Mode.IDLE,
    "rl": Mode.LEARN_RL,
    "teacher": Mode.LEARN_TEACHER,
    "work": Mode.WORK,
}
MOVES = ("F", "B", "L", "R")
TABLES = ("examples_pos", "examples_neg", "hypotheses_pos", "hypotheses_neg")

#: A saved knowledge base must fit one 384-byte EEPROM copy of the part: a 16-byte
#: header and a 4-byte CRC-32 around 2 bytes a word.  That is the tightest limit of
#: the default part (RAM would take 345 words), so the host can say it before upload;
#: a test keeps it equal to the firmware's own memory budget.
KB_COPY_BYTES = 384
MAX_KB_WORDS = (KB_COPY_BYTES - 16 - 4) // 2

U32_MAX = 0xFFFFFFFF
SEED_RANGE = (0, U32_MAX)
TIMEOUT_RANGE = (50, 60000)
CONTROL_PERIOD_RANGE = (1, 100)
TELEMETRY_PERIOD_RANGE = (0, 60000)


def _names(enum: type[IntEnum]) -> dict[str, int]:
    return {m.name.lower(): int(m) for m in enum}


def _one_of(names: Sequence[str]) -> str:
    quoted = [f'"{n}"' for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def key_docs() -> dict[tuple[str, str], str]:
    """The comment written above each key: meaning, unit and range."""
    conflicts = _one_of(list(_names(ConflictPolicy)))
    return {
        ("learning", "mode"): 'mode after power-on: "idle" (stand still), "rl" (learn by reinforcement), '
                              '"teacher" (learn from the teacher) or "work" (use what it knows, learn nothing)',
        ("learning", "variant"): f'DJSM variant: a preset ("{DEFAULT}", "paper", ...) with optional +feature '
                                 f'and -feature terms, e.g. "paper+ban+closed"; "djsm variants" lists them; '
                                 f'default "{DEFAULT}"',
        ("learning", "target"): "target function T(S) over P1..P4 with NOT, AND, OR (or !, &, |), "
                                f"parentheses, TRUE, FALSE; any case, at most {TARGET_TEXT_SIZE} characters",
        ("learning", "seed"): f"seed of the robot's random draws (xorshift32), {SEED_RANGE[0]}..{SEED_RANGE[1]} "
                              "(0 is replaced by a fixed constant)",
        ("learning", "timeout_ms"): "hold timeout of rule 5: an unknown state's action held this long "
                                    f"without S changing sends the robot home; ms, {TIMEOUT_RANGE[0]}..{TIMEOUT_RANGE[1]}",
        ("learning", "conflict"): "how work mode settles (+)hypotheses of different actions that are all "
                                  f"embedded: {conflicts}",
        ("sensors", "threshold_on"): "ADC reading above which sensor k (sensor 1 first) starts seeing the line; "
                                     f"4 values, 0..{ADC_MAX} (higher = darker)",
        ("sensors", "threshold_off"): "ADC reading below which sensor k stops seeing it; 4 values, "
                                      "0..threshold_on[k] (between the two the sensor keeps its state)",
        ("drive", "F"): f"PWM [left, right] of the move forward, -{PWM_MAX}..{PWM_MAX} each",
        ("drive", "B"): f"PWM [left, right] of the move backward, -{PWM_MAX}..{PWM_MAX} each",
        ("drive", "L"): f"PWM [left, right] of the left turn, -{PWM_MAX}..{PWM_MAX} each",
        ("drive", "R"): f"PWM [left, right] of the right turn, -{PWM_MAX}..{PWM_MAX} each",
        ("memory", "examples_pos"): f"capacity of the P(+) example table, words, 1..{MAX_CAPACITY}",
        ("memory", "examples_neg"): f"capacity of the P(-) example table, words, 1..{MAX_CAPACITY}",
        ("memory", "hypotheses_pos"): f"capacity of the (+)hypothesis table, words, 1..{MAX_CAPACITY}",
        ("memory", "hypotheses_neg"): f"capacity of the (-)hypothesis table, words, 1..{MAX_CAPACITY}",
        ("timing", "control_period_ms"): f"control period of the robot, ms, "
                                         f"{CONTROL_PERIOD_RANGE[0]}..{CONTROL_PERIOD_RANGE[1]}",
        ("timing", "telemetry_period_ms"): "period of the unasked TELEMETRY, ms of robot time, "
                                           f"{TELEMETRY_PERIOD_RANGE[0]} (off)..{TELEMETRY_PERIOD_RANGE[1]}",
    }


SCHEMA: dict[str, tuple[str, ...]] = {
    "learning": ("mode", "variant", "target", "seed", "timeout_ms", "conflict"),
    "sensors": ("threshold_on", "threshold_off"),
    "drive": MOVES,
    "memory": TABLES,
    "timing": ("control_period_ms", "telemetry_period_ms"),
}

SECTION_DOCS = {
    "learning": "What the robot learns and how it decides.",
    "sensors": "The four line sensors, thresholded with hysteresis.",
    "drive": "The PWM of each of the four moves DJSM chooses from.",
    "memory": f"Table capacities, allocated once at boot; all four together at most {MAX_KB_WORDS} words "
              f"(a saved knowledge base must fit one {KB_COPY_BYTES}-byte EEPROM copy).",
    "timing": "Periods of the firmware's timers.",
}


# --- reading ------------------------------------------------------------------------


@dataclasses.dataclass
class _Reader:
    source: str
    doc: Mapping[str, Any]

    def fail(self, section: str, key: str, value: Any, allowed: str) -> UsageError:
        return UsageError(f"{self.source}: [{section}] {key} = {_show(value)}: {allowed}")

    def get(self, section: str, key: str) -> Any:
        table = self.doc.get(section, {})
        return table.get(key, _MISSING)

    def integer(self, section: str, key: str, default: int, lo: int, hi: int) -> int:
        value = self.get(section, key)
        if value is _MISSING:
            return default
        return self.check_int(section, key, value, lo, hi)

    def check_int(self, section: str, key: str, value: Any, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(section, key, value, f"must be a whole number, {lo}..{hi}")
        if not lo <= value <= hi:
            raise self.fail(section, key, value, f"out of range; allowed {lo}..{hi}")
        return value

    def choice(self, section: str, key: str, default: int, names: Mapping[str, int]) -> int:
        value = self.get(section, key)
        if value is _MISSING:
            return default
        if not isinstance(value, str) or value.lower() not in names:
            raise self.fail(section, key, value, f"allowed {_one_of(list(names))}")
        return names[value.lower()]

    def variant(self, section: str, key: str) -> int:
        """The feature bits of a variant spelled as ``--variant`` takes it (default: ``default``)."""
        value = self.get(section, key)
        if value is _MISSING:
            value = DEFAULT
        if not isinstance(value, str):
            raise self.fail(section, key, value, 'must be a variant in quotes, e.g. "default" or "paper+ban"')
        try:
            return parse_variant(value).bits
        except UsageError as exc:
            raise UsageError(f"{self.source}: [{section}] {exc}") from exc

    def ints(self, section: str, key: str, default: Sequence[int], n: int) -> list[Any] | None:
        """The list of ``n`` values at ``key`` (unchecked elements), None when it is absent."""
        value = self.get(section, key)
        if value is _MISSING:
            return None
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(section, key, value, f"must be a list of {n} whole numbers, e.g. {_show(list(default))}")
        return value


class _Missing:
    pass


_MISSING: Any = _Missing()


def _show(value: Any) -> str:
    """A value as TOML would write it (strings in double quotes, lists in brackets)."""
    try:
        return json.dumps(value)
    except (TypeError, ValueError):
        return repr(value)


def parse_config(doc: Mapping[str, Any], source: str = "config") -> FirmwareConfig:
    """The FirmwareConfig a parsed TOML document describes (UsageError naming the key)."""
    for section, table in doc.items():
        home = [s for s, keys in SCHEMA.items() if section in keys]
        if section not in SCHEMA and home and not isinstance(table, dict):
            raise UsageError(f"{source}: key {section!r} outside any section; it belongs in [{home[0]}]")
        if section not in SCHEMA:
            raise UsageError(f"{source}: unknown section [{section}]; allowed {', '.join(f'[{s}]' for s in SCHEMA)}")
        if not isinstance(table, dict):
            raise UsageError(f"{source}: {section} = {_show(table)}: must be a section [{section}]")
        for key in table:
            if key not in SCHEMA[section]:
                raise UsageError(f"{source}: unknown key {key!r} in [{section}]; allowed {', '.join(SCHEMA[section])}")
    r = _Reader(source, doc)
    d = FirmwareConfig()

    boot_mode = r.choice("learning", "mode", d.boot_mode, MODE_NAMES)
    variant = r.variant("learning", "variant")
    conflict = r.choice("learning", "conflict", d.conflict, _names(ConflictPolicy))
    target = r.get("learning", "target")
    if target is _MISSING:
        target = d.target
    elif not isinstance(target, str):
        raise r.fail("learning", "target", target, 'must be an expression in quotes, e.g. "P2" or "P1 OR P2"')
    else:
        try:
            compile_target(target)
        except TargetExpressionError as exc:
            raise UsageError(f"{source}: [learning] {exc}") from exc
        target = normalise(target)
        if len(target) > TARGET_TEXT_SIZE or not target.isascii():
            raise r.fail("learning", "target", target, f"at most {TARGET_TEXT_SIZE} ASCII characters")
    seed = r.integer("learning", "seed", d.seed, *SEED_RANGE)
    timeout_ms = r.integer("learning", "timeout_ms", d.timeout_ms, *TIMEOUT_RANGE)

    on_raw = r.ints("sensors", "threshold_on", d.threshold_on, 4)
    on = tuple(d.threshold_on) if on_raw is None else tuple(
        r.check_int("sensors", f"threshold_on[{k}]", v, 0, ADC_MAX) for k, v in enumerate(on_raw, start=1)
    )
    off_raw = r.ints("sensors", "threshold_off", d.threshold_off, 4)
    off = tuple(d.threshold_off) if off_raw is None else tuple(
        r.check_int("sensors", f"threshold_off[{k}]", v, 0, ADC_MAX) for k, v in enumerate(off_raw, start=1)
    )
    for k, (hi, lo) in enumerate(zip(on, off), start=1):
        if lo <= hi:
            continue
        # Blame the threshold the file gave; the other one is a default it may not know.
        if off_raw is not None:
            raise r.fail("sensors", f"threshold_off[{k}]", lo,
                         f"above threshold_on[{k}] = {hi}; allowed 0..{hi} (hysteresis needs off <= on)")
        raise r.fail("sensors", f"threshold_on[{k}]", hi,
                     f"below the default threshold_off[{k}] = {lo}; allowed {lo}..{ADC_MAX}, "
                     "or give threshold_off too")

    pwm = []
    for move, default in zip(MOVES, d.pwm):
        raw = r.ints("drive", move, default, 2)
        if raw is None:
            pwm.append(tuple(default))
        else:
            pwm.append(tuple(
                r.check_int("drive", f"{move}[{i}]", v, -PWM_MAX, PWM_MAX) for i, v in enumerate(raw, start=1)
            ))

    capacity = tuple(
        r.integer("memory", name, default, 1, MAX_CAPACITY) for name, default in zip(TABLES, d.capacity)
    )
    if sum(capacity) > MAX_KB_WORDS:
        listed = ", ".join(f"{n} = {c}" for n, c in zip(TABLES, capacity))
        raise UsageError(
            f"{source}: [memory] {listed}: together {sum(capacity)} words; allowed at most {MAX_KB_WORDS} "
            f"(a saved knowledge base must fit one {KB_COPY_BYTES}-byte EEPROM copy)"
        )

    control = r.integer("timing", "control_period_ms", d.control_period_ms, *CONTROL_PERIOD_RANGE)
    telemetry = r.integer("timing", "telemetry_period_ms", d.telemetry_period_ms, *TELEMETRY_PERIOD_RANGE)

    config = FirmwareConfig(
        boot_mode=boot_mode, features=variant, conflict=conflict, target=target, seed=seed,
        timeout_ms=timeout_ms, control_period_ms=control, telemetry_period_ms=telemetry,
        threshold_on=on, threshold_off=off, pwm=tuple(pwm), capacity=capacity,  # type: ignore[arg-type]
    )
    try:
        config.validate()  # the image format's own checks, should this schema ever miss one
    except ConfigImageError as exc:
        raise UsageError(f"{source}: {exc}") from exc
    return config


def loads_config(text: str, source: str = "config") -> FirmwareConfig:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{source}: not valid TOML: {exc}") from exc
    return parse_config(doc, source)


def load_config(path: str | Path) -> FirmwareConfig:
    """Read and check a config file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"cannot read config file {path}: {getattr(exc, 'strerror', None) or exc}") from exc
    return loads_config(text, str(path))


# --- writing --------------------------------------------------------------------------


def _name_of(names: Mapping[str, int], value: int) -> str:
    for name, v in names.items():
        if v == value:
            return name
    return str(value)


def config_values(config: FirmwareConfig) -> dict[str, dict[str, Any]]:
    """The config as the file's sections and keys (the inverse of :func:`parse_config`)."""
    return {
        "learning": {
            "mode": _name_of(MODE_NAMES, config.boot_mode),
            "variant": variant_of_bits(config.features).canonical,
            "target": normalise(config.target),
            "seed": config.seed,
            "timeout_ms": config.timeout_ms,
            "conflict": _name_of(_names(ConflictPolicy), config.conflict),
        },
        "sensors": {"threshold_on": list(config.threshold_on), "threshold_off": list(config.threshold_off)},
        "drive": {move: list(pair) for move, pair in zip(MOVES, config.pwm)},
        "memory": dict(zip(TABLES, config.capacity)),
        "timing": {
            "control_period_ms": config.control_period_ms,
            "telemetry_period_ms": config.telemetry_period_ms,
        },
    }


def config_changes(old: FirmwareConfig, new: FirmwareConfig) -> list[tuple[str, str, str]]:
    """Every setting that differs, as (``section.key``, old value, new value) in the file's
    spelling and order, e.g. ``("learning.timeout_ms", "3000", "2000")``."""
    before, after = config_values(old), config_values(new)
    return [(f"{section}.{key}", _show(value), _show(after[section][key]))
            for section, values in before.items() for key, value in values.items()
            if value != after[section][key]]


FILE_HEADER = (
    "DJSM line-robot: the firmware's config.",
    "Check and compile it with `djsm config build FILE -o OUT.bin|OUT.hex`,",
    "put it on the robot with `djsm flash FILE --port DEVICE`.",
    "A key left out takes the value shown in `djsm config init`, the default.",
    "Every key, its unit and range: docs/config.md.",
)


def _comment(text: str, width: int = 88) -> list[str]:
    lines, line = [], "#"
    for word in text.split():
        if len(line) + 1 + len(word) > width and line != "#":
            lines.append(line)
            line = "#"
        line += " " + word
    lines.append(line)
    return lines


def format_config(config: FirmwareConfig, header: Sequence[str] = FILE_HEADER) -> str:
    """The config as a TOML file of this schema, a comment above every key."""
    docs = key_docs()
    out = [f"# {line}".rstrip() for line in header]
    for section, values in config_values(config).items():
        if out:
            out.append("")
        out.extend(_comment(SECTION_DOCS[section]))
        out.append(f"[{section}]")
        for key, value in values.items():
            out.extend(_comment(docs[(section, key)]))
            out.append(f"{key} = {_show(value)}")
    return "\n".join(out) + "\n"


# --- the compiled image on disk -------------------------------------------------------------

IMAGE_SUFFIXES = (".bin", ".hex")


def write_image(path: str | Path, image: bytes) -> None:
    """``.bin``: the raw image; ``.hex``: Intel HEX, the image at address 0 (its CFG_DATA offsets)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in IMAGE_SUFFIXES:
        raise UsageError(f"output {path}: name it .bin (raw image) or .hex (Intel HEX)")
    try:
        if suffix == ".bin":
            path.write_bytes(image)
        else:
            hexfile = IntelHex()
            hexfile.frombytes(image, offset=0)
            with path.open("w", encoding="ascii") as out:
                hexfile.write_hex_file(out)
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror}") from exc


def read_image_file(path: str | Path) -> bytes:
    """The image bytes of a ``.bin`` or ``.hex`` file."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".bin":
            return path.read_bytes()
        hexfile = IntelHex()
        hexfile.loadhex(str(path))
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc
    except IntelHexError as exc:
        raise UsageError(f"{path}: not a valid Intel HEX file: {exc}") from exc
    if hexfile.minaddr() != 0 or len(hexfile.segments()) != 1:
        raise UsageError(f"{path}: the image must be one block of bytes from address 0")
    return bytes(hexfile.tobinstr())


def load_any(path: str | Path) -> FirmwareConfig:
    """A config from a TOML file, or from a compiled ``.bin`` / ``.hex`` image (checked the same way)."""
    if Path(path).suffix.lower() not in IMAGE_SUFFIXES:
        return load_config(path)
    image = read_image_file(path)
    try:
        config = FirmwareConfig.from_image(image)
    except ConfigImageError as exc:
        raise UsageError(f"{path}: {exc}") from exc
    if config.to_image() != image:
        raise UsageError(f"{path}: the image is not in the canonical form this host writes")
    return config
