"""The config image of protocol/config_image.py: layout, round trip and every rejection.

Images are patched byte by byte here with ``struct`` and re-signed with ``zlib.crc32``
(not protocol.crc), so each check of a field runs past a valid CRC.
"""

from __future__ import annotations

import struct
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import IMAGE_SIZE, ConfigImageError, FirmwareConfig, NackCode, ProtocolError
from protocol.config_image import CONFIG_MAGIC, CONFIG_VERSION, TARGET_TEXT_SIZE

SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=150)

# The table of the config_image docstring: (offset, size, field).
LAYOUT = [
    (0, 4, "magic"),
    (4, 1, "version"),
    (5, 2, "length"),
    (7, 1, "boot_mode"),
    (8, 8, "features"),
    (16, 1, "conflict"),
    (17, 2, "target_table"),
    (19, 40, "target_text"),
    (59, 4, "seed"),
    (63, 2, "timeout_ms"),
    (65, 1, "control_period_ms"),
    (66, 2, "telemetry_period_ms"),
    (68, 8, "threshold_on"),
    (76, 8, "threshold_off"),
    (84, 16, "pwm"),
    (100, 8, "capacity"),
    (108, 4, "crc32"),
]
OFFSET = {name: off for off, _, name in LAYOUT}
SIGNED_END = 108

# A config where every field differs from the defaults.
SAMPLE = FirmwareConfig(
    boot_mode=2,
    features=1 << 32 | 1 << 5 | 0b101,  # inward, strict, ban, forward: both halves of the field
    conflict=3,
    target="NOT P1 AND (P2 OR P3)",
    seed=0xA1B2C3D4,
    timeout_ms=1234,
    control_period_ms=20,
    telemetry_period_ms=500,
    threshold_on=(700, 710, 720, 730),
    threshold_off=(300, 310, 320, 730),
    pwm=((200, 201), (-200, -201), (-50, 180), (180, -50)),
    capacity=(10, 20, 30, 1024),
)


def resign(image: bytes | bytearray) -> bytes:
    image = bytearray(image)
    image[SIGNED_END:] = struct.pack("<I", zlib.crc32(bytes(image[:SIGNED_END])))
    return bytes(image)


def patched(image: bytes, offset: int, fmt: str, *values) -> bytes:
    out = bytearray(image)
    struct.pack_into(fmt, out, offset, *values)
    return resign(out)


def rejected(image: bytes) -> ConfigImageError:
    with pytest.raises(ConfigImageError) as info:
        FirmwareConfig.from_image(image)
    assert isinstance(info.value, ProtocolError)
    return info.value


# --- layout ---------------------------------------------------------------------------


def test_layout_table_is_contiguous_and_matches_image_size():
    pos = 0
    for off, size, _ in LAYOUT:
        assert off == pos
        pos += size
    assert pos == IMAGE_SIZE == 112
    assert len(FirmwareConfig().to_image()) == IMAGE_SIZE


def test_every_field_sits_at_its_documented_offset():
    img = SAMPLE.to_image()
    assert img[0:4] == b"DJCF" == CONFIG_MAGIC
    assert img[4] == 3 == CONFIG_VERSION
    assert struct.unpack_from("<H", img, 5) == (112,)
    assert img[7] == 2 and struct.unpack_from("<Q", img, 8) == (SAMPLE.features,) and img[16] == 3
    # NOT P1 AND (P2 OR P3): masks with bit0 clear and bit1 or bit2 set.
    assert struct.unpack_from("<H", img, 17) == (0x5454,)
    text = b"NOT P1 AND (P2 OR P3)"
    assert img[19:59] == text + bytes(TARGET_TEXT_SIZE - len(text))
    assert struct.unpack_from("<I", img, 59) == (0xA1B2C3D4,)
    assert struct.unpack_from("<H", img, 63) == (1234,)
    assert img[65] == 20
    assert struct.unpack_from("<H", img, 66) == (500,)
    assert struct.unpack_from("<4H", img, 68) == (700, 710, 720, 730)
    assert struct.unpack_from("<4H", img, 76) == (300, 310, 320, 730)
    assert struct.unpack_from("<8h", img, 84) == (200, 201, -200, -201, -50, 180, 180, -50)
    assert struct.unpack_from("<4H", img, 100) == (10, 20, 30, 1024)
    assert struct.unpack_from("<I", img, 108) == (zlib.crc32(img[:108]),)


