"""MCAP export, read back with the mcap package's own reader."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from logharness import RING, LoggedRun, logged_run

from host import cli
from host.logs.mcap import export_mcap
from host.logs.reader import read_log


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[LoggedRun, Path, dict[str, int]]:
    tmp = tmp_path_factory.mktemp("mcap")
    run = logged_run(tmp, seed=4, max_train_s=20.0)
    out = tmp / "run.mcap"
    return run, out, export_mcap(run.log, out)


def test_every_record_is_on_its_channel(exported: tuple[LoggedRun, Path, dict[str, int]]) -> None:
    run, out, counts = exported
    data = read_log(run.log)
    want = Counter(f"/link/{r['dir']}/{'bad' if r.get('bad') else r['type']}" for r in data.frames())
    want.update(f"/events/{r['event']}" for r in data.events())
    want["/robot/pose"] = want["/robot/state"] = len(data.poses())
    with open(out, "rb") as fh:
        reader = make_reader(fh)
        got = Counter(channel.topic for _, channel, _ in reader.iter_messages())
        summary = reader.get_summary()
    assert got == want == Counter(counts)
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(want.values())
    assert got["/link/tx/SENSORS"] == run.counters.ticks
    assert {s.encoding for s in summary.schemas.values()} == {"jsonschema"}
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}


def test_messages_carry_the_decoded_fields_and_the_pose(exported: tuple[LoggedRun, Path, dict[str, int]]) -> None:
    run, out, _ = exported
    data = read_log(run.log)
    drives = data.frames("rx", "DRIVE")
    poses = data.poses()
    with open(out, "rb") as fh:
        reader = make_reader(fh)
        got_drives = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/link/rx/DRIVE"])]
        got_poses = [(json.loads(m.data), m.log_time) for _, _, m in reader.iter_messages(topics=["/robot/pose"])]
        schema = next(s for s in reader.get_summary().schemas.values() if s.name == "djsm.DRIVE")
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got_drives[0] == {"seq": drives[0]["seq"], "n": drives[0]["n"], **drives[0]["fields"]}
    assert [d["t_ms"] for d in got_drives] == [d["fields"]["t_ms"] for d in drives]
    assert set(json.loads(schema.data)["properties"]) == {"seq", "n", "t_ms", "action", "pwm_left", "pwm_right",
                                                          "source"}
    pose, log_time = got_poses[-1]
    theta = poses[-1]["theta"]
    q = pose["pose"]["orientation"]
    assert pose["pose"]["position"]["x"] == poses[-1]["x"] and pose["frame_id"] == "track"
    assert math.atan2(2 * q["w"] * q["z"], 1 - 2 * q["z"] ** 2) == pytest.approx(theta)
    assert log_time == pose["timestamp"]["sec"] * 10**9 + pose["timestamp"]["nsec"]
    assert metadata["djsm.header"]["command"] == "run" and json.loads(metadata["djsm.header"]["version"]) == 1


def test_run_with_mcap_writes_both_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log, mcap = tmp_path / "r.jsonl", tmp_path / "r.mcap"
    code = cli.main(["run", "--inprocess", "--track", RING, "--max-train-s", "10", "--seed", "6", "--quiet",
                     "--log", str(log), "--mcap", str(mcap), "--json", str(tmp_path / "r.json")])
    assert code == 0
    assert f"log: {log}, MCAP: {mcap}" in capsys.readouterr().err
    result = json.loads((tmp_path / "r.json").read_text())
    with open(mcap, "rb") as fh:
        stats = make_reader(fh).get_summary().statistics
    frames = result["link"]["frames_tx"] + result["link"]["frames_rx"]
    assert stats.message_count > frames
    assert read_log(log).result == result
