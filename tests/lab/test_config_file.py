"""The TOML config file: the shipped example, round trips, and one clear error per bad key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import memory_map as mm
from host.errors import HostError, UsageError
from host.lab import config_file as cf
from host.lab.presets import parse_variant, presets
from protocol import feature_bits
from protocol import ConfigImageError, ConflictPolicy, FirmwareConfig, Mode
from paths import REPO

EXAMPLE = REPO / "examples" / "robot.toml"
SETTINGS = settings(derandomize=True, database=None, deadline=None, max_examples=60)

# Every field differs from the factory defaults.
SAMPLE = FirmwareConfig(
    boot_mode=Mode.WORK, conflict=ConflictPolicy.VOTE, target="not p1 and (P2 | p3)", seed=0xA1B2C3D4,
    timeout_ms=1234, control_period_ms=20, telemetry_period_ms=0, threshold_on=(700, 710, 720, 730),
    threshold_off=(300, 310, 320, 730), pwm=((200, 201), (-200, -201), (-50, 180), (180, -50)),
    capacity=(10, 20, 30, 40),
)


def test_example_file_is_the_defaults_with_the_variant_of_djsm_run() -> None:
    config = cf.load_config(EXAMPLE)
    assert config == cf.loads_config("") == FirmwareConfig(features=parse_variant("default").bits)
    assert config.to_image() == cf.loads_config("").to_image()


def test_example_file_documents_every_key_with_its_range() -> None:
    lines = EXAMPLE.read_text().splitlines()
    for section, keys in cf.SCHEMA.items():
        start = lines.index(f"[{section}]")
        for key in keys:
            at = next(i for i in range(start, len(lines)) if lines[i].startswith(f"{key} = "))
            comment = []
            i = at - 1
            while lines[i].startswith("#"):
                comment.insert(0, lines[i])
                i -= 1
            text = " ".join(comment)
            assert comment, f"[{section}] {key} has no comment"
            # A range "lo..hi" or a list of the allowed words.
            assert re.search(r"\d\.\.|\.\.\d|\"\w+\"|P1\.\.P4", text), (section, key, text)


def test_format_reads_back_as_the_same_image() -> None:
    text = cf.format_config(SAMPLE)
    assert cf.loads_config(text).to_image() == SAMPLE.to_image()
    assert 'target = "NOT P1 AND (P2 | P3)"' not in text  # stored as written, only spaces normalised
    assert 'target = "not p1 and (P2 | p3)"' in text


@st.composite
def configs(draw: st.DrawFn) -> FirmwareConfig:
    on = draw(st.lists(st.integers(0, 1023), min_size=4, max_size=4))
    off = [draw(st.integers(0, v)) for v in on]
    pwm = tuple(tuple(draw(st.lists(st.integers(-255, 255), min_size=2, max_size=2))) for _ in range(4))
    cap = draw(st.lists(st.integers(1, 45), min_size=4, max_size=4))
    return FirmwareConfig(
        boot_mode=draw(st.sampled_from(list(Mode))), features=draw(st.sampled_from([feature_bits(p.features) for p in presets()])),
        conflict=draw(st.sampled_from(list(ConflictPolicy))),
        target=draw(st.sampled_from(["P1", "P2 OR P3", "!P4 & (P1 | P2)", "TRUE", "false"])),
        seed=draw(st.integers(0, 0xFFFFFFFF)), timeout_ms=draw(st.integers(50, 60000)),
        control_period_ms=draw(st.integers(1, 100)), telemetry_period_ms=draw(st.integers(0, 60000)),
        threshold_on=tuple(on), threshold_off=tuple(off), pwm=pwm, capacity=tuple(cap),  # type: ignore[arg-type]
    )


@SETTINGS
@given(configs())
def test_any_valid_config_round_trips_through_toml(config: FirmwareConfig) -> None:
    assert cf.loads_config(cf.format_config(config)).to_image() == config.to_image()


def test_keys_left_out_take_the_defaults() -> None:
    # The variant left out is djsm run's: the default preset, not the factory image's paper.
    default = parse_variant("default").bits
    config = cf.loads_config("[learning]\nseed = 5\n[drive]\nF = [100, 90]\n")
    assert config == FirmwareConfig(seed=5, features=default, pwm=((100, 90),) + FirmwareConfig().pwm[1:])
    assert cf.loads_config("") == FirmwareConfig(features=default) != FirmwareConfig()


BAD = [
    # (file text, what the one message must contain)
    ("[learning]\nseed = -1", ["[learning] seed = -1", "0..4294967295"]),
    ("[learning]\nseed = 4294967296", ["seed = 4294967296", "0..4294967295"]),
    ("[learning]\nseed = 1.5", ["seed = 1.5", "whole number"]),
    ("[learning]\nseed = true", ["seed = true", "whole number"]),
    ("[learning]\ntimeout_ms = 49", ["timeout_ms = 49", "50..60000"]),
    ("[learning]\nmode = \"fly\"", ["mode = \"fly\"", "\"idle\"", "\"work\""]),
    ("[learning]\nvariant = \"best\"", ["variant 'best'", "presets: default, paper", "djsm variants"]),
    ("[learning]\nvariant = \"paper+hold\"", ["'hold' needs 'crossing'"]),
    ("[learning]\nvariant = 3", ["variant = 3", "in quotes"]),
    ("[learning]\nconflict = 3", ["conflict = 3", "\"specific\""]),
    ("[learning]\ntarget = \"P1 AND (P2\"", ["[learning] target 'P1 AND (P2'", "expected ')'"]),
    ("[learning]\ntarget = \"P5\"", ["target 'P5'", "P1..P4"]),
    ("[learning]\ntarget = 2", ["target = 2", "expression"]),
    ("[learning]\ntarget = \"" + " OR ".join(["P1"] * 9) + "\"", ["at most 40"]),
    ("[sensors]\nthreshold_on = [600, 600, 1024, 600]", ["threshold_on[3] = 1024", "0..1023"]),
    ("[sensors]\nthreshold_on = [600, 600]", ["threshold_on = [600, 600]", "list of 4"]),
    ("[sensors]\nthreshold_off = [400, 700, 400, 400]", ["threshold_off[2] = 700", "0..600", "off <= on"]),
    ("[sensors]\nthreshold_on = [600, 300, 600, 600]", ["threshold_on[2] = 300", "threshold_off[2] = 400"]),
    ("[drive]\nL = [0, 256]", ["[drive] L[2] = 256", "-255..255"]),
    ("[drive]\nR = 150", ["R = 150", "list of 2"]),
    ("[memory]\nexamples_pos = 0", ["examples_pos = 0", "1..1024"]),
    ("[memory]\nhypotheses_pos = 100", ["hypotheses_pos = 100", "182", "384-byte"]),
    ("[timing]\ncontrol_period_ms = 101", ["control_period_ms = 101", "1..100"]),
    ("[timing]\ntelemetry_period_ms = -5", ["telemetry_period_ms = -5", "0..60000"]),
    ("[learnin]\nseed = 1", ["unknown section [learnin]", "[learning]"]),
    ("[learning]\nsed = 1", ["unknown key 'sed'", "seed"]),
    ("seed = 3", ["'seed' outside any section", "[learning]"]),
    ("[learning]\nseed = = 3\n", ["not valid TOML", "line 2"]),
]


@pytest.mark.parametrize("text, expected", BAD, ids=[b[0].replace("\n", " ") for b in BAD])
def test_a_bad_file_is_one_clear_message(text: str, expected: list[str]) -> None:
    with pytest.raises(UsageError) as info:
        cf.loads_config(text, "robot.toml")
    message = str(info.value)
    assert isinstance(info.value, HostError)
    assert message.startswith("robot.toml: ")
    assert "\n" not in message
    for part in expected:
        assert part in message, (part, message)


def test_a_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(UsageError, match=r"cannot read config file .*nope\.toml"):
        cf.load_config(tmp_path / "nope.toml")


INT_KEYS = [
    ("learning", "seed", cf.SEED_RANGE, "seed"),
    ("learning", "timeout_ms", cf.TIMEOUT_RANGE, "timeout_ms"),
    ("timing", "control_period_ms", cf.CONTROL_PERIOD_RANGE, "control_period_ms"),
    ("timing", "telemetry_period_ms", cf.TELEMETRY_PERIOD_RANGE, "telemetry_period_ms"),
]


@pytest.mark.parametrize("section, key, bounds, field", INT_KEYS, ids=[k[1] for k in INT_KEYS])
def test_file_ranges_are_the_image_ranges(section: str, key: str, bounds: tuple[int, int], field: str) -> None:
    """What the file allows is exactly what the image format allows: nothing gets past to a NACK."""
    lo, hi = bounds
    for value in (lo, hi):
        cf.loads_config(f"[{section}]\n{key} = {value}\n")
        FirmwareConfig().replace(**{field: value}).validate()
    for value in (lo - 1, hi + 1):
        with pytest.raises(UsageError):
            cf.loads_config(f"[{section}]\n{key} = {value}\n")
        with pytest.raises(ConfigImageError):
            FirmwareConfig().replace(**{field: value}).validate()


def test_capacity_limit_is_the_firmware_budget() -> None:
    """The host's 182-word rule says exactly what the firmware's memory budget says."""
    for caps in [(32, 32, 56, 56), (45, 45, 46, 46), (45, 45, 46, 47), (1, 1, 1, 179), (1, 1, 1, 180),
                 (182, 0, 0, 0), (100, 100, 100, 100), (1, 1, 1, 1)]:
        fits = sum(caps) <= cf.MAX_KB_WORDS
        assert (mm.check_budget(caps) is None) == fits, caps
    assert mm.kb_copy_size((cf.MAX_KB_WORDS, 0, 0, 0)) == mm.KB_SLOT_SIZE == cf.KB_COPY_BYTES
