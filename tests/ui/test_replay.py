"""Replaying a log through the dashboard reproduces the run's final counters and output."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import pytest
from logharness import LoggedRun, logged_run

from host import cli
from host.errors import UsageError
from host.logs.writer import SessionLog
from host.ui.dashboard import Dashboard
from host.ui.replay import replay


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> tuple[LoggedRun, Dashboard, str]:
    out = io.StringIO()
    with Dashboard(stream=out) as dash:
        run = logged_run(tmp_path_factory.mktemp("replay"), seed=2, subscribers=(dash.apply,))
    return run, dash, out.getvalue()


def test_replay_ends_with_the_counters_of_the_run(live: tuple[LoggedRun, Dashboard, str]) -> None:
    run, _, _ = live
    state = replay(run.log, Dashboard(stream=io.StringIO()), speed=0)
    c, stats = run.counters, run.stats
    assert (state.examples_pos, state.examples_neg, state.duplicates) == (c.examples_pos, c.examples_neg,
                                                                         c.duplicates)
    assert (state.hypotheses_pos, state.hypotheses_neg, state.homes) == (c.hypotheses_pos, c.hypotheses_neg,
                                                                         c.homes)
    assert state.rules == c.rules and state.ticks == c.ticks > 1000
    assert (state.link.frames_tx, state.link.frames_rx) == (stats.frames_tx, stats.frames_rx)
    assert (state.link.bytes_tx, state.link.bytes_rx) == (stats.bytes_tx, stats.bytes_rx)
    t = run.result["training"]
    assert state.unknown_states == t["unknown_states"]
    assert (state.examples_pos, state.examples_neg) == (t["examples_pos"], t["examples_neg"])
    assert sorted(state.kb_pos) == sorted(run.result["positive"])
    assert sorted(state.kb_neg) == sorted(run.result["negative"])
    assert state.result is not None and state.result["result"] == run.result["result"]


def test_replay_shows_what_the_live_dashboard_showed(live: tuple[LoggedRun, Dashboard, str]) -> None:
    run, dash, live_lines = live
    out = io.StringIO()
    with Dashboard(stream=out) as again:
        replay(run.log, again, speed=0)
    assert out.getvalue() == live_lines and live_lines.count("\n") >= 5
    live_state, replayed = dataclasses.asdict(dash.state), dataclasses.asdict(again.state)
    assert replayed == live_state


def test_speed_paces_by_the_host_time_of_the_records(tmp_path: Path) -> None:
    path = tmp_path / "s.jsonl"
    with SessionLog(path, "test") as log:
        log.event("note")
    lines = path.read_text().splitlines()
    # Rewrite the host times so the session lasted 4 s.
    lines[1] = lines[1].replace(lines[1].split('"t":')[1].split(",")[0], "4.0")
    path.write_text("\n".join(lines) + "\n")
    now = [0.0]
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        now[0] += s

    replay(path, Dashboard(stream=io.StringIO()), speed=2.0, sleep=sleep, clock=lambda: now[0])
    assert sum(slept) == pytest.approx(2.0)
    slept.clear()
    now[0] = 0.0
    replay(path, Dashboard(stream=io.StringIO()), speed=0, sleep=sleep, clock=lambda: now[0])
    assert slept == []
    with pytest.raises(UsageError, match="--speed"):
        replay(path, Dashboard(stream=io.StringIO()), speed=-1)


def test_djsm_replay_prints_the_progress_and_the_link(live: tuple[LoggedRun, Dashboard, str],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    run, _, live_lines = live
    assert cli.main(["replay", str(run.log), "--speed", "0"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(live_lines)
    stats = run.stats
    assert f"link: {stats.frames_tx} tx / {stats.frames_rx} rx frames, 0 bad; result {run.result['result']}" in out


MALFORMED = [
    ("empty", b"", "is empty: not a djsm session log"),
    ("text", b"hello world", "is not a djsm session log (it does not start with a djsm-log header)"),
    ("lines", b"hello\nworld\n", "is not a djsm session log (it does not start with a djsm-log header)"),
    ("json", b'{"a": 1}\n', "is not a djsm session log (it does not start with a djsm-log header)"),
    ("binary", bytes(range(128, 256)) * 3, "is not a djsm session log (not UTF-8 text)"),
]


@pytest.mark.parametrize(("name", "content", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_replay_and_report_give_one_error_for_a_file_that_is_not_a_log(
    name: str, content: bytes, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / f"{name}.jsonl"
    path.write_bytes(content)
    errors = []
    for argv in (["replay", str(path), "--speed", "0"], ["report", str(path), "-o", str(tmp_path / "out")]):
        assert cli.main(argv) == 2
        got = capsys.readouterr()
        assert got.out == ""  # no empty replay, no panel
        errors.append(got.err.split(": error: ", 1)[1])
    assert errors[0] == errors[1] == f"{path} {message}\n"
