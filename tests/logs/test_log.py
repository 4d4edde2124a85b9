"""Session logs: exactly the frames the link counts, events, poses, flushing, the reader."""

from __future__ import annotations

import argparse
import json
import re
import time
from collections import Counter
from pathlib import Path

import pytest

from host.errors import LogError
from host.logs import writer as logmod
from host.logs.reader import iter_records, read_log
from host.logs.writer import FLUSH_S, JsonlWriter, SessionLog, add_log_options, default_log_path, open_session_log
from host.runtime.link import Link
from host.runtime.transports.memory import memory_pair
from protocol import Drive, MsgType, Ping, encode_frame, encode_message
from paths import RING
from logharness import LoggedRun, logged_run


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> LoggedRun:
    return logged_run(tmp_path_factory.mktemp("log"))


def test_the_log_holds_exactly_the_frames_the_link_counts(run: LoggedRun) -> None:
    data = read_log(run.log)
    stats = run.stats
    tx, rx = data.frames("tx"), data.frames("rx")
    good_rx = [r for r in rx if not r.get("bad")]
    # The counting rule: frames_tx = every tx record; frames_rx = rx records that
    # decoded as messages; rx records marked bad = the link's bad_messages.
    assert len(tx) == stats.frames_tx > 1000
    assert len(good_rx) == stats.frames_rx > 1000
    assert len(rx) - len(good_rx) == stats.bad_messages
    # Every byte of every frame: the logged wire sizes add up to the link's byte counts.
    assert sum(r["n"] for r in tx) == stats.bytes_tx
    assert sum(r["n"] for r in rx) == stats.bytes_rx
    assert data.last_link is not None and data.last_link["frames_rx"] == stats.frames_rx
    assert data.result is not None and data.result["link"]["frames_tx"] == stats.frames_tx


def test_each_direction_numbers_its_frames_and_decodes_the_fields(run: LoggedRun) -> None:
    data = read_log(run.log)
    assert data.robots == 5
    for robot in range(data.robots):
        for direction in ("tx", "rx"):
            seqs = [r["seq"] for r in data.frames(direction, robot=robot)]
            assert seqs and all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:])), (robot, direction)
    sensors = data.frames("tx", "SENSORS")
    drives = data.frames("rx", "DRIVE")
    assert len(sensors) == len(drives) == run.counters.ticks
    assert all(len(r["fields"]["adc"]) == 4 for r in sensors)
    assert {r["fields"]["t_ms"] for r in sensors} >= {r["fields"]["t_ms"] for r in drives}
    assert data.frames("rx", "TELEMETRY"), "the firmware's periodic TELEMETRY is logged"
    assert data.frames("tx", "CFG_DATA")[0]["fields"]["data"][:8] == b"DJCF".hex()


def test_events_match_what_the_session_counted(run: LoggedRun) -> None:
    data = read_log(run.log)
    c = run.counters
    names = Counter(r["event"] for r in data.events())
    examples = data.events("example")
    assert sum(r["sign"] == "+" for r in examples) == c.examples_pos
    assert sum(r["sign"] == "-" for r in examples) == c.examples_neg
    assert names["duplicate"] == c.duplicates
    assert names["hypothesis"] == c.hypotheses_pos + c.hypotheses_neg
    assert names["home"] == c.homes
    assert all(1 <= r["rule"] <= 5 and len(r["word"]) == 13 for r in examples)
    assert Counter(r["rule"] for r in examples + data.events("duplicate")) == Counter(c.rules)
    modes = [r["mode"] for r in data.events("mode")]
    assert modes[0] == "learn_rl" and modes.count("work") == 4  # training, then each start's robot
    assert [(r["phase"], r["start"]) for r in data.events("phase")] == [
        ("training", 0), ("evaluation", 0), ("evaluation", 1), ("evaluation", 2), ("evaluation", 3)]


def test_poses_cover_both_phases_and_every_home(run: LoggedRun) -> None:
    data = read_log(run.log)
    poses = data.poses()
    assert {p["phase"] for p in poses} == {"training", "evaluation"}
    assert sum(p["home"] for p in poses) == run.counters.homes
    assert len(poses) >= run.counters.ticks // logmod.POSE_EVERY
    x0, y0, x1, y1 = data.meta["track"]["field"]
    assert all(x0 <= p["x"] <= x1 and y0 <= p["y"] <= y1 for p in poses)


def test_host_time_never_goes_back(run: LoggedRun) -> None:
    times = [r["t"] for r in iter_records(run.log)]
    assert times[0] == 0.0 and all(a <= b for a, b in zip(times, times[1:]))


