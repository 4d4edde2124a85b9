"""Runs as pure functions of their spec; training and evaluation behave as DESIGN says."""

from __future__ import annotations

import re

from pathlib import Path

import pytest

from host.errors import UsageError
from host.lab.experiment import RunSpec, evaluation_limit_s, move_pwm, run_experiment
from host.ui.tables import memory_of
from protocol import FirmwareConfig
from protocol.words import parse_word
from sim import BUILTIN_TRACKS, EdgeFollower, LineWorld, load_track
from sim.evaluation import evaluation_starts, run_start
from paths import RING


DESIGN_KEYS = {
    "result", "target", "seed", "variant", "track", "positive", "negative",
    "training", "evaluation", "link", "firmware",
}


def test_same_seed_same_json_other_seed_differs() -> None:
    a = run_experiment(RunSpec(seed=2, track=RING, max_train_s=40), where="inprocess")
    b = run_experiment(RunSpec(seed=2, track=RING, max_train_s=40), where="inprocess")
    c = run_experiment(RunSpec(seed=3, track=RING, max_train_s=40), where="inprocess")
    for r in (a, b, c):
        r.pop("timing")
    assert a == b
    assert a != c


def test_json_has_the_contract_keys() -> None:
    r = run_experiment(RunSpec(seed=5, track=RING, max_train_s=40), where="inprocess")
    assert DESIGN_KEYS <= r.keys()
    assert r["result"] in ("good", "bad")
    assert {"sim_seconds", "laps", "examples_pos", "examples_neg", "homes"} <= r["training"].keys()
    assert {"starts_passed", "laps"} <= r["evaluation"].keys()
    assert {"frames_tx", "frames_rx", "bytes_tx", "bytes_rx", "crc_errors", "dropped_frames"} <= r["link"].keys()
    assert {"ram_used", "eeprom_used"} <= r["firmware"].keys()
    assert r["firmware"]["ram_used"] <= 2048 and r["firmware"]["eeprom_used"] <= 1024
    # The paper's SSSSSSSS CCCC, with the variant's memory pairs between (DESIGN section 4).
    pairs = len(memory_of(r))
    for w in r["positive"] + r["negative"]:
        assert re.fullmatch(r"[01]{8} " + (r"[01]{%d} " % (2 * pairs) if pairs else "") + r"[01]{4}", w), w
        parse_word(w)
    assert (r["result"] == "good") == (r["evaluation"]["starts_passed"] == 4)
    assert r["training"]["examples_pos"] == len(r["examples"]["positive"])


def test_teacher_mode_learns_only_positive_examples() -> None:
    r = run_experiment(RunSpec(seed=1, track=RING, mode="teacher", max_train_s=40), where="inprocess")
    assert r["training"]["examples_pos"] > 0
    assert r["training"]["examples_neg"] == 0 and r["negative"] == []
    assert r["training"]["homes"] == 0


@pytest.mark.parametrize("track", BUILTIN_TRACKS)
def test_builtin_teacher_is_good_with_the_firmware_moves(track: str) -> None:
    """DESIGN section 5's sanity check, with the PWM the firmware's defaults drive."""
    t = load_track(track)
    config = FirmwareConfig()
    pwm = move_pwm(config)
    teacher = EdgeFollower()
    world = LineWorld(t)
    limit = evaluation_limit_s(t, config)
    for pose in evaluation_starts(t):
        result = run_start(world, lambda obs: pwm[teacher(obs.adc)], pose, limit)
        assert result.passed, (track, pose, result)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (RunSpec(target="P2 AND"), "expected P1..P4"),
        (RunSpec(target="P7"), "unexpected 'P7'"),
        (RunSpec(track="no/such/track.json"), "no/such/track.json"),
        (RunSpec(variant="best"), "'best' is neither a preset nor a feature; allowed presets: default, paper"),
        (RunSpec(variant="default+wings"), "'wings' is not a feature; allowed features: forward, retreat"),
        (RunSpec(variant="paper+cases"), "'cases' needs 'analogy'"),
        (RunSpec(mode="dream"), "mode 'dream'"),
    ],
)
def test_bad_input_is_refused_before_anything_starts(spec: RunSpec, message: str) -> None:
    with pytest.raises(UsageError, match=message.replace("(", "\\(").replace(".", "\\.")):
        run_experiment(spec, where="subprocess")


def _probe_with_rules(tmp_path: Path, rules: list[int]) -> dict[str, int]:
    from host.runtime import flasher
    from host.lab.experiment import teacher_match
    from host.runtime.firmware_process import InProcessFirmware
    from host.runtime.kb_tools import write_kb
    from host.runtime.session import KbSnapshot, Session

    with InProcessFirmware(tmp_path / "probe.flash") as link:
        flasher.upload(link, FirmwareConfig(seed=3))
        write_kb(link, KbSnapshot(hypotheses_pos=tuple(rules)), save=False)
        track = load_track(RING)
        return teacher_match(Session(link, LineWorld(track), track), 0)


