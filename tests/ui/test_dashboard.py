"""The dashboard rendered to a recorded console, its plain lines, and the headless world view."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console

from host.ui.dashboard import Dashboard, DashboardState, plain_line, render
from protocol import Action, Source
from paths import RING


def _frame(direction: str, name: str, seq: int, n: int, **fields: Any) -> dict[str, Any]:
    return {"rec": "frame", "t": 0.0, "dir": direction, "type": name, "seq": seq, "n": n, "fields": fields}


def _event(name: str, **fields: Any) -> dict[str, Any]:
    return {"rec": "event", "t": 0.0, "event": name, **fields}


def _records() -> list[dict[str, Any]]:
    """A short made-up session: two ticks of training, learning events, a HOME."""
    return [
        {"rec": "header", "t": 0.0, "format": "djsm-log", "version": 1, "command": "run"},
        {"rec": "meta", "t": 0.0, "baud": 115200, "control_period_ms": 10},
        _event("mode", mode="learn_rl", robot_ms=0),
        _event("phase", phase="training", start=0),
        _frame("tx", "SENSORS", 0, 18, t_ms=0, adc=[80, 920, 70, 75]),
        _frame("rx", "DRIVE", 0, 16, t_ms=0, action=int(Action.L), pwm_left=-150, pwm_right=150,
               source=int(Source.HYPOTHESIS)),
        _frame("tx", "SENSORS", 1, 18, t_ms=10, adc=[900, 85, 70, 910]),
        _frame("rx", "DRIVE", 1, 16, t_ms=10, action=int(Action.R), pwm_left=150, pwm_right=-150,
               source=int(Source.RANDOM)),
        _event("example", robot_ms=10, sign="+", rule=2, word="00010000 0010"),
        _event("example", robot_ms=10, sign="+", rule=4, word="00011010 0010"),
        _event("example", robot_ms=10, sign="-", rule=5, word="10101010 1000"),
        _event("duplicate", robot_ms=10, sign="+", rule=4, word="00011010 0010"),
        _event("hypothesis", robot_ms=10, sign="+", word="00010000 0010"),
        _frame("rx", "HOME", 2, 10, t_ms=10, reason=1),
        _event("home", robot_ms=10, reason=1, rule=5),
        _frame("rx", "TELEMETRY", 3, 50, t_ms=10, mode=1, examples_pos=2, examples_neg=1, hypotheses_pos=1,
               hypotheses_neg=0, unknown_states=17, homes=1, table_full=0, rx_bad_frames=0, rx_dropped_bytes=0,
               rx_overflow=0, tx_overflow=0, nacks=0, flash_status=0, ram_used=1709),
        _event("link", frames_tx=2, frames_rx=4, bytes_tx=36, bytes_rx=92, crc_errors=3, dropped_frames=4,
               bad_messages=0, retries=1, timeouts=1),
        {"rec": "pose", "t": 0.0, "phase": "training", "start": 0, "robot_ms": 10, "x": 0.5, "y": 0.4,
         "theta": 0.0, "laps": 0.25, "cross_m": 0.012, "home": False},
    ]


def _state() -> DashboardState:
    state = DashboardState()
    for r in _records():
        state.apply(r)
    return state


def test_state_folds_the_records() -> None:
    s = _state()
    assert (s.examples_pos, s.examples_neg, s.duplicates) == (2, 1, 1)
    assert (s.hypotheses_pos, s.kb_pos, s.homes, s.ticks) == (1, ["00010000 0010"], 1, 2)
    assert s.rules == {2: 1, 4: 2, 5: 1}
    assert (s.action, s.source, s.unknown_states, s.mode) == (Action.R, Source.RANDOM, 17, "learn_rl")
    assert (s.link.frames_tx, s.link.frames_rx, s.link.bytes_tx, s.link.bytes_rx) == (2, 4, 36, 92)
    assert (s.link.crc_errors, s.link.dropped_frames, s.link.retries) == (3, 4, 1)
    # 34 bytes of the busier direction in 10 ms of robot time, at 11 520 bytes/s.
    assert s.link.utilisation == pytest.approx(18 / 0.010 / 11520)


def test_panel_shows_sensors_action_learning_kb_and_link() -> None:
    console = Console(record=True, width=140, file=io.StringIO(), color_system=None)
    console.print(render(_state()))
    text = console.export_text()
    assert "djsm run · training" in text
    assert "●1  ○2  ○3  ●4" in text  # the last SENSORS: sensors 1 and 4 over the line
    assert "R  from random" in text
    assert "learn_rl" in text
    assert "+2  -1   (1 known again)" in text
    assert "1:1" not in text and "2:1  4:2  5:1" in text
    assert "homes       1   unknown states 17" in text
    assert "laps        +0.25   1.2 cm off the line" in text
    assert "11223344 FBLR" in text and "(+)         00010000 0010" in text and "(-)         (none)" in text
    assert "rule 2: P(+) 00010000 0010" in text and "HOME at 0.0 s (rule 5)" in text
    assert "2 tx / 4 rx frames, 36 / 92 bytes" in text
    assert "3 CRC errors, 4 dropped, 1 retries" in text
    assert "15.6 % of 115200 baud" in text


def test_kb_table_grows_and_says_how_many_more() -> None:
    state = DashboardState()
    for i in range(13):
        state.apply(_event("hypothesis", robot_ms=0, sign="-", word=f"{i:08b} 0100"))
    console = Console(record=True, width=140, file=io.StringIO(), color_system=None)
    console.print(render(state))
    text = console.export_text()
    assert "(-)         00000000 0100" in text and "hypotheses  00000001 0100" in text
    assert "00001001 0100" in text and "00001010 0100" not in text
    assert "... 3 more" in text


def test_live_panel_on_a_terminal_draws_and_leaves_the_last_one_when_asked() -> None:
    console = Console(record=True, width=140, file=io.StringIO(), force_terminal=True, color_system=None)
    with Dashboard(console=console, keep=True) as dash:
        assert not dash.plain
        for r in _records():
            dash.apply(r)
    text = console.export_text()
    assert "djsm run · training" in text and "unknown states 17" in text


def test_plain_lines_when_not_a_terminal() -> None:
    out = io.StringIO()
    with Dashboard(stream=out) as dash:
        assert dash.plain
        for r in _records():
            dash.apply(r)
        for ms in (5000, 10000, 10010):
            dash.apply({"rec": "pose", "t": 0.0, "phase": "training", "start": 0, "robot_ms": ms, "x": 0, "y": 0,
                        "theta": 0, "laps": 0.5, "cross_m": 0, "home": False})
        dash.apply(_event("phase", phase="evaluation", start=0))
        dash.apply({"rec": "pose", "t": 0.0, "phase": "evaluation", "start": 0, "robot_ms": 0, "x": 0, "y": 0,
                    "theta": 0, "laps": 0, "cross_m": 0, "home": False})
    lines = out.getvalue().splitlines()
    assert [line.split()[0] for line in lines] == ["training", "training", "evaluation"]
    assert lines[0] == "training   t=    0.0s laps= +0.25 examples +2/-1 hypotheses +1/-0 homes 1"
    assert lines[1].startswith("training   t=   10.0s")
    assert plain_line(dash.state) == lines[-1]


def test_plain_lines_say_which_evaluation_start_of_how_many() -> None:
    out = io.StringIO()
    with Dashboard(stream=out) as dash:
        for start in range(4):
            dash.apply(_event("phase", phase="evaluation", start=start))
            dash.apply({"rec": "pose", "t": 0.0, "phase": "evaluation", "start": start, "robot_ms": 0, "x": 0,
                        "y": 0, "theta": 0, "laps": 0, "cross_m": 0, "home": False})
    lines = out.getvalue().splitlines()
    assert [line.split(" t=")[0] for line in lines] == [f"evaluation start {k}/4" for k in (1, 2, 3, 4)]


def test_a_replay_is_titled_as_one() -> None:
    console = Console(record=True, width=140, file=io.StringIO(), force_terminal=True, color_system=None)
    with Dashboard(console=console, keep=True, replay=True) as dash:
        for r in _records():
            dash.apply(r)
        dash.apply(_event("phase", phase="evaluation", start=1))
    text = console.export_text()
    assert "djsm replay of a run log · evaluation, start 2/4" in text and "djsm run ·" not in text


def test_world_view_draws_headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    pytest.importorskip("pygame")
    from host.ui.view import WorldView
    from sim import LineWorld, load_track

    track = load_track(RING)
    world = LineWorld(track)
    with WorldView(track, size_px=240) as view:
        view.draw(world, "training")
        for _ in range(20):
            world.step(200, 200)
        view.draw(world, "training")
        assert view.frames == 2
        x, y = track.points[0]
        px = view._px(float(x), float(y))
        assert view.surface.get_at(px)[:3] == (20, 20, 20)  # the line is drawn where the track is
        hx, hy = view._px(*world.pose[:2])
        colours = {tuple(view.surface.get_at((hx + dx, hy + dy)))[:3] for dx in (-2, 0, 2) for dy in (-2, 0, 2)}
        assert colours - {(245, 245, 240)}, "the robot's body is drawn where the world has it"


@pytest.mark.parametrize("display", [None, ":987"], ids=["unset", "unreachable"])
@pytest.mark.parametrize("argv", [["view", "--seconds", "2"], ["run", "--view", "--quiet"]], ids=["view", "run"])
def test_no_display_is_an_error_not_an_empty_run(display: str | None, argv: list[str], tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pygame")
    from host import cli

    monkeypatch.chdir(tmp_path)
    for name in ("SDL_VIDEODRIVER", "WAYLAND_DISPLAY", "DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    if display:
        monkeypatch.setenv("DISPLAY", display)  # set, but no X server answers there
    assert cli.main([*argv, "--track", RING]) == 2
    got = capsys.readouterr()
    assert got.err.startswith(f"djsm {argv[0]}: error: no display is available for the live view (")
    assert got.err.rstrip("\n").endswith("set SDL_VIDEODRIVER=dummy to draw into memory")
    assert "laps" not in got.out and "training" not in got.out  # nothing was driven


def _pose(t: float, phase: str, start: int, robot_ms: int, laps: float) -> dict[str, Any]:
    return {"rec": "pose", "t": t, "phase": phase, "start": start, "robot_ms": robot_ms, "x": 0, "y": 0,
            "theta": 0, "laps": laps, "cross_m": 0, "home": False}


def test_the_panel_says_what_is_left_and_how_each_start_went() -> None:
    state = DashboardState()
    state.apply({"rec": "meta", "t": 0.0, "baud": 115200, "control_period_ms": 10,
                 "spec": {"max_train_s": 300.0}, "start_limit_s": 60.0})
    assert state.left_s() is None, "nothing is known before the run starts"
    state.apply(_event("phase", phase="training", start=0))
    state.apply(_pose(0.0, "training", 0, 0, 0.0))
    assert state.left_s() == 300.0 + 4 * 60.0
    for ms in range(10, 100_001, 10):  # 100 s of training in 10 s of host time
        state.apply({"rec": "frame", "t": ms / 10_000, "dir": "tx", "type": "SENSORS", "seq": 0, "n": 18,
                     "fields": {"t_ms": ms, "adc": [0, 0, 0, 0]}})
    state.apply(_pose(10.0, "training", 0, 100_000, 1.2))
    assert state.left_s() == 200.0 + 240.0 and abs(state.wall_left_s() - 44.0) < 0.5  # type: ignore[operator]
    state.apply(_event("phase", phase="evaluation", start=0))
    assert state.recent[-1] == "training over at 100.0 s, +1.20 laps"
    state.apply(_pose(11.0, "evaluation", 0, 30_000, -2.0))
    state.apply(_event("phase", phase="evaluation", start=1))
    assert state.recent[-1] == "start 1: -2.00 laps in 30.0 s", "evaluation's news are its starts"
    state.apply(_pose(11.0, "evaluation", 1, 0, 0.0))
    assert state.left_s() == 3 * 60.0
    assert "at most 180 s of robot time left" in plain_line(state)


def test_example_counts_follow_a_revised_verdict() -> None:
    state = _state()
    before = (state.examples_pos, state.examples_neg)
    state.apply(_event("example", robot_ms=10, sign="+", rule=4, word="10011010 01 1000"))
    state.apply(_event("revised", robot_ms=20, sign="+", word="10011010 01 1000"))
    state.apply(_event("example", robot_ms=20, sign="-", rule=3, word="10011010 01 1000"))
    assert (state.examples_pos, state.examples_neg) == (before[0], before[1] + 1), "one example more: the latest"
    assert "gives way to the latest verdict" in state.recent[-2]


def test_hypothesis_counts_agree_with_the_knowledge_base_shown() -> None:
    state = _state()
    for word in ("01000000 0010", "00000100 0001"):
        state.apply(_event("hypothesis", robot_ms=20, sign="+", word=word))
    state.apply(_event("retracted", robot_ms=30, sign="+", word="01000000 0010"))
    assert state.kb_pos == ["00010000 0010", "00000100 0001"]
    console = Console(record=True, width=140, file=io.StringIO(), color_system=None)
    console.print(render(state))
    assert "+2  -0   (3 formed, 1 retracted)" in console.export_text()
    assert "hypotheses +2/-0" in plain_line(state)