def test_a_frame_that_does_not_decode_is_logged_marked_bad(tmp_path: Path) -> None:
    host_end, far_end = memory_pair()
    link = Link(host_end)
    with SessionLog(tmp_path / "bad.jsonl", "test") as log:
        log.attach(link)
        far_end.write(encode_frame(MsgType.DRIVE, 7, b"\x01"))  # CRC fine, payload too short
        far_end.write(b"\x05\x01\x02\x00")  # not a frame at all: counted by the decoder only
        far_end.write(encode_message(Ping(5), 8))
        link.drain()
        link.send(Ping(9))
    data = read_log(tmp_path / "bad.jsonl")
    bad = [r for r in data.frames("rx") if r.get("bad")]
    assert len(bad) == 1 and bad[0]["type"] == "DRIVE" and bad[0]["payload"] == "01" and bad[0]["seq"] == 7
    assert [r["type"] for r in data.frames("rx") if not r.get("bad")] == ["PING"]
    assert link.stats.frames_rx == 1 and link.stats.bad_messages == 1 and link.stats.frames_tx == 1
    assert data.events("bad_frame")[0]["type"] == "DRIVE"
    final = data.last_link
    assert final is not None and final["dropped_frames"] == link.stats.dropped_frames >= 1


def test_writer_flushes_once_a_second_has_passed(tmp_path: Path) -> None:
    path = tmp_path / "w.jsonl"
    writer = JsonlWriter(path)
    t = time.perf_counter()
    assert not writer.write({"rec": "a"}, t)
    assert path.read_text() == ""  # still in the buffer
    assert writer.write({"rec": "b"}, t + FLUSH_S)
    assert path.read_text().splitlines() == ['{"rec":"a"}', '{"rec":"b"}']
    writer.write({"rec": "c"}, t + FLUSH_S + 0.1)
    writer.close()
    assert len(path.read_text().splitlines()) == 3
    with pytest.raises(LogError, match="closed"):
        writer.write({"rec": "d"}, t)


def test_reader_skips_a_cut_short_tail_and_refuses_what_is_not_a_log(tmp_path: Path) -> None:
    good = tmp_path / "g.jsonl"
    with SessionLog(good, "test") as log:
        log.event("note", text="hello")
    text = good.read_text()
    (tmp_path / "cut.jsonl").write_text(text + '{"rec":"event","t":1.0,"ev')
    assert [r["rec"] for r in iter_records(tmp_path / "cut.jsonl")] == ["header", "event"]
    lines = text.splitlines()
    (tmp_path / "broken.jsonl").write_text(lines[0] + "\n{oops\n" + lines[1] + "\n")
    with pytest.raises(LogError, match="line 2"):
        list(iter_records(tmp_path / "broken.jsonl"))
    (tmp_path / "other.jsonl").write_text(json.dumps({"hello": 1}) + "\n")
    with pytest.raises(LogError, match="not a djsm session log"):
        read_log(tmp_path / "other.jsonl")
    with pytest.raises(LogError, match="cannot read"):
        read_log(tmp_path / "missing.jsonl")


