"""The firmware config and its binary image, the bytes that CFG_* uploads.

Image layout (construct, little-endian), version 3.  Each older version is refused,
and ``djsm flash`` writes a version 3: version 1 had a variant number where the feature
bits are, version 2 a 32-bit feature field, full once ``away`` took bit 31.

=======  ====  ==================  ==============================================
offset   size  field               meaning, unit, range
=======  ====  ==================  ==============================================
0        4     magic               b"DJCF"
4        1     version             3
5        2     length              whole image in bytes, CRC included
7        1     boot_mode           mode after boot, 0..3 (:class:`Mode`)
8        8     features            DJSM feature switches, one bit each
                                   (:mod:`protocol.features`); 0 = the paper's method
16       1     conflict            conflict policy (:class:`ConflictPolicy`)
17       2     target_table        T(S) truth table, bit m = T(seen-mask m)
19       40    target_text         the expression, ASCII, NUL padded
59       4     seed                RNG seed (xorshift32; 0 is replaced by a constant)
63       2     timeout_ms          hold timeout of rule 5, ms, 50..60000
65       1     control_period_ms   control period, ms, 1..100
66       2     telemetry_period_ms period of unasked TELEMETRY, ms, 0 (off)..60000
68       8     threshold_on[4]     ADC above which sensor k starts seeing, 0..1023
76       8     threshold_off[4]    ADC below which it stops seeing, <= threshold_on
84       16    pwm[4]              (left, right) i16 per move F, B, L, R, -255..255
100      8     capacity[4]         table sizes: P(+), P(-) examples; (+), (-) hyps
108      4     crc32               zlib CRC-32 of bytes 0..107
=======  ====  ==================  ==============================================
"""

from __future__ import annotations

import dataclasses
from typing import Any

import construct as cs

from .crc import crc32
from .enums import ConflictPolicy, Mode, NackCode
from .features import check_features
from .errors import ConfigImageError, TargetExpressionError
from .limits import ADC_MAX, PWM_MAX
from .target import compile_target, normalise

CONFIG_MAGIC = b"DJCF"
CONFIG_VERSION = 3
#: What each refused older version was, for the error that asks to flash again.
_OLD_VERSIONS = {1: "a variant number where the feature bits are", 2: "a 32-bit feature field"}
TARGET_TEXT_SIZE = 40
MAX_CAPACITY = 1024

_Fields = cs.Struct(
    "boot_mode" / cs.Int8ul,
    "features" / cs.Int64ul,
    "conflict" / cs.Int8ul,
    "target_table" / cs.Int16ul,
    "target_text" / cs.PaddedString(TARGET_TEXT_SIZE, "ascii"),
    "seed" / cs.Int32ul,
    "timeout_ms" / cs.Int16ul,
    "control_period_ms" / cs.Int8ul,
    "telemetry_period_ms" / cs.Int16ul,
    "threshold_on" / cs.Array(4, cs.Int16ul),
    "threshold_off" / cs.Array(4, cs.Int16ul),
    "pwm" / cs.Array(4, cs.Array(2, cs.Int16sl)),
    "capacity" / cs.Array(4, cs.Int16ul),
)

_Header = cs.Struct(
    "magic" / cs.Bytes(4),
    "version" / cs.Int8ul,
    "length" / cs.Int16ul,
)

ConfigImage = cs.Struct(
    "signed" / cs.RawCopy(cs.Struct("header" / _Header, "fields" / _Fields)),
    "crc32" / cs.Checksum(cs.Int32ul, lambda data: crc32(data), cs.this.signed.data),
)

IMAGE_SIZE = ConfigImage.sizeof()