def test_default_round_trip():
    cfg = FirmwareConfig()
    img = cfg.to_image()
    assert FirmwareConfig.from_image(img) == cfg
    assert FirmwareConfig.from_image(img).to_image() == img
    assert struct.unpack_from("<H", img, 17) == (cfg.target_table,)


def test_sample_round_trip():
    assert FirmwareConfig.from_image(SAMPLE.to_image()) == SAMPLE


def test_target_text_is_stored_normalised():
    cfg = FirmwareConfig(target="  p1   or\tP2 ")
    back = FirmwareConfig.from_image(cfg.to_image())
    assert back.target == "p1 or P2"
    assert back.target_table == cfg.target_table == 0xEEEE


def test_target_of_exactly_40_characters_fits():
    text = "P1 OR P2 OR P3 OR P4 OR P1 OR P2 OR (P3)"
    assert len(text) == 40
    cfg = FirmwareConfig(target=text)
    assert FirmwareConfig.from_image(cfg.to_image()).target == text


targets = st.sampled_from(["P1", "P2", "NOT P3", "P1 AND P2", "P1 OR P2 OR P3 OR P4", "TRUE", "FALSE", "!(p4 | p1)"])


@st.composite
def valid_configs(draw) -> FirmwareConfig:
    on = draw(st.tuples(*[st.integers(0, 1023)] * 4))
    off = tuple(draw(st.integers(0, v)) for v in on)
    side = st.integers(-255, 255)
    return FirmwareConfig(
        boot_mode=draw(st.integers(0, 3)),
        features=draw(st.sampled_from([0, 0b1, 0b11, 0b1111101, 0b11_1111_1111_1111_1101, 1 << 32 | 1 << 5])),
        conflict=draw(st.integers(0, 3)),
        target=draw(targets),
        seed=draw(st.integers(0, 0xFFFFFFFF)),
        timeout_ms=draw(st.integers(50, 60000)),
        control_period_ms=draw(st.integers(1, 100)),
        telemetry_period_ms=draw(st.integers(0, 60000)),
        threshold_on=on,
        threshold_off=off,
        pwm=tuple(draw(st.tuples(side, side)) for _ in range(4)),
        capacity=draw(st.tuples(*[st.integers(1, 1024)] * 4)),
    )


@SETTINGS
@given(cfg=valid_configs())
def test_random_valid_configs_round_trip(cfg):
    img = cfg.to_image()
    assert len(img) == IMAGE_SIZE
    assert struct.unpack_from("<I", img, 108) == (zlib.crc32(img[:108]),)
    assert FirmwareConfig.from_image(img) == cfg


# --- damage ---------------------------------------------------------------------------


def test_every_single_bit_flip_is_rejected():
    img = SAMPLE.to_image()
    for i in range(len(img)):
        for bit in range(8):
            bad = bytearray(img)
            bad[i] ^= 1 << bit
            err = rejected(bytes(bad))
            if i < OFFSET["boot_mode"]:
                assert err.nack == NackCode.BAD_IMAGE, (i, bit)  # magic, version, length
            elif i >= OFFSET["crc32"]:
                assert err.nack == NackCode.BAD_CRC, (i, bit)
            else:
                assert err.nack in (NackCode.BAD_CRC, NackCode.BAD_IMAGE), (i, bit)


def test_flipped_field_bit_is_bad_crc():
    img = bytearray(SAMPLE.to_image())
    img[OFFSET["timeout_ms"]] ^= 0x01
    assert rejected(bytes(img)).nack == NackCode.BAD_CRC
    assert "CRC" in str(rejected(bytes(img)))


