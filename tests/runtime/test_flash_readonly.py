"""A command that only reads a robot's flash file leaves it byte for byte; one that writes
it says what it changed.  Damage found at boot is a warning on stderr, and ``--strict``
makes it an error (exit code 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from firmware_model import memory_map as mm
from host import cli
from host.runtime import kb_tools
from host.runtime.firmware_process import InProcessFirmware
from host.runtime.session import KbSnapshot
from protocol.words import parse_word
from paths import RING

KB = KbSnapshot((parse_word("10011010 0010"),), (), (parse_word("00010000 0010"),), ())


def _flash_with_a_saved_base(path: Path) -> bytes:
    fw = InProcessFirmware(path)
    with fw as link:
        kb_tools.write_kb(link, KB, save=True)
    return path.read_bytes()


@pytest.fixture
def truncated(tmp_path: Path) -> Path:
    path = tmp_path / "robot.flash"
    whole = _flash_with_a_saved_base(path)
    path.write_bytes(whole[:500])  # the end of the file lost: part of the KB region gone
    return path


@pytest.fixture
def damaged_kb(tmp_path: Path) -> Path:
    path = tmp_path / "robot.flash"
    data = bytearray(_flash_with_a_saved_base(path))
    data[mm.KB_A_OFFSET + mm.KB_HEADER] ^= 0x40  # a word of copy A: its CRC no longer holds
    path.write_bytes(bytes(data))
    return path


def test_evaluate_leaves_a_truncated_flash_file_as_it_was(truncated: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = truncated.read_bytes()
    assert cli.main(["evaluate", "--flash", str(truncated), "--track", RING, "--inprocess", "--quiet",
                     "--log", str(truncated.parent / "e.jsonl")]) == 0
    got = capsys.readouterr()
    assert truncated.read_bytes() == before and len(before) == 500  # not formatted to 1024 bytes
    assert f"djsm evaluate: warning: flash file {truncated}: flash file missing or of the wrong size" in got.err
    assert "warning" not in got.out


def test_evaluate_strict_refuses_a_damaged_flash_before_the_starts(truncated: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = truncated.parent / "e.json"
    assert cli.main(["evaluate", "--flash", str(truncated), "--track", RING, "--inprocess", "--quiet", "--strict",
                     "--json", str(out), "--log", str(truncated.parent / "e.jsonl")]) == 2
    got = capsys.readouterr()
    assert got.err.splitlines()[-1].startswith(f"djsm evaluate: error: --strict: flash file {truncated}: ")
    assert got.out == "" and not out.exists()  # no evaluation, no result


def test_kb_show_warns_on_stderr_and_fails_with_strict(damaged_kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = damaged_kb.read_bytes()
    log = ["--log", str(damaged_kb.parent / "k.jsonl")]
    assert cli.main(["kb", "show", "--flash", str(damaged_kb), *log]) == 0
    got = capsys.readouterr()
    warning = f"djsm kb: warning: flash file {damaged_kb}: a saved knowledge-base copy damaged, not used"
    assert warning in got.err and "warning" not in got.out
    assert "flash: a saved knowledge-base copy damaged" in got.out  # the report still says what boot found
    assert cli.main(["kb", "show", "--flash", str(damaged_kb), "--strict", *log]) == 2
    got = capsys.readouterr()
    assert warning in got.err and "djsm kb: error: --strict: flash file" in got.err
    assert damaged_kb.read_bytes() == before


def test_kb_show_strict_fails_on_a_flash_without_a_knowledge_base(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "robot.flash"
    with InProcessFirmware(empty):
        pass  # formatted: the factory config, no knowledge base saved
    log = ["--log", str(tmp_path / "k.jsonl")]
    assert cli.main(["kb", "show", "--flash", str(empty), "--strict", *log]) == 2
    assert "no knowledge base" in capsys.readouterr().err
    good = tmp_path / "good.flash"
    _flash_with_a_saved_base(good)
    assert cli.main(["kb", "show", "--flash", str(good), "--strict", *log]) == 0
    assert "warning" not in capsys.readouterr().err


def test_the_memory_map_of_a_flash_file_does_not_change_it(truncated: Path) -> None:
    before = truncated.read_bytes()
    p = subprocess.run([sys.executable, "-m", "host.cli", "firmware", "--memory-map", "--flash", str(truncated)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "ram_used" in p.stdout
    assert truncated.read_bytes() == before


def test_run_says_what_it_wrote_into_its_flash_file(truncated: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", "--flash", str(truncated), "--track", RING, "--max-train-s", "5", "--inprocess",
                     "--quiet", "--log", str(truncated.parent / "r.jsonl")]) == 0
    err = capsys.readouterr().err
    assert f"djsm run: flash file {truncated}: was 500 bytes, not 1024: formatted to 1024 bytes" in err
    assert f"djsm run: flash file {truncated}: now holds the run's config (CRC 0x" in err
    assert len(truncated.read_bytes()) == 1024
    fresh = truncated.parent / "new.flash"
    assert cli.main(["run", "--flash", str(fresh), "--track", RING, "--max-train-s", "5", "--inprocess",
                     "--quiet", "--log", str(truncated.parent / "r2.jsonl")]) == 0
    assert f"djsm run: flash file {fresh}: created (1024 bytes)" in capsys.readouterr().err