def test_teacher_match_counts_the_states_moved_as_the_teacher(tmp_path: Path) -> None:
    from protocol import Action
    from protocol.words import make_word, sensor_vector

    teacher = EdgeFollower()
    rules = []
    for mask in range(16):
        sees = tuple(bool(mask >> k & 1) for k in range(4))
        adc = tuple(900 if s else 100 for s in sees)
        rules.append(make_word(sensor_vector(sees), Action[teacher(adc)]))  # type: ignore[arg-type]
    no_training = {"met": 0, "same_met": 0, "differing": []}
    assert _probe_with_rules(tmp_path, rules) == {"states": 16, "by_rule": 16, "same": 16, **no_training}
    wrong = rules[:5] + [(rules[5] & ~0xF) | (0x1 if rules[5] & 0xF != 0x1 else 0x2)] + rules[6:]
    assert _probe_with_rules(tmp_path, wrong) == {"states": 16, "by_rule": 16, "same": 15, **no_training}
    assert _probe_with_rules(tmp_path, []) == {"states": 16, "by_rule": 0, "same": 0, **no_training}


def test_the_lost_state_is_probed_as_the_teacher_met_it_after_the_line(tmp_path: Path) -> None:
    """With the memory pair ``sighted`` the lost state the teacher meets is "lost, the line
    seen since the start": probed first, before any line state, it would be another one."""
    from protocol import Action
    from protocol.words import make_word, memory_pair, sensor_vector
    from host.lab.experiment import PROBE_ORDER

    assert PROBE_ORDER[-1] == 0 and sorted(PROBE_ORDER) == list(range(16))
    teacher = EdgeFollower()
    lost_seen = make_word(sensor_vector((False,) * 4) | memory_pair(1, True), Action[teacher((100,) * 4)])  # type: ignore[arg-type]
    lost_unseen = make_word(sensor_vector((False,) * 4) | memory_pair(1, False), Action["B"])
    sees_2 = make_word(sensor_vector((False, True, False, False)) | memory_pair(1, True),
                       Action[teacher((100, 900, 100, 100))])  # type: ignore[arg-type]
    from host.runtime import flasher
    from host.lab.experiment import teacher_match
    from host.runtime.firmware_process import InProcessFirmware
    from host.runtime.kb_tools import write_kb
    from host.runtime.session import KbSnapshot, Session

    with InProcessFirmware(tmp_path / "probe.flash") as link:
        flasher.upload(link, RunSpec(seed=3, variant="default").firmware_config())
        write_kb(link, KbSnapshot(examples_pos=(lost_seen, lost_unseen, sees_2)), save=False)
        track = load_track(RING)
        m = teacher_match(Session(link, LineWorld(track), track), 0, met=(0, 2))
    assert m["same_met"] == m["met"] == 2 and m["differing"] == []


def test_a_default_robot_taught_on_corners_moves_as_the_teacher_in_every_state_it_met() -> None:
    r = run_experiment(RunSpec(seed=1, track="corners", mode="teacher"), where="inprocess")
    m = r["teacher_match"]
    assert m["met"] >= 8 and m["same_met"] == m["met"] and m["differing"] == [], m
    assert r["result"] == "good" and r["evaluation"]["lap_time_ratio"] <= 1.1


def test_a_teacher_run_reports_its_match() -> None:
    r = run_experiment(RunSpec(seed=1, track=RING, mode="teacher", variant="paper", max_train_s=40),
                       where="inprocess")
    m = r["teacher_match"]
    # On a ring the teacher meets few states, each with its own move: one example each,
    # and a single example is no JSM hypothesis, so the paper's robot knows no rule.
    assert m["states"] == 16 and m["met"] == len(r["training"]["teacher_states"]) >= 2
    assert m["by_rule"] == m["same_met"] == 0 and r["result"] == "bad"
    exact = run_experiment(RunSpec(seed=1, track=RING, mode="teacher", variant="paper+exact", max_train_s=40),
                           where="inprocess")
    assert exact["teacher_match"]["same_met"] == exact["teacher_match"]["met"] == m["met"]
    # On the ring the teacher meets two states only: a start whose noise shows the robot a
    # third (one the teacher never met) draws its moves there, and fails by rule share.
    starts = exact["evaluation"]["starts"]
    assert sum(s["passed"] for s in starts) >= 3 and exact["evaluation"]["lap_time_ratio"] <= 1.1
    assert all(s["passed"] or s["reason"] == "rule_share" for s in starts)
    assert "teacher_match" not in run_experiment(RunSpec(seed=1, track=RING, max_train_s=20), where="inprocess")


def test_lap_budget_counts_the_way_to_a_home_once() -> None:
    # reflex_v2 (the default when this was found) on corners, seed 67: its lap budget runs out on the tick of its one home.
    r = run_experiment(RunSpec(seed=67, track="corners", variant="reflex_v2"), where="inprocess")
    training = r["training"]
    assert training["homes"] == 1 and not training["complete"]
    assert 1.99 <= training["laps"] <= 2.01, training  # counted twice, it stopped at 1.3 and said 3.8


def test_lap_budget_counts_no_jump_of_progress_off_the_line() -> None:
    # The paper's method on corners, seed 2, never leaves its off-line home; there the
    # nearest centreline point jumps 1.9 m between two segments and back, which counted
    # as laps and ended training after 12.4 s with "2.37 laps".
    r = run_experiment(RunSpec(seed=2, track="corners", variant="paper", max_train_s=60), where="inprocess")
    training = r["training"]
    assert training["homes"] >= 1
    assert training["sim_seconds"] == 60.0 and training["laps"] < 0.5, training