@dataclasses.dataclass(frozen=True)
class FirmwareConfig:
    """Every setting of the firmware; the defaults are the factory image."""

    boot_mode: int = Mode.IDLE
    #: Feature switches (:mod:`protocol.features`); 0 is the paper's method.
    features: int = 0
    conflict: int = ConflictPolicy.SPECIFIC
    target: str = "P2"
    seed: int = 1
    timeout_ms: int = 2000
    control_period_ms: int = 10
    telemetry_period_ms: int = 1000
    threshold_on: tuple[int, int, int, int] = (600, 600, 600, 600)
    threshold_off: tuple[int, int, int, int] = (400, 400, 400, 400)
    pwm: tuple[tuple[int, int], ...] = ((150, 150), (-150, -150), (0, 150), (150, 0))
    capacity: tuple[int, int, int, int] = (32, 32, 56, 56)

    @property
    def target_table(self) -> int:
        return compile_target(self.target)

    def replace(self, **changes: Any) -> "FirmwareConfig":
        return dataclasses.replace(self, **changes)

    def validate(self) -> None:
        """ConfigImageError(BAD_IMAGE) naming the first field out of its range."""
        _enum("boot_mode", self.boot_mode, Mode)
        check_features(self.features)
        _enum("conflict", self.conflict, ConflictPolicy)
        try:
            compile_target(self.target)
        except TargetExpressionError as exc:
            raise ConfigImageError(str(exc), NackCode.BAD_IMAGE) from exc
        text = normalise(self.target)
        if len(text) > TARGET_TEXT_SIZE or not text.isascii():
            raise ConfigImageError(
                f"target {text!r}: at most {TARGET_TEXT_SIZE} ASCII characters", NackCode.BAD_IMAGE
            )
        _range("seed", self.seed, 0, 0xFFFFFFFF)
        _range("timeout_ms", self.timeout_ms, 50, 60000)
        _range("control_period_ms", self.control_period_ms, 1, 100)
        _range("telemetry_period_ms", self.telemetry_period_ms, 0, 60000)
        for name, values in (("threshold_on", self.threshold_on), ("threshold_off", self.threshold_off)):
            _count(name, values, 4)
            for k, v in enumerate(values, start=1):
                _range(f"{name}[{k}]", v, 0, ADC_MAX)
        for k, (on, off) in enumerate(zip(self.threshold_on, self.threshold_off), start=1):
            if off > on:
                raise ConfigImageError(
                    f"threshold_off[{k}]={off} is above threshold_on[{k}]={on}; "
                    "hysteresis needs off <= on",
                    NackCode.BAD_IMAGE,
                )
        _count("pwm", self.pwm, 4)
        for move, pair in zip("FBLR", self.pwm):
            _count(f"pwm[{move}]", pair, 2)
            for side, v in zip(("left", "right"), pair):
                _range(f"pwm[{move}].{side}", v, -PWM_MAX, PWM_MAX)
        _count("capacity", self.capacity, 4)
        for name, v in zip(("examples_pos", "examples_neg", "hypotheses_pos", "hypotheses_neg"), self.capacity):
            _range(f"capacity.{name}", v, 1, MAX_CAPACITY)

    def to_image(self) -> bytes:
        """The binary image (validated first)."""
        self.validate()
        fields = {
            "boot_mode": int(self.boot_mode),
            "features": int(self.features),
            "conflict": int(self.conflict),
            "target_table": self.target_table,
            "target_text": normalise(self.target),
            "seed": self.seed,
            "timeout_ms": self.timeout_ms,
            "control_period_ms": self.control_period_ms,
            "telemetry_period_ms": self.telemetry_period_ms,
            "threshold_on": list(self.threshold_on),
            "threshold_off": list(self.threshold_off),
            "pwm": [list(p) for p in self.pwm],
            "capacity": list(self.capacity),
        }
        header = {"magic": CONFIG_MAGIC, "version": CONFIG_VERSION, "length": IMAGE_SIZE}
        return ConfigImage.build({"signed": {"value": {"header": header, "fields": fields}}})

    @classmethod
    def from_image(cls, image: bytes) -> "FirmwareConfig":
        """Parse and check an image: BAD_CRC for a damaged one, BAD_IMAGE for a wrong one."""
        if len(image) < 7:
            raise ConfigImageError(f"config image of {len(image)} bytes is too short", NackCode.BAD_IMAGE)
        try:
            header = _Header.parse(image)
        except cs.ConstructError as exc:
            raise ConfigImageError("config image header unreadable", NackCode.BAD_IMAGE) from exc
        if header.magic != CONFIG_MAGIC:
            raise ConfigImageError(
                f"config image magic {header.magic!r}; expected {CONFIG_MAGIC!r}", NackCode.BAD_IMAGE
            )
        if header.version != CONFIG_VERSION:
            was = _OLD_VERSIONS.get(header.version)
            raise ConfigImageError(
                f"config image version {header.version}; this firmware reads version {CONFIG_VERSION}"
                + (f" (version {header.version} had {was}: flash the config again)" if was else ""),
                NackCode.BAD_IMAGE,
            )
        if header.length != IMAGE_SIZE or len(image) != IMAGE_SIZE:
            raise ConfigImageError(
                f"config image length {header.length} (got {len(image)} bytes); expected {IMAGE_SIZE}",
                NackCode.BAD_IMAGE,
            )
        # The CRC first: a damaged image is BAD_CRC even where its bytes would not parse.
        if crc32(image[:-4]) != int.from_bytes(image[-4:], "little"):
            raise ConfigImageError("config image CRC-32 does not match its contents", NackCode.BAD_CRC)
        try:
            parsed = ConfigImage.parse(image)
        except (cs.ConstructError, UnicodeDecodeError) as exc:
            raise ConfigImageError(f"config image unreadable: {exc}", NackCode.BAD_IMAGE) from exc
        f = parsed.signed.value.fields
        config = cls(
            boot_mode=f.boot_mode,
            features=f.features,
            conflict=f.conflict,
            target=f.target_text,
            seed=f.seed,
            timeout_ms=f.timeout_ms,
            control_period_ms=f.control_period_ms,
            telemetry_period_ms=f.telemetry_period_ms,
            threshold_on=tuple(f.threshold_on),
            threshold_off=tuple(f.threshold_off),
            pwm=tuple(tuple(p) for p in f.pwm),
            capacity=tuple(f.capacity),
        )
        config.validate()
        if config.target_table != f.target_table:
            raise ConfigImageError(
                f"target_table 0x{f.target_table:04X} does not match target {config.target!r}",
                NackCode.BAD_IMAGE,
            )
        return config


def _range(name: str, value: int, lo: int, hi: int) -> None:
    if not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigImageError(f"{name}={value!r} out of range; allowed {lo}..{hi}", NackCode.BAD_IMAGE)


def _count(name: str, values: Any, n: int) -> None:
    if len(values) != n:
        raise ConfigImageError(f"{name} has {len(values)} values; expected {n}", NackCode.BAD_IMAGE)


def _enum(name: str, value: int, enum: type) -> None:
    try:
        enum(value)
    except ValueError:
        allowed = ", ".join(f"{m.value} ({m.name.lower()})" for m in enum)
        raise ConfigImageError(f"{name}={value!r} is not one of {allowed}", NackCode.BAD_IMAGE) from None
