"""``djsm kb dump|load|clear|show`` and the knowledge-base file: the robot keeps what it knows
across power cycles, and a base written over the link reads back as it was."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from host import cli
from host.errors import UsageError
from host.runtime import kb_tools
from host.runtime.firmware_process import Command, InProcessFirmware
from host.runtime.session import KbSnapshot, Session
from nullmodem import Robot
from protocol import FirmwareConfig, Mode, SetMode
from protocol.words import parse_word
from sim import LineWorld, load_track
from paths import RING

KB_FILE = {
    "positive": ["00010000 0010", "01000000 0001"],
    "negative": ["10100000 1000"],
    "examples": {"positive": ["10011010 0010", "10010110 0010"], "negative": ["10101010 1000"]},
}


def words(texts: list[str]) -> tuple[int, ...]:
    return tuple(parse_word(t) for t in texts)


@pytest.fixture
def robot(tmp_path: Path, firmware_command: Command | None) -> Iterator[Robot]:
    r = Robot(tmp_path / "robot.flash", firmware_command)
    yield r
    r.close()


def dump(robot: Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    out = tmp_path / "dump.json"
    assert cli.main(["kb", "dump", "--port", robot.port, "--json", str(out)]) == 0
    capsys.readouterr()
    return json.loads(out.read_text())


def power_cycle(robot: Robot) -> None:
    robot.stop()
    robot.start()


def test_a_loaded_base_is_kept_across_power_cycles(robot: Robot, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "kb.json"
    source.write_text(json.dumps(KB_FILE))
    p = subprocess.run([sys.executable, "-m", "host.cli", "kb", "load", str(source), "--port", robot.port],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "saved to flash" in p.stdout and "(1 hypotheses derived from the examples)" in p.stdout
    got = dump(robot, tmp_path, capsys)
    # The examples' closure adds the one hypothesis the file left out, after the given ones.
    assert got["positive"] == KB_FILE["positive"] + ["10010010 0010"]
    assert got["negative"] == KB_FILE["negative"]
    assert got["examples"] == KB_FILE["examples"]
    power_cycle(robot)
    again = dump(robot, tmp_path, capsys)
    assert {k: again[k] for k in ("positive", "negative", "examples")} == \
        {k: got[k] for k in ("positive", "negative", "examples")}
    assert again["flash_status"] == 0


def test_no_save_and_clear(robot: Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    saved, trial = tmp_path / "saved.json", tmp_path / "trial.json"
    saved.write_text(json.dumps(KB_FILE))
    trial.write_text(json.dumps({"positive": ["00000001 0001"], "negative": []}))
    assert cli.main(["kb", "load", str(saved), "--port", robot.port]) == 0
    assert cli.main(["kb", "load", str(trial), "--port", robot.port, "--no-save"]) == 0
    assert "not saved" in capsys.readouterr().out
    assert dump(robot, tmp_path, capsys)["positive"] == ["00000001 0001"]
    power_cycle(robot)
    assert dump(robot, tmp_path, capsys)["positive"][:2] == KB_FILE["positive"]  # the trial was RAM only
    assert cli.main(["kb", "clear", "--port", robot.port, "--no-save"]) == 0
    assert dump(robot, tmp_path, capsys)["positive"] == []
    power_cycle(robot)
    assert dump(robot, tmp_path, capsys)["positive"][:2] == KB_FILE["positive"]
    assert cli.main(["kb", "clear", "--port", robot.port]) == 0
    power_cycle(robot)
    empty = dump(robot, tmp_path, capsys)
    assert (empty["positive"], empty["negative"], empty["examples"]) == ([], [], {"positive": [], "negative": []})


def test_show_reads_a_flash_file_offline(robot: Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "kb.json"
    source.write_text(json.dumps(KB_FILE))
    assert cli.main(["kb", "load", str(source), "--port", robot.port]) == 0
    robot.stop()
    before = robot.flash.read_bytes()
    out = tmp_path / "shown.json"
    capsys.readouterr()
    assert cli.main(["kb", "show", "--flash", str(robot.flash), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "11223344 FBLR" in text and "flash: ok" in text
    assert "2 P(+) examples, 1 P(-) examples, 3 (+)hypotheses, 1 (-)hypotheses" in text
    assert json.loads(out.read_text())["positive"][:2] == KB_FILE["positive"]
    assert robot.flash.read_bytes() == before


BAD_FILES = [
    ([1, 2], "must be a JSON object"),
    ({"negative": []}, "no 'positive' list"),
    ({"positive": "00010000 0010", "negative": []}, "positive must be a list"),
    ({"positive": ["0001000 0010"], "negative": []}, 'positive[0] = "0001000 0010": 8 sensor bits'),
    ({"positive": ["00010000 0011"], "negative": []}, "exactly one 1"),
    ({"positive": [], "negative": ["11000000 1000"]}, 'negative[0] = "11000000 1000": sensor 1 reads 11'),
    ({"positive": ["00000000 1000"], "negative": []}, "at least one sensor or memory bit"),
    ({"positive": [], "negative": [], "examples": {"positive": ["10010000 0010"]}},
     'examples.positive[0] = "10010000 0010": sensor 3 reads 00'),
]


@pytest.mark.parametrize("data, message", BAD_FILES, ids=[m for _, m in BAD_FILES])
def test_a_bad_kb_file_is_one_clear_message(data: object, message: str) -> None:
    with pytest.raises(UsageError) as info:
        kb_tools.kb_from_json(data, "kb.json")
    assert str(info.value).startswith("kb.json: ")
    assert message in str(info.value)


def test_a_bad_file_or_one_too_big_changes_nothing_on_the_robot(flash_path: Path, tmp_path: Path) -> None:
    with InProcessFirmware(flash_path) as link:
        kb_tools.write_kb(link, kb_tools.kb_from_json(KB_FILE))
        before = kb_tools.read_kb(link)
        big = KbSnapshot(hypotheses_pos=tuple((s << 4) | 1 for s in range(1, 58)))
        assert len(set(big.hypotheses_pos)) == 57 > FirmwareConfig().capacity[2]
        with pytest.raises(UsageError, match=r"57 \(\+\)hypotheses do not fit the robot's table of 56"):
            kb_tools.write_kb(link, big)
        assert kb_tools.read_kb(link) == before
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(UsageError, match="not valid JSON"):
        kb_tools.load_kb_file(bad)


def test_a_learned_base_written_back_reads_back_identical(flash_path: Path) -> None:
    track = load_track(RING)
    with InProcessFirmware(flash_path) as link:
        session = Session(link, LineWorld(track), track)
        session.set_mode(Mode.LEARN_RL)
        obs = session.world.reset(seed=3)
        for _ in range(3000):
            drive = session.tick(obs)
            obs = session.world.step(drive.pwm_left, drive.pwm_right)
        session.set_mode(Mode.IDLE)
        learned = kb_tools.read_kb(link)
        assert len(learned.hypotheses_pos) >= 2 and learned.hypotheses_neg  # it did learn something
        # Through the file format and back onto a cleared robot.
        restored = kb_tools.kb_from_json(json.loads(json.dumps(kb_tools.kb_json(learned))))
        kb_tools.clear_kb(link)
        assert kb_tools.read_kb(link) == KbSnapshot()
        assert kb_tools.write_kb(link, restored) == learned


def test_a_learning_robot_is_stopped_for_the_write_and_learns_on_after(flash_path: Path) -> None:
    with InProcessFirmware(flash_path) as link:
        link.command(SetMode(Mode.LEARN_RL))
        kb_tools.write_kb(link, kb_tools.kb_from_json(KB_FILE))
        assert kb_tools.status(link).mode == Mode.LEARN_RL
        assert kb_tools.read_kb(link).hypotheses_neg == words(KB_FILE["negative"])


def test_a_base_with_memory_pairs_goes_to_a_file_and_back_whole() -> None:
    from host.ui.tables import format_report
    from host.runtime.kb_tools import kb_from_json, kb_json
    from host.runtime.session import KbSnapshot
    from protocol.words import parse_word

    example = parse_word("10101010 0110 0100")  # lost, line last seen left, seen since home: B
    rule = parse_word("00000000 0001 0100")  # "seen since home: B" (memory only)
    kb = KbSnapshot(examples_pos=(example,), hypotheses_pos=(rule,))
    data = kb_json(kb)
    assert data["examples"]["positive"] == ["10101010 0110 0100"] and data["positive"] == ["00000000 0001 0100"]
    assert kb_from_json(data) == kb
    assert "11223344 MMMM FBLR" in format_report(kb) and "10101010 0110 0100" in format_report(kb)
