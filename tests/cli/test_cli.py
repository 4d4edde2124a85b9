"""The djsm command as a user runs it: real processes, real files, exit codes."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from host import cli
from host.commands import run as run_command
from host.lab import experiment
from host.lab.presets import DEFAULT_PRESET, parse_variant
from host.logs.reader import iter_records
from host.runtime.firmware_process import firmware_link
from paths import REPO, RING

DJSM = [sys.executable, "-m", "host.cli"]


def djsm(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*DJSM, *args], capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def test_run_prints_the_paper_table_and_writes_json(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    p = djsm("run", "--seed", "5", "--track", RING, "--max-train-s", "40", "--json", str(out))
    assert p.returncode == 0, p.stderr
    assert re.search(r"^\s+11223344 (HH )?FBLR$", p.stdout, re.M)  # the default prints its memory pair
    assert re.search(r"^\(\+\)", p.stdout, re.M) and re.search(r"^\(-\)", p.stdout, re.M)
    data = json.loads(out.read_text())
    assert re.search(rf"^result\s+{data['result']}$", p.stdout, re.M)
    for w in data["positive"]:
        assert w in p.stdout
    assert data["seed"] == 5 and data["target"] == "P2" and data["variant"] == DEFAULT_PRESET
    assert data["features"] == sorted(parse_variant("default").features)
    # Not a terminal: plain progress lines instead of the live panel.
    assert "training" in p.stdout and "t=" in p.stdout


def test_run_bad_target_is_one_clear_error_and_starts_nothing(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    p = djsm("run", "--target", "P1 AND (P2", "--json", str(out), timeout=60)
    assert p.returncode == 2
    assert "expected ')'" in p.stderr and "P1 AND (P2" in p.stderr
    assert p.stderr.count("\n") == 1, p.stderr
    assert not out.exists()


def test_run_bad_track_file(tmp_path: Path) -> None:
    bad = tmp_path / "t.json"
    bad.write_text(json.dumps({"name": "x", "line_width_m": -1, "points": [[0, 0]], "field": [0, 0, 1, 1],
                               "home": [0.5, 0.5, 0]}))
    p = djsm("run", "--track", str(bad), timeout=60)
    assert p.returncode == 2
    assert "line_width_m" in p.stderr or "points" in p.stderr


def test_sweep_runs_seeds_1_to_n(tmp_path: Path) -> None:
    out = tmp_path / "sweep.json"
    p = djsm("sweep", "--target", "P2", "--seeds", "3", "--jobs", "2", "--track", RING, "--max-train-s", "30",
             "--json", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    assert [r["seed"] for r in data["runs"]] == [1, 2, 3]
    good = sum(r["result"] == "good" for r in data["runs"])
    assert data["good_rate"] == good / 3
    assert f"{good}/3 good" in p.stdout


def test_firmware_memory_map_fits_the_part() -> None:
    p = djsm("firmware", "--memory-map", timeout=60)
    assert p.returncode == 0, p.stderr
    ram = int(re.search(r"ram_used\s+(\d+) / 2048", p.stdout).group(1))  # type: ignore[union-attr]
    eeprom = int(re.search(r"eeprom_used\s+(\d+) / 1024", p.stdout).group(1))  # type: ignore[union-attr]
    assert 0 < ram <= 2048 and 0 < eeprom <= 1024
    assert "table_hypotheses_pos" in p.stdout


def test_firmware_bad_port_is_a_clear_error(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "firmware_model", "--port", str(tmp_path / "nope"),
                        "--flash", str(tmp_path / "f.flash")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "cannot open port" in p.stderr


def _thin_ring(tmp_path: Path) -> Path:
    """The ring with a line too thin for the sensors: valid as a file, but the built-in
    teacher loses it within seconds, so no run on it could be judged."""
    data = json.loads(Path(RING).read_text())
    data["line_width_m"] = 0.002
    path = tmp_path / "thin.json"
    path.write_text(json.dumps(data))
    return path


def test_a_track_the_teacher_cannot_lap_is_refused_before_training(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    thin, out, log = _thin_ring(tmp_path), tmp_path / "run.json", tmp_path / "run.jsonl"
    assert cli.main(["run", "--track", str(thin), "--json", str(out), "--log", str(log)]) == 2
    got = capsys.readouterr()
    assert f"track {thin} is refused: the built-in teacher did not do 2 laps" in got.err
    assert got.err.count("\n") == 1 and got.err.startswith("djsm run: error: ")
    assert "training" not in got.out  # nothing was trained
    assert not out.exists() and not log.exists()


def test_evaluate_refuses_a_track_the_teacher_cannot_lap(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    flash = tmp_path / "robot.flash"
    with firmware_link("inprocess", str(flash)):
        pass  # a robot with the factory config and an empty knowledge base
    code = cli.main(["evaluate", "--flash", str(flash), "--track", str(_thin_ring(tmp_path)), "--quiet",
                     "--log", str(tmp_path / "e.jsonl")])
    err = capsys.readouterr().err
    assert code == 2 and "is refused: the built-in teacher did not do 2 laps" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(("argv", "message"), [
    (["--max-train-s", "-5"], "--max-train-s -5: give the seconds of simulated training, above 0"),
    (["--max-train-s", "0"], "--max-train-s 0: give the seconds"),
    (["--max-train-s", "nan"], "--max-train-s nan: give the seconds"),
    (["--max-train-laps", "-1"], "--max-train-laps -1: give the laps of training, above 0 (or 0 for no lap cap)"),
    (["--max-train-laps", "inf"], "--max-train-laps inf: give the laps"),
])
@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_training_cap_that_is_not_positive_is_refused(command: str, argv: list[str], message: str,
                                                        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.json"
    head = ["sweep", "--target", "P2", "--seeds", "1"] if command == "sweep" else ["run"]
    assert cli.main([*head, "--track", RING, "--quiet", "--json", str(out), *argv]) == 2
    got = capsys.readouterr()
    assert got.err.startswith(f"djsm {command}: error: {message}") and got.err.count("\n") == 1
    assert got.out == "" and not out.exists()


@pytest.mark.parametrize("argv", [["run", "--quiet"], ["kb", "dump"], ["evaluate", "--quiet"], ["config", "show"],
                                  ["flash", str(REPO / "examples" / "robot.toml")]],
                         ids=lambda a: a[0])
def test_a_port_that_does_not_open_is_one_message_and_leaves_no_log(argv: list[str], tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    kept = tmp_path / "kept.jsonl"
    kept.write_text("an earlier log\n")
    for extra in ([], ["--log", str(kept)]):
        assert cli.main([*argv, "--port", str(tmp_path / "nonexistent"), *extra]) == 2
        err = capsys.readouterr().err
        assert err.splitlines()[-1] == (
            f"djsm {argv[0]}: error: cannot open serial port {tmp_path / 'nonexistent'}: No such file or directory; "
            "give a serial device (e.g. /dev/ttyUSB0) or a pyserial URL (loop://, socket://HOST:PORT)")
        assert "log:" not in err  # no log to point to
    assert not (tmp_path / "logs").exists()  # no log file for a failed open
    assert kept.read_text() == "an earlier log\n"  # and one named by --log is not truncated


def test_the_firmware_says_once_why_its_port_does_not_open(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "firmware_model", "--port", str(tmp_path / "nope"),
                        "--flash", str(tmp_path / "f.flash")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr == f"error: cannot open port {tmp_path / 'nope'}: No such file or directory\n"
    assert not (tmp_path / "f.flash").exists()


def test_djsm_firmware_says_what_it_serves_and_when_it_stops(tmp_path: Path) -> None:
    import signal

    flash = tmp_path / "robot.flash"
    proc = subprocess.Popen([*DJSM, "firmware", "--port", "loop://", "--flash", str(flash)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        import select

        assert select.select([proc.stderr], [], [], 30)[0], "the firmware said nothing when it started"
        first = proc.stderr.readline()  # printed once the firmware has booted
        proc.send_signal(signal.SIGINT)
        out, rest = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert first == (f"firmware: serving port loop:// with flash file {flash} (created: 1024 bytes, the factory "
                     "config); stop with Ctrl-C\n")
    assert rest == f"firmware: stopped by SIGINT; flash file {flash} kept\n"
    assert proc.returncode == 0 and out == ""


def test_a_teacher_mode_run_prints_its_teacher_match(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.json"
    assert cli.main(["run", "--mode", "teacher", "--track", RING, "--max-train-s", "10", "--inprocess", "--quiet",
                     "--json", str(out), "--log", str(tmp_path / "t.jsonl")]) == 0
    match = json.loads(out.read_text())["teacher_match"]
    assert (f"teacher match: a rule decides {match['by_rule']} of the {match['states']} line states, "
            f"{match['same']} of them with the teacher's move") in " ".join(capsys.readouterr().out.split())


def _watchers_of_the_run(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """What ``djsm run`` hands ``run_experiment`` to watch the run (its ``on_tick`` and
    ``attach``), one dict per run; the run itself is the real one."""
    calls: list[dict[str, Any]] = []

    def recording(*args: Any, **kwargs: Any) -> dict[str, Any]:
        calls.append({"on_tick": kwargs.get("on_tick"), "attach": kwargs.get("attach")})
        return experiment.run_experiment(*args, **kwargs)

    monkeypatch.setattr(run_command, "run_experiment", recording)
    return calls


# In process, to be quick: what is checked is what the command hands over, wherever the firmware runs.
_SHORT_RUN = ["run", "--track", RING, "--max-train-s", "5", "--inprocess"]


def test_a_run_nothing_watches_hands_no_tick_to_anyone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    # Anything handed over would make the run watched, and its starts one after the other.
    monkeypatch.chdir(tmp_path)
    calls = _watchers_of_the_run(monkeypatch)
    assert cli.main([*_SHORT_RUN, "--no-log", "--quiet", "--json", "run.json"]) == 0
    assert calls == [{"on_tick": None, "attach": None}]
    result = json.loads((tmp_path / "run.json").read_text())["result"]
    assert re.search(rf"^result\s+{result}$", capsys.readouterr().out, re.M)  # the run ran and reported
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]  # and no log anywhere


@pytest.mark.parametrize("watcher", [["--log", "run.jsonl", "--quiet"], ["--no-log"]], ids=["log file", "dashboard"])
def test_a_run_with_a_log_or_a_dashboard_hands_it_every_tick(watcher: list[str], tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    calls = _watchers_of_the_run(monkeypatch)
    assert cli.main([*_SHORT_RUN, *watcher]) == 0
    assert len(calls) == 1 and calls[0]["on_tick"] is not None and calls[0]["attach"] is not None
    out = capsys.readouterr().out
    if "--log" in watcher:
        records = list(iter_records(tmp_path / "run.jsonl"))
        assert any(r["rec"] == "pose" for r in records) and any(r["rec"] == "frame" for r in records)
    else:
        assert "evaluation start 4/4 t=" in out  # the dashboard's plain progress lines saw the ticks


def test_every_command_is_the_module_of_its_name_in_the_order_of_the_help() -> None:
    for name in cli.COMMANDS:
        assert cli.command_module(name).NAME == name
    listed = re.search(r"\{([a-z,]+)\}", cli.build_parser().format_usage())
    assert listed and tuple(listed.group(1).split(",")) == cli.COMMANDS


def test_a_command_imports_only_its_own_module() -> None:
    # Run in a fresh interpreter: what this test process imported says nothing.
    code = ("import sys; from host import cli; cli.build_parser(sys.argv[1]); "
            "print(' '.join(sorted(m for m in sys.modules if m.startswith('host.commands.'))))")
    for name, absent in (("variants", "baseline"), ("firmware", "run"), ("run", "results")):
        p = subprocess.run([sys.executable, "-c", code, name], capture_output=True, text=True, timeout=60, cwd=REPO)
        loaded = p.stdout.split()
        assert p.returncode == 0 and f"host.commands.{name}" in loaded, p.stderr
        assert f"host.commands.{absent}" not in loaded and len(loaded) < len(cli.COMMANDS)
    everything = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True, text=True,
                                timeout=60, cwd=REPO).stdout.split()
    assert {f"host.commands.{name}" for name in cli.COMMANDS} <= set(everything)  # the help lists them all


def test_a_reader_that_leaves_early_gets_no_traceback() -> None:
    # The pipe's read end is closed before the command prints: every write fails, as
    # in `djsm variants | head -1` once head has gone.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        p = subprocess.run([*DJSM, "variants"], stdout=write_end, stderr=subprocess.PIPE, text=True,
                           timeout=60, stdin=subprocess.DEVNULL)
    finally:
        os.close(write_end)
    assert "Traceback" not in p.stderr and "BrokenPipeError" not in p.stderr, p.stderr
    assert p.returncode == cli.BROKEN_PIPE_EXIT
