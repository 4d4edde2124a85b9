"""``djsm config init|build|show`` and ``djsm flash``, as a user runs them.

The robot is the firmware model as its own process on one end of a pair of real ptys
joined like a serial cable (tests/nullmodem.py); the command opens the other end by its
device path.  The first tests run the command as a process (exit code, the one-line
error); the rest call ``host.cli.main`` in this process to save interpreter starts.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from intelhex import IntelHex  # type: ignore[import-untyped]

from host import cli
from host.lab.config_file import load_config, loads_config
from host.lab.presets import parse_variant
from host.runtime.firmware_process import Command
from nullmodem import Robot
from protocol import IMAGE_SIZE, FirmwareConfig, crc32
from paths import REPO, RING

EXAMPLE = REPO / "examples" / "robot.toml"
DJSM = [sys.executable, "-m", "host.cli"]
CUSTOM = """\
[learning]
mode = "work"
target = "p1 or p2"
seed = 99
[drive]
L = [-20, 160]
[memory]
hypotheses_neg = 40
"""


def djsm(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*DJSM, *args], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)


def crc_of(config: FirmwareConfig) -> int:
    return crc32(config.to_image()[:-4])


@pytest.fixture
def robot(tmp_path: Path, firmware_command: Command | None) -> Iterator[Robot]:
    r = Robot(tmp_path / "robot.flash", firmware_command)
    yield r
    r.close()


def test_build_writes_the_image_as_bin_and_as_intel_hex(tmp_path: Path) -> None:
    p = djsm("config", "build", str(EXAMPLE), "-o", str(tmp_path / "robot.bin"))
    assert p.returncode == 0, p.stderr
    example = FirmwareConfig(features=parse_variant("default").bits)  # the file's defaults
    image = example.to_image()
    assert (tmp_path / "robot.bin").read_bytes() == image
    assert f"{IMAGE_SIZE} bytes, config CRC 0x{crc_of(example):08X}" in p.stdout
    assert cli.main(["config", "build", str(EXAMPLE), "-o", str(tmp_path / "robot.hex")]) == 0
    hexfile = IntelHex(str(tmp_path / "robot.hex"))
    assert (hexfile.minaddr(), hexfile.maxaddr()) == (0, len(image) - 1)
    assert bytes(hexfile.tobinstr()) == image


def test_a_bad_file_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[sensors]\nthreshold_off = [400, 400, 700, 400]\n")
    p = djsm("config", "build", str(bad), "-o", str(tmp_path / "out.bin"))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1, p.stderr
    assert "[sensors] threshold_off[3] = 700" in p.stderr and "allowed 0..600" in p.stderr
    assert not (tmp_path / "out.bin").exists()
    assert cli.main(["config", "build", str(EXAMPLE), "-o", str(tmp_path / "out.txt")]) == 2
    assert not (tmp_path / "out.txt").exists()


def test_init_writes_the_documented_defaults(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new.toml"
    assert cli.main(["config", "init", "-o", str(out)]) == 0
    assert load_config(out) == FirmwareConfig(features=parse_variant("default").bits)
    assert out.read_text() == EXAMPLE.read_text()
    assert cli.main(["config", "init", "-o", str(out)]) == 2  # never over an existing file
    assert "exists" in capsys.readouterr().err


def test_flash_uploads_verifies_and_config_show_reads_it_back(robot: Robot, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    config_path = tmp_path / "robot.toml"
    config_path.write_text(CUSTOM)
    want = load_config(config_path)
    p = djsm("flash", str(config_path), "--port", robot.port)
    assert p.returncode == 0, p.stderr
    assert f"runs config CRC 0x{crc_of(want):08X} (was 0x{crc_of(FirmwareConfig()):08X})" in p.stdout
    assert "read back and verified" in p.stdout and "flash: ok" in p.stdout
    assert "uploading" in p.stderr and f"{IMAGE_SIZE}/{IMAGE_SIZE}" in p.stderr  # the progress bar

    assert cli.main(["config", "show", "--port", robot.port]) == 0
    shown = capsys.readouterr().out
    assert f"config CRC 0x{crc_of(want):08X}" in shown
    assert loads_config(shown) == want  # what show prints reads back as the same config

    # After a power cycle the robot runs the flashed config.
    robot.stop()
    robot.start()
    assert cli.main(["config", "show", "--port", robot.port]) == 0
    assert loads_config(capsys.readouterr().out).to_image() == want.to_image()


def test_flash_a_bad_file_uploads_nothing(robot: Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[timing]\ncontrol_period_ms = 0\n")
    assert cli.main(["flash", str(bad), "--port", robot.port]) == 2
    err = capsys.readouterr().err
    assert "[timing] control_period_ms = 0" in err and "1..100" in err
    assert cli.main(["config", "show", "--port", robot.port]) == 0
    shown = capsys.readouterr().out
    assert f"config CRC 0x{crc_of(FirmwareConfig()):08X}" in shown
    assert "flash at boot: flash file missing" in shown  # the first boot formatted it; nothing else happened


def test_flash_a_built_hex_image_and_show_a_flash_file_offline(robot: Robot, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "robot.toml"
    source.write_text(CUSTOM)
    assert cli.main(["config", "build", str(source), "-o", str(tmp_path / "robot.hex")]) == 0
    assert cli.main(["flash", str(tmp_path / "robot.hex"), "--port", robot.port, "--quiet", "--chunk", "7"]) == 0
    assert f"0x{crc_of(load_config(source)):08X}" in capsys.readouterr().out
    robot.stop()
    before = robot.flash.read_bytes()
    assert cli.main(["config", "show", "--flash", str(robot.flash)]) == 0
    shown = capsys.readouterr().out
    assert loads_config(shown).to_image() == load_config(source).to_image()
    assert "flash at boot: ok" in shown
    assert robot.flash.read_bytes() == before  # looking does not change the file
    assert cli.main(["config", "show", "--flash", str(tmp_path / "none.flash")]) == 2
    assert "no flash file" in capsys.readouterr().err


def test_run_on_a_flashed_robot_says_which_settings_it_replaces(robot: Robot, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    mine = tmp_path / "robot.toml"
    mine.write_text('[learning]\ntimeout_ms = 3000\nvariant = "paper"\n')
    log = ["--log", str(tmp_path / "s.jsonl")]
    assert cli.main(["flash", str(mine), "--port", robot.port, "--quiet", *log]) == 0
    capsys.readouterr()
    ring = RING
    assert cli.main(["run", "--port", robot.port, "--variant", "paper", "--track", ring, "--max-train-s", "3",
                     "--quiet", *log]) == 0
    err = capsys.readouterr().err.splitlines()
    changed = [line for line in err if line.startswith("djsm run:   ")]
    assert "djsm run: the run's config replaces 1 setting(s) on the robot (old -> new; " \
           "`djsm flash FILE` puts a config back):" in err
    assert changed == ["djsm run:   learning.timeout_ms  3000 -> 2000"]  # the variant was the same: not listed