@pytest.mark.parametrize(
    "offset, value",
    [(0, b"DJCE"), (0, b"djcf"), (0, b"\x00\x00\x00\x00")],
)
def test_wrong_magic_is_bad_image(offset, value):
    img = bytearray(SAMPLE.to_image())
    img[offset : offset + 4] = value
    err = rejected(resign(img))
    assert err.nack == NackCode.BAD_IMAGE and "magic" in str(err)


@pytest.mark.parametrize("version", [0, 1, 2, 4, 255])
def test_wrong_version_is_bad_image(version):
    err = rejected(patched(SAMPLE.to_image(), 4, "<B", version))
    assert err.nack == NackCode.BAD_IMAGE and "version" in str(err)


@pytest.mark.parametrize("version, was", [(1, "variant number"), (2, "32-bit feature field")])
def test_an_older_version_says_what_it_was_and_to_flash_again(version, was):
    err = rejected(patched(SAMPLE.to_image(), 4, "<B", version))
    assert was in str(err) and "flash the config again" in str(err)


@pytest.mark.parametrize("length", [0, 108, 110, 0xFFFF])
def test_wrong_length_field_is_bad_image(length):
    err = rejected(patched(SAMPLE.to_image(), 5, "<H", length))
    assert err.nack == NackCode.BAD_IMAGE and "length" in str(err)


@pytest.mark.parametrize("size", [0, 1, 6, 7, 50, 108, 110, 200])
def test_wrong_image_size_is_bad_image(size):
    img = SAMPLE.to_image()
    data = (img + bytes(200))[:size]
    if size > IMAGE_SIZE:
        data = resign(img) + bytes(size - IMAGE_SIZE)
    assert rejected(data).nack == NackCode.BAD_IMAGE


OUT_OF_RANGE = [
    # (name, offset, struct format, value, text the message must name)
    ("boot_mode 4", 7, "<B", 4, "boot_mode"),
    ("features bit 41", 8, "<Q", 1 << 41, "features"),
    ("features bit 63", 8, "<Q", 1 << 63, "features"),
    ("away without patient", 8, "<Q", 1 << 31, "patient"),
    ("passed without patient", 8, "<Q", 1 << 37, "patient"),
    ("grounded without passed", 8, "<Q", 1 << 38 | 1 << 19 | 1 << 8, "passed"),
    ("inward without strict", 8, "<Q", 1 << 32, "strict"),
    ("chase without strict", 8, "<Q", 1 << 33, "strict"),
    ("vertex without strict", 8, "<Q", 1 << 34, "strict"),
    ("seek without untried", 8, "<Q", 1 << 35, "untried"),
    ("carry without untried", 8, "<Q", 1 << 39, "untried"),
    ("onward without closed", 8, "<Q", 1 << 40, "closed"),
    ("hold without crossing", 8, "<Q", 1 << 17 | 1 << 10, "crossing"),
    ("conflict 4", 16, "<B", 4, "conflict"),
    ("target_table", 17, "<H", 0x1234, "target_table"),
    ("timeout 49", 63, "<H", 49, "timeout_ms"),
    ("timeout 60001", 63, "<H", 60001, "timeout_ms"),
    ("control period 0", 65, "<B", 0, "control_period_ms"),
    ("control period 101", 65, "<B", 101, "control_period_ms"),
    ("telemetry 60001", 66, "<H", 60001, "telemetry_period_ms"),
    ("threshold_on[1] 1024", 68, "<H", 1024, "threshold_on[1]"),
    ("threshold_on[4] 65535", 74, "<H", 0xFFFF, "threshold_on[4]"),
    ("threshold_off[2] 1024", 78, "<H", 1024, "threshold_off[2]"),
    ("threshold_off[3] above on", 80, "<H", 721, "threshold_off[3]"),
    ("pwm F left 256", 84, "<h", 256, "pwm[F].left"),
    ("pwm B right -256", 90, "<h", -256, "pwm[B].right"),
    ("pwm R right 32767", 98, "<h", 32767, "pwm[R].right"),
    ("capacity 0", 100, "<H", 0, "capacity.examples_pos"),
    ("capacity 1025", 106, "<H", 1025, "capacity.hypotheses_neg"),
]


