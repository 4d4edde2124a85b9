"""Every output option of every command is checked before the command does any work:
one line naming the option and what is wrong, exit code 2, nothing created or changed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from host import cli
from host.errors import UsageError
from host.outputs import Out, check_output, write_text_whole
from paths import REPO, RING

TOML = str(REPO / "examples" / "robot.toml")

# Each command with each of its output options pointed at a folder that does not exist
# ("{missing}") or under a plain file ("{file}"); the rest of the line would do real work.
CASES = [
    ("run", ["run", "--track", RING, "--quiet", "--json", "{missing}/x.json"], "--json"),
    ("run", ["run", "--track", RING, "--quiet", "--mcap", "{missing}/x.mcap"], "--mcap"),
    ("run", ["run", "--track", RING, "--quiet", "--log", "{file}/x.jsonl"], "--log"),
    ("run", ["run", "--track", RING, "--quiet", "--flash", "{missing}/robot.flash"], "--flash"),
    ("sweep", ["sweep", "--target", "P2", "--seeds", "1", "--track", RING, "--quiet", "--json", "{missing}/s.json"],
     "--json"),
    ("sweep", ["sweep", "--target", "P2", "--seeds", "1", "--track", RING, "--quiet", "--figure", "{missing}/s.png"],
     "--figure"),
    ("evaluate", ["evaluate", "--flash", "{flash}", "--track", RING, "--quiet", "--json", "{missing}/e.json"], "--json"),
    ("evaluate", ["evaluate", "--flash", "{flash}", "--track", RING, "--quiet", "--mcap", "{missing}/e.mcap"],
     "--mcap"),
    ("kb", ["kb", "show", "--flash", "{flash}", "--json", "{missing}/kb.json"], "--json"),
    ("kb", ["kb", "dump", "--port", "loop://", "--json", "{missing}/kb.json"], "--json"),
    ("kb", ["kb", "clear", "--port", "loop://", "--log", "{file}/kb.jsonl"], "--log"),
    ("config", ["config", "init", "-o", "{missing}/robot.toml"], "-o"),
    ("config", ["config", "build", TOML, "--output", "{missing}/robot.bin"], "--output"),
    ("config", ["config", "show", "--flash", "{flash}", "--mcap", "{missing}/c.mcap"], "--mcap"),
    ("flash", ["flash", TOML, "--port", "loop://", "--quiet", "--log", "{file}/f.jsonl"], "--log"),
    ("report", ["report", "{log}", "-o", "{file}"], "-o"),
    ("bench", ["bench", "--quick", "--json", "{missing}/bench.json"], "--json"),
    ("bench", ["bench", "--quick", "--readme", "{missing}/README.md"], "--readme"),
    ("baseline", ["baseline", "--target", "P2", "--track", RING, "--seeds", "1", "--budgets", "5", "--quiet",
                  "--json", "{missing}/b.json"], "--json"),
    ("results", ["results", "--no-run", "--out", "{file}"], "--out"),
]


@pytest.fixture
def places(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "plain").write_text("not a folder\n")
    (tmp_path / "robot.flash").write_bytes(b"\xff" * 1024)
    (tmp_path / "s.jsonl").write_text('{"rec":"header","t":0.0,"format":"djsm-log","version":1,"command":"kb"}\n')
    return {"missing": str(tmp_path / "missing"), "file": str(tmp_path / "plain"),
            "flash": str(tmp_path / "robot.flash"), "log": str(tmp_path / "s.jsonl")}


def _listing(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("command", "argv", "option"), CASES, ids=[f"{c}-{o}-{i}" for i, (c, _, o) in enumerate(CASES)])
def test_a_bad_output_path_stops_the_command_before_any_work(
    command: str, argv: list[str], option: str, places: dict[str, str], tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    before = _listing(tmp_path)
    code = cli.main([a.format(**places) for a in argv])
    got = capsys.readouterr()
    assert code == 2
    assert got.err.startswith(f"djsm {command}: error: {option} ") and got.err.count("\n") == 1, got.err
    assert got.out == ""  # nothing ran: no progress, no table
    assert _listing(tmp_path) == before  # nothing made, nothing changed (no ./logs either)


def test_vport_checks_its_json_before_making_the_ports(tmp_path: Path) -> None:
    # Without the check the relay would start and run until it is stopped.
    p = subprocess.run([sys.executable, "-m", "host.cli", "vport", "--json", str(tmp_path / "missing" / "v.json")],
                       capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr == f"djsm vport: error: --json {tmp_path / 'missing' / 'v.json'}: the folder " \
                       f"{tmp_path / 'missing'} does not exist; name a file in an existing folder\n"


def test_two_outputs_may_not_name_one_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    same = tmp_path / "out.json"
    assert cli.main(["run", "--quiet", "--json", str(same), "--log", str(same)]) == 2
    assert "--json and --log both name" in capsys.readouterr().err
    assert not same.exists()


def test_what_each_kind_of_output_allows(tmp_path: Path) -> None:
    (tmp_path / "plain").write_text("x")
    assert check_output(tmp_path / "new.json", "--json") == tmp_path / "new.json"
    assert check_output(tmp_path / "a" / "b" / "x.jsonl", "--log", Out.FILE_IN_NEW_DIRS)  # folders are made later
    assert check_output(tmp_path / "figs", "-o", Out.DIR) and check_output(tmp_path, "-o", Out.DIR)
    for path, kind, why in ((tmp_path, Out.FILE, "is a folder"),
                            (tmp_path / "plain" / "x.jsonl", Out.FILE_IN_NEW_DIRS, "is a file"),
                            (tmp_path / "a" / "b", Out.DIR, "does not exist"),
                            (tmp_path / "none.md", Out.EXISTING, "no such file")):
        with pytest.raises(UsageError, match=why):
            check_output(path, "--x", kind)
    assert not (tmp_path / "a").exists() and not (tmp_path / "figs").exists()


def test_a_failed_write_leaves_the_earlier_file_as_it_was(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run.json"
    out.write_text('{"result": "good"}\n')

    def full_disk(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(UsageError, match="cannot write .*run.json: No space left on device"):
        write_text_whole(out, '{"result": "bad"}\n')
    assert out.read_text() == '{"result": "good"}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]  # no temporary file left behind
