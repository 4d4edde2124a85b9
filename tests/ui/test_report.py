"""``djsm report`` and the sweep figure: valid, non-empty PNGs and a summary page."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread
from logharness import RING, LoggedRun, logged_run

from host import cli
from host.lab.experiment import RunSpec, run_experiment
from host.lab.sweep import map_runs, seed_specs, summary_figure
from host.logs.reader import read_log
from host.logs.writer import SessionLog
from firmware_model.sensing import LineSensors
from host.ui.endings import ENDING_MS, Ending, endings
from host.ui.report import make_report, series
from protocol import FirmwareConfig
from protocol.words import seen_mask

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> LoggedRun:
    return logged_run(tmp_path_factory.mktemp("report"), seed=2, max_train_s=20.0)


def assert_png(path: Path, min_size: tuple[int, int] = (400, 300)) -> None:
    """A real image: the PNG signature, the size asked for, and more than one colour."""
    assert path.read_bytes()[:8] == PNG_MAGIC, path
    pixels = imread(path)
    assert pixels.shape[1] >= min_size[0] and pixels.shape[0] >= min_size[1], pixels.shape
    assert float(np.std(pixels[..., :3])) > 0.01, f"{path} is blank"


def test_report_writes_the_figures_and_a_summary(run: LoggedRun, tmp_path: Path) -> None:
    files = make_report(run.log, tmp_path / "out")
    names = [f.name for f in files]
    assert names == ["path.png", "learning.png", "timeline.png", "summary.md"]
    for f in files[:-1]:
        assert_png(f)
    page = (tmp_path / "out" / "summary.md").read_text()
    for image in names[:-1]:
        assert f"]({image})" in page
    assert f"**Result: {run.result['result']}**" in page
    assert "11223344 FBLR" in page and all(w in page for w in run.result["positive"])
    assert f"| HOMEs | {run.counters.homes} |" in page


def test_the_figures_plot_what_the_log_holds(run: LoggedRun) -> None:
    s = series(read_log(run.log))
    assert len(s.ticks_s) == len(s.drive_s) == run.counters.ticks
    assert len(s.home_s) == run.counters.homes > 0
    assert s.learn[-1][:2] == (run.counters.examples_pos, run.counters.examples_neg)
    assert [p for p, _ in s.phases] == ["training"] + ["evaluation"] * 4
    assert s.unknown_s and all(a <= b for a, b in zip(s.ticks_s, s.ticks_s[1:]))


def test_each_failed_start_s_ending_is_the_moves_the_firmware_drove_there(run: LoggedRun, tmp_path: Path) -> None:
    # The fixture is the paper's robot on the ring: every start fails on time, the robot
    # driving F and B in turn where the line's edge flickers between sensors 1 and 2.
    data = read_log(run.log)
    found = endings(data)
    failed = [k + 1 for k, s in enumerate(run.result["evaluation"]["starts"]) if not s["passed"]]
    assert [e.start for e in found] == failed and failed
    # The same stretch read again with the firmware model's own sensor reading.
    config = FirmwareConfig()
    frames: dict[int, list[dict[str, Any]]] = {}  # evaluation start -> its SENSORS and DRIVE frames
    start = None
    for r in data.records:
        if r["rec"] == "event" and r["event"] == "phase":
            start = r["start"] + 1 if r["phase"] == "evaluation" else None
        elif start is not None and r["rec"] == "frame" and r["type"] in ("SENSORS", "DRIVE"):
            frames.setdefault(start, []).append(r)
    for e in found:
        sensors = LineSensors(config.threshold_on, config.threshold_off)
        mask_at, drives = {}, []
        for r in frames[e.start]:
            f = r["fields"]
            if drives and f["t_ms"] < drives[-1][0]:
                break  # the next start's first tick, logged before its phase event
            if r["type"] == "SENSORS":
                mask_at[f["t_ms"]] = seen_mask(sensors.update(f["adc"]))
            else:
                drives.append((f["t_ms"], mask_at[f["t_ms"]], f["action"]))
        since = drives[-1][0] - ENDING_MS
        begun: dict[tuple[int, int], int] = {}
        last = None
        for t_ms, mask, action in drives:
            if t_ms >= since and (mask, action) != last:
                last = (mask, action)
                begun[last] = begun.get(last, 0) + 1
        assert sorted(begun.values()) == sorted(e.begun.values())
        assert {"-FBLR"[a] for _, a in begun} == e.moves
        assert e.reason == run.result["evaluation"]["starts"][e.start - 1]["reason"]
    page = (make_report(run.log, tmp_path / "out")[-1]).read_text()
    assert "How each start that failed ended" in page
    assert all(f"| {e.start} | {e.reason} |" in page for e in found)
    assert any(e.moves == {"F", "B"} and "back and forth on one spot" in e.what() for e in found)


def test_an_ending_says_the_way_only_of_a_start_out_of_time() -> None:
    begun = {("01011010", "L"): 20, ("10011010", "F"): 12}
    said = "L in `01011010` 20×, F in `10011010` 12×"

    def ending(reason: str, laps_at_end: float, moves: dict[tuple[str, str], int] = begun) -> Ending:
        return Ending(start=1, reason=reason, laps=1.6, laps_at_end=laps_at_end, begun=moves)

    assert ending("time_limit", 0.6).what() == f"{said}: way made, too slowly"
    # Away from the line for over 2 s, making way or not: not a matter of speed.
    assert ending("off_line", 0.6).what() == f"{said}: left the line"
    # Its laps made, by too few rules: the reason column says it, the moves stay.
    assert ending("rule_share", 0.6).what() == said
    assert ending("time_limit", 0.0).what() == f"{said}: no way made"
    shuttle = ending("time_limit", 0.0, {("10101001", "F"): 35, ("10101010", "B"): 35})
    assert shuttle.is_loop() and shuttle.what().endswith(": back and forth on one spot")


def test_report_endings_tallies_the_failed_starts_of_several_logs(run: LoggedRun, tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    found = endings(read_log(run.log))
    loops = sum(e.is_loop() for e in found)
    assert cli.main(["report", "--endings", str(run.log), str(run.log)]) == 0
    printed = capsys.readouterr().out
    rows = [line for line in printed.splitlines() if line.startswith(f"| {run.log.name} | ")]
    assert len(rows) == 2 * len(found)
    assert (f"2 logs, 2 with a failed start; {2 * len(found)} failed starts, {2 * loops} of them back and forth "
            f"on one spot (in {2 if loops else 0} logs).") in printed
    assert not list(tmp_path.iterdir()), "--endings writes nothing"
    assert cli.main(["report", str(run.log), str(run.log), "-o", str(tmp_path / "out")]) == 2
    assert "-o draws one log" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_djsm_report_on_a_log_without_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "kb.jsonl"
    with SessionLog(path, "kb") as log:
        log.event("note")
    assert cli.main(["report", str(path), "-o", str(tmp_path / "r")]) == 0
    printed = capsys.readouterr().out.split()
    assert [Path(p).name for p in printed] == ["learning.png", "timeline.png", "summary.md"]
    for p in printed[:-1]:
        assert Path(p).read_bytes()[:8] == PNG_MAGIC and Path(p).stat().st_size > 5000
    assert "# djsm kb" in Path(printed[-1]).read_text()


def test_sweep_summary_figure(tmp_path: Path) -> None:
    runs = map_runs(seed_specs(RunSpec(track=RING, max_train_s=15.0), [1, 2]), jobs=1)
    out = summary_figure(runs, tmp_path / "sweep.png", "target P2")
    assert_png(out)


def test_djsm_sweep_figure_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.png"
    code = cli.main(["sweep", "--target", "P2", "--seeds", "1", "--track", RING, "--max-train-s", "10",
                     "--quiet", "--figure", str(out)])
    assert code == 0 and f"figure: {out}" in capsys.readouterr().out
    assert_png(out)


def test_report_of_an_evaluation_without_training(tmp_path: Path) -> None:
    from host.lab.experiment import evaluate_only

    flash = tmp_path / "robot.flash"
    path = tmp_path / "eval.jsonl"
    spec = RunSpec(seed=5, track=RING, max_train_s=10.0)
    run_experiment(spec, where="inprocess", flash=str(flash))
    with SessionLog(path, "evaluate") as log:
        log.meta(track=spec.load_track().to_dict())
        result = evaluate_only("inprocess", str(flash), RING, seed=5, on_tick=log.on_tick, attach=log.attach)
        log.event("result", result=result)
    files = make_report(path, tmp_path / "r")
    assert [f.name for f in files] == ["path.png", "learning.png", "timeline.png", "summary.md"]
    assert_png(files[0])
    page = files[-1].read_text()
    assert f"**Result: {result['result']}**" in page and "Training:" not in page