@pytest.mark.parametrize(
    "offset, fmt, value, field", [c[1:] for c in OUT_OF_RANGE], ids=[c[0] for c in OUT_OF_RANGE]
)
def test_out_of_range_field_with_valid_crc_is_bad_image(offset, fmt, value, field):
    img = SAMPLE.to_image()
    bad = patched(img, offset, fmt, value)
    assert zlib.crc32(bad[:108]) == struct.unpack_from("<I", bad, 108)[0]
    err = rejected(bad)
    assert err.nack == NackCode.BAD_IMAGE
    assert field in str(err)


@pytest.mark.parametrize(
    "text",
    [b"P5", b"P1 AND", b"", b"P1\x00P2", b"P1 \x80", b"(P1"],
    ids=["P5", "dangling AND", "empty", "embedded NUL", "non-ASCII", "open paren"],
)
def test_bad_target_text_with_valid_crc_is_bad_image(text):
    img = bytearray(SAMPLE.to_image())
    img[19:59] = text + bytes(40 - len(text))
    err = rejected(resign(img))
    assert err.nack == NackCode.BAD_IMAGE


def test_target_table_must_match_the_text():
    # "P2" with the table of "P3": well-formed, but T would not be what the text says.
    img = FirmwareConfig(target="P2").to_image()
    err = rejected(patched(img, 17, "<H", 0xF0F0))
    assert err.nack == NackCode.BAD_IMAGE and "target_table" in str(err)


def test_patch_back_to_valid_is_accepted():
    # The patching helper itself: restoring a field and re-signing gives a valid image.
    img = SAMPLE.to_image()
    assert patched(img, 63, "<H", 1234) == img
    assert FirmwareConfig.from_image(patched(img, 63, "<H", 60000)).timeout_ms == 60000


# --- validation before an image is built ----------------------------------------------

BAD_CONFIGS = [
    ("boot_mode", dict(boot_mode=4)),
    ("features", dict(features=1 << 41)),
    ("features", dict(features=1 << 64)),
    ("needs", dict(features=1 << 7)),
    ("conflict", dict(conflict=-1)),
    ("target", dict(target="P1 XOR P2")),
    ("target", dict(target="P1 OR P2 OR P3 OR P4 OR P1 OR P2 OR P3 OR P4")),  # 44 characters
    ("seed", dict(seed=2**32)),
    ("seed", dict(seed=-1)),
    ("timeout_ms", dict(timeout_ms=10)),
    ("control_period_ms", dict(control_period_ms=0)),
    ("telemetry_period_ms", dict(telemetry_period_ms=-1)),
    ("threshold_on[2]", dict(threshold_on=(600, 1024, 600, 600))),
    ("threshold_off[1]", dict(threshold_off=(601, 400, 400, 400))),
    ("threshold_on", dict(threshold_on=(600, 600, 600))),
    ("pwm[L].right", dict(pwm=((0, 0), (0, 0), (0, 300), (0, 0)))),
    ("pwm", dict(pwm=((0, 0),) * 3)),
    ("capacity.examples_neg", dict(capacity=(1, 0, 1, 1))),
]


@pytest.mark.parametrize("field, change", BAD_CONFIGS, ids=[f"{f}-{i}" for i, (f, _) in enumerate(BAD_CONFIGS)])
def test_invalid_config_is_refused_before_building(field, change):
    cfg = FirmwareConfig().replace(**change)
    with pytest.raises(ConfigImageError) as info:
        cfg.to_image()
    assert info.value.nack == NackCode.BAD_IMAGE
    assert field in str(info.value)