def test_open_session_log_defaults_to_logs_and_says_where(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    parser = argparse.ArgumentParser()
    add_log_options(parser)
    first = open_session_log(parser.parse_args([]), "kb")
    second = open_session_log(parser.parse_args([]), "kb")
    first.close()
    second.close()
    assert first.path.parent == Path("logs") and first.path.name.startswith("djsm-kb-")
    assert first.path != second.path  # two sessions in the same second do not share a file
    assert f"log: {first.path}" in capsys.readouterr().err
    named = open_session_log(parser.parse_args(["--log", "x/mine.jsonl"]), "kb")
    named.close()
    assert read_log(tmp_path / "x" / "mine.jsonl").header["command"] == "kb"


def test_a_command_that_only_reads_writes_a_log_only_when_asked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    flash = tmp_path / "robot.flash"
    assert cli.main(["run", "--inprocess", "--quiet", "--no-log", "--track", RING, "--max-train-s", "2",
                     "--flash", str(flash)]) == 0
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    stored = flash.read_bytes()
    assert cli.main(["kb", "show", "--flash", str(flash)]) == 0
    assert cli.main(["config", "show", "--flash", str(flash)]) == 0
    assert list(work.iterdir()) == [] and "log:" not in capsys.readouterr().err
    assert flash.read_bytes() == stored
    # Asked for, by name or by an MCAP export, it is written as every session's is.
    assert cli.main(["kb", "show", "--flash", str(flash), "--log", "kb.jsonl"]) == 0
    assert cli.main(["config", "show", "--flash", str(flash), "--mcap", "cfg.mcap"]) == 0
    assert read_log(work / "kb.jsonl").header["command"] == "kb"
    assert (work / "cfg.mcap").stat().st_size > 0 and [p.name[:12] for p in (work / "logs").iterdir()] == ["djsm-config-"]
    # A session that drives the robot still logs by default.
    assert cli.main(["evaluate", "--flash", str(flash), "--inprocess", "--quiet", "--track", RING]) == 0
    assert sorted(p.name[:14] for p in (work / "logs").iterdir()) == ["djsm-config-20", "djsm-evaluate-"]


def test_default_log_path_is_utc_stamped(tmp_path: Path) -> None:
    import datetime as dt

    when = dt.datetime(2024, 5, 6, 7, 8, 9, tzinfo=dt.UTC)
    assert default_log_path("run", tmp_path, when) == tmp_path / "djsm-run-20240506T070809Z.jsonl.gz"


def test_a_log_watches_when_a_file_or_a_subscriber_takes_its_records(tmp_path: Path) -> None:
    with SessionLog(tmp_path / "w.jsonl", "run") as log:
        assert log.watching  # a file takes every record
    held = SessionLog(tmp_path / "held.jsonl", "run", hold=True)
    assert held.watching  # its file is made later, but it will take them all
    held.close()
    nothing = SessionLog(None, "run", mcap_path=tmp_path / "x.mcap")
    assert not nothing.watching  # no file, no subscriber: an MCAP is made from a file there is not
    nothing.subscribe(lambda record: None)
    assert nothing.watching  # a dashboard takes them
    nothing.close()
    assert not (tmp_path / "x.mcap").exists()


def test_an_error_that_ends_a_session_is_logged(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with SessionLog(tmp_path / "e.jsonl", "test"):
            raise RuntimeError("the port went away")
    err = read_log(tmp_path / "e.jsonl").events("error")
    assert err == [{"rec": "event", "t": err[0]["t"], "event": "error", "error": "RuntimeError",
                    "message": "the port went away"}]


def test_an_unwritable_log_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(LogError, match="cannot write the log"):
        SessionLog(tmp_path / "file" / "x.jsonl", "test")


def test_the_fast_path_writes_what_json_would(tmp_path: Path) -> None:
    from protocol import Event, Frame, Hello, Sensors, Telemetry, encode_payload

    messages = [Sensors(70000, (1, 1023, 0, 512)), Drive(5, 3, -255, 255, 2), Event(9, 1, 0, 2, 0x123),
                Hello(1, 256, 0xFFFFFFFF, 1709, 2048, 1000, 1024, 0), Telemetry(*range(16))]
    seen: list[logmod.Record] = []
    with SessionLog(tmp_path / "f.jsonl", "test") as log:
        log.subscribe(seen.append)
        for i, msg in enumerate(messages):
            log._tap("tx", Frame(msg.TYPE, i, encode_payload(msg)), msg)
    lines = (tmp_path / "f.jsonl").read_text().splitlines()[1:]
    frames = [r for r in seen if r["rec"] == "frame"]
    assert lines == [json.dumps(r, separators=(",", ":")) for r in frames]
    assert json.loads(lines[0])["fields"] == {"t_ms": 70000, "adc": [1, 1023, 0, 512]}
    assert len(lines) == len(messages)


def _consistent(log: Path, command: str) -> logmod.LogData:
    """The log of a finished session: its last link counters count exactly its frames."""
    data = read_log(log)
    final = data.last_link
    assert data.header["command"] == command and final is not None
    assert final["frames_tx"] == len(data.frames("tx")) > 0
    assert final["frames_rx"] == len([r for r in data.frames("rx") if not r.get("bad")]) > 0
    return data


def test_kb_config_and_evaluate_sessions_write_their_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    flash = tmp_path / "robot.flash"
    assert cli.main(["run", "--inprocess", "--quiet", "--track", RING, "--max-train-s", "5", "--flash", str(flash),
                     "--log", str(tmp_path / "run.jsonl")]) == 0
    assert cli.main(["kb", "show", "--flash", str(flash), "--log", str(tmp_path / "kb.jsonl")]) == 0
    assert cli.main(["config", "show", "--flash", str(flash), "--log", str(tmp_path / "cfg.jsonl")]) == 0
    assert cli.main(["evaluate", "--flash", str(flash), "--inprocess", "--quiet", "--track", RING,
                     "--log", str(tmp_path / "eval.jsonl")]) == 0
    err = capsys.readouterr().err
    for name in ("run", "kb", "cfg", "eval"):
        assert f"log: {tmp_path / name}.jsonl" in err
    evaluation = _consistent(tmp_path / "eval.jsonl", "evaluate")
    assert {p["phase"] for p in evaluation.poses()} == {"evaluation"}
    assert evaluation.result is not None and "training" not in evaluation.result
    kb = _consistent(tmp_path / "kb.jsonl", "kb")
    assert kb.frames("rx", "KB_ITEMS") and kb.meta["kb_command"] == "show"
    cfg = _consistent(tmp_path / "cfg.jsonl", "config")
    assert cfg.frames("rx", "CFG_BYTES")
    _consistent(tmp_path / "run.jsonl", "run")


@pytest.mark.slow
def test_a_default_run_logs_under_2_mb_and_replay_and_report_read_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "--quiet", "--json", "run.json"]) == 0  # `djsm run` as `make run` starts it
    err = capsys.readouterr().err
    (log,) = (tmp_path / "logs").iterdir()
    assert log.name.endswith(".jsonl.gz") and f"log: logs/{log.name}" in err
    assert log.stat().st_size < 2_000_000  # it was 8-10 MB of plain JSON Lines
    # Not a record lost: the log still holds exactly the frames the link counted.
    data = read_log(log)
    result = json.loads((tmp_path / "run.json").read_text())
    assert data.result == result
    assert len(data.frames("tx")) == result["link"]["frames_tx"] == data.last_link["frames_tx"]  # type: ignore[index]
    assert len([r for r in data.frames("rx") if not r.get("bad")]) == result["link"]["frames_rx"]
    assert len(data.events("phase")) == 5 and len(data.poses()) > 1000
    assert cli.main(["replay", str(log), "--speed", "0"]) == 0
    out = capsys.readouterr().out
    assert f"link: {result['link']['frames_tx']} tx / {result['link']['frames_rx']} rx frames" in out
    assert cli.main(["report", str(log), "-o", "report"]) == 0
    assert {"path.png", "learning.png", "timeline.png", "summary.md"} <= {p.name for p in (tmp_path / "report").iterdir()}


def test_a_compressed_log_cut_short_reads_up_to_its_last_flush(tmp_path: Path) -> None:
    path = tmp_path / "crash.jsonl.gz"
    writer = JsonlWriter(path)
    t = time.perf_counter()
    writer.write({"rec": "header", "t": 0.0, "format": "djsm-log", "version": 1, "command": "test"}, t)
    writer.write({"rec": "event", "t": 0.5, "event": "a"}, t)
    assert writer.write({"rec": "event", "t": 1.0, "event": "b"}, t + FLUSH_S)  # flushed
    writer.write({"rec": "event", "t": 1.5, "event": "c"}, t + FLUSH_S)  # still in the buffers
    cut = tmp_path / "cut.jsonl.gz"
    cut.write_bytes(path.read_bytes())  # what a SIGKILL now would leave: no gzip trailer
    assert cut.read_bytes()[:2] == b"\x1f\x8b"  # a .gz name is written compressed
    writer.close()
    assert [r.get("event") for r in iter_records(cut)] == [None, "a", "b"]
    assert [r.get("event") for r in iter_records(path)] == [None, "a", "b", "c"]
    plain = tmp_path / "old.jsonl"  # a log of before compression still reads
    plain.write_text("\n".join(json.dumps(r) for r in iter_records(path)) + "\n")
    assert [r.get("event") for r in iter_records(plain)] == [None, "a", "b", "c"]


def test_no_log_writes_none_and_still_drives_the_dashboard(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "--no-log", "--track", RING, "--max-train-s", "5", "--inprocess"]) == 0
    got = capsys.readouterr()
    assert "training   t=" in got.out and "evaluation start 4/4 t=" in got.out  # the plain progress lines
    assert "log:" not in got.err and list(tmp_path.iterdir()) == []
    assert cli.main(["run", "--no-log", "--mcap", "x.mcap", "--track", RING]) == 2
    assert "--no-log cannot go with --mcap" in capsys.readouterr().err


def test_a_sweep_writes_logs_only_when_asked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    monkeypatch.chdir(tmp_path)
    sweep = ["sweep", "--target", "P2", "--seeds", "2", "--track", RING, "--max-train-s", "5", "--quiet"]
    assert cli.main(sweep) == 0
    assert list(tmp_path.iterdir()) == []  # no ./logs, no per-run files
    assert cli.main([*sweep, "--json", "s.json", "--log-dir", "runs"]) == 0
    runs = json.loads((tmp_path / "s.json").read_text())["runs"]
    logs = sorted((tmp_path / "runs").iterdir())
    assert [p.name for p in logs] == ["djsm-sweep-seed-1.jsonl.gz", "djsm-sweep-seed-2.jsonl.gz"]
    for path, run in zip(logs, runs):
        data = read_log(path)
        assert data.result == run and data.meta["spec"]["seed"] == run["seed"]
        assert len(data.frames("tx")) == run["link"]["frames_tx"]
        # The meta of a `djsm run` log: the default's words print with their memory pair.
        assert data.meta["memory"] == ["sighted"] and data.meta["start_limit_s"] > 0
        words = [r["word"] for r in data.events("example")]
        assert words and all(re.fullmatch(r"[01]{8} [01]{2} [01]{4}", w) for w in words), words[:3]
