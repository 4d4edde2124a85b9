"""The C firmware against the model: the same frames in, the same frames out.

Both builds of the C firmware are held to the model: ``avr`` (the ATmega328P build in
simavr, over a real pty) and ``native`` (the same sources compiled for this machine,
in this process).  For one config and seed the host runs the same closed loop
(training by reinforcement, then work mode from an evaluation start) on the model in
this process and on the C build.  Every frame the firmware sends must be the model's
byte for byte, with its sequence number, except, for the AVR, the RAM figure that HELLO
and TELEMETRY report (the real build's, by design; the native build reports the
model's); since the loop is closed, equal answers also mean the C build was fed the
same SENSORS stream.  Both end with the same knowledge base.  A short ``djsm run
--avr`` writes the JSON of the same run on the model, timing and that RAM figure
aside, and a sweep on the native build writes the model's runs.
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from host.lab.experiment import RunSpec, run_experiment
from host.lab.presets import parse_variant
from host.runtime import flasher
from host.runtime.firmware_process import firmware_link
from host.runtime.link import Link
from host.runtime.session import KbSnapshot, Session
from protocol import ConflictPolicy, FirmwareConfig, Frame, KbClear, Message, Mode, MsgType
from sim import LineWorld, load_track
from sim.evaluation import evaluation_starts
from paths import RING

TRACKS = (RING, "oval")
SEEDS = (1, 2, 3)
PRESETS = ("paper", "default", "memory_v2", "memory_v3")
TRAIN_TICKS = 900
WORK_TICKS = 250
#: Where HELLO and TELEMETRY carry ram_used (payload offsets): the real build's figure.
RAM_FIELD = {MsgType.HELLO: 7, MsgType.TELEMETRY: 34}


#: The C firmware's builds, each held to the model (conftest's ``backend`` fixture builds them).
C_BUILDS = ("avr", "native")


def comparable(frames: list[tuple[int, int, bytes]], backend: str) -> list[tuple[int, int, bytes]]:
    """Frames as compared with ``backend``'s: for the AVR, the RAM figure zeroed."""
    if backend != "avr":
        return frames
    out = []
    for typ, seq, payload in frames:
        at = RAM_FIELD.get(typ)
        if at is not None:
            payload = payload[:at] + b"\0\0" + payload[at + 2:]
        out.append((typ, seq, payload))
    return out


def closed_loop(where: str, variant: str, seed: int, track_name: str, conflict: int = ConflictPolicy.SPECIFIC,
                target: str = "P2", train_ticks: int = TRAIN_TICKS) -> tuple[list, list, KbSnapshot]:
    """Frames the firmware sent, frames the host sent, and the final knowledge base."""
    rx: list[tuple[int, int, bytes]] = []
    tx: list[tuple[int, int, bytes]] = []

    def attach(link: Link) -> None:
        def tap(direction: str, frame: Frame, msg: Message | None) -> None:
            (rx if direction == "rx" else tx).append((frame.type, frame.seq, frame.payload))
        link.taps.append(tap)

    config = FirmwareConfig(seed=seed, target=target, features=parse_variant(variant).bits, conflict=conflict)
    track = load_track(track_name)
    with firmware_link(where, attach=attach) as link:
        flasher.upload(link, config)
        link.command(KbClear())
        session = Session(link, LineWorld(track), track)
        session.follow_kb(KbSnapshot())
        session.set_mode(Mode.LEARN_RL)
        obs = session.world.reset(seed=seed)
        for _ in range(train_ticks):
            drive = session.tick(obs)
            obs = session.world.step(drive.pwm_left, drive.pwm_right)
        session.set_mode(Mode.WORK)
        obs = session.world.reset(seed=seed, pose=evaluation_starts(track)[0])
        for _ in range(WORK_TICKS):
            drive = session.tick(obs)
            obs = session.world.step(drive.pwm_left, drive.pwm_right)
        session.set_mode(Mode.IDLE)
        kb = session.read_kb()
        session.status()
    return rx, tx, kb


@functools.cache
def model_loop(*args: Any, **kwargs: Any) -> tuple[list, list, KbSnapshot]:
    """The model's side of a closed loop, made once for both C builds (under ``--dist
    loadfile`` a module's tests share one worker, so they share this cache too)."""
    return closed_loop("inprocess", *args, **kwargs)


@pytest.mark.parametrize("backend", C_BUILDS, indirect=True)
@pytest.mark.parametrize("track", TRACKS, ids=("ring", "oval"))
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("variant", PRESETS)
def test_the_c_firmware_answers_as_the_model_byte_for_byte(variant: str, seed: int, track: str,
                                                           backend: str) -> None:
    model_rx, model_tx, model_kb = model_loop(variant, seed, track)
    c_rx, c_tx, c_kb = closed_loop(backend, variant, seed, track)
    model_rx, c_rx = comparable(model_rx, backend), comparable(c_rx, backend)
    assert len(c_rx) == len(model_rx)
    for i, (want, got) in enumerate(zip(model_rx, c_rx)):
        assert got == want, f"frame {i} of the firmware differs: model {want}, {backend} {got}"
    assert c_tx == model_tx  # hence the same SENSORS stream
    assert c_kb == model_kb
    kinds = {t for t, _, _ in model_rx}
    assert {MsgType.DRIVE, MsgType.EVENT}.issubset(kinds)
    assert model_kb.examples_pos or model_kb.examples_neg


#: The switches neither preset sets, the other conflict policies, other targets.
OTHERS = [
    ("paper+forward+retreat+patient+eager+negcases", ConflictPolicy.FIRST, "P2"),
    ("default+always+negcases", ConflictPolicy.VOTE, "P1 OR P2"),
    ("jsm_v1+patient", ConflictPolicy.RANDOM, "P2 AND NOT P3"),
    ("reflex_v1+crossing+eager", ConflictPolicy.SPECIFIC, "(P2 | P3)"),
    # Memory pairs in the state and the exact example first.
    ("reflex_v2+side+sighted+exact", ConflictPolicy.SPECIFIC, "P2"),
    ("paper+side+exact", ConflictPolicy.VOTE, "P2"),
    ("jsm_v1+sighted+wide+side", ConflictPolicy.FIRST, "P1 OR P2"),
    # A rule's move judged patiently, the way back to the target cut to half the timeout.
    ("jsm_v1+patient+steady", ConflictPolicy.VOTE, "P2"),
    ("paper+forward+retreat+patient+brief+closed", ConflictPolicy.SPECIFIC, "P2 AND NOT P3"),
    # F first among the untried moves on the target, with eager for once all are tried,
    # and the latest verdict standing.
    ("jsm_v1+untried+ahead+eager+revise", ConflictPolicy.FIRST, "P1 OR P2 OR P3 OR P4"),
    # B first when lost after the line was seen, and F first only with the line under
    # an inner sensor: a case whose knowledge base each of the two changes in 600 ticks.
    ("jsm_v1+revise+retreat+untried+astern+sighted+ahead+central", ConflictPolicy.VOTE, "P1 OR P2"),
    # A one-tick state a passage: the move before it judged by the state after it.
    ("paper+forward+strict+settle", ConflictPolicy.SPECIFIC, "P2"),
    # The turn toward a lone outer sensor first (the first case's frames change with it
    # in its 600 ticks), and all moves drawn where each was judged bad (the second's).
    ("jsm_v1+untried+spent+toward", ConflictPolicy.SPECIFIC, "P1 OR P2 OR P3 OR P4"),
    ("memory_v5+spent+toward", ConflictPolicy.SPECIFIC, "P2"),
    # A rule's move that ends within a few ticks on a wide line not judged: the case's
    # knowledge base changes with it in its 600 ticks.
    ("jsm_v1+fleeting", ConflictPolicy.SPECIFIC, "P1 OR P2 OR P3 OR P4"),
    # A pivot away from a line on one half of the row judged when it loses the line: the
    # case's DRIVE frames change with it in its 600 ticks.
    ("jsm_v1+patient+steady+away", ConflictPolicy.SPECIFIC, "P4"),
    # A pivot that leaves the target with the line on its own side judged good: a bit of
    # the feature field's second word.
    ("jsm_v1+strict+inward", ConflictPolicy.SPECIFIC, "P2"),
    # ... and one that loses the line from its own side: a case whose frames change
    # with it in its 600 ticks.
    ("jsm_v1+strict+chase", ConflictPolicy.SPECIFIC, "P1 OR P2 OR P3 OR P4"),
    # ... and one that loses the line from a corner's vertex, three sensors seeing.
    ("jsm_v1+strict+vertex", ConflictPolicy.SPECIFIC, "P2"),
    # The turn toward the line first off the target, where it is on one half of the row.
    ("jsm_v1+untried+seek", ConflictPolicy.SPECIFIC, "P2"),
    # In the lost state only its own rules, under both conflict policies that pass over
    # the embedded hypotheses again: a C build that ignored the switch fails each case.
    ("jsm_v1+retreat+sighted+blind", ConflictPolicy.VOTE, "P1 OR P2"),
    ("jsm_v1+sighted+blind", ConflictPolicy.RANDOM, "P1 OR P2 OR P3 OR P4"),
    # A pivot good in the states it passed on its way: the case's knowledge base changes
    # with it in its 600 ticks.
    ("memory_v13+passed", ConflictPolicy.SPECIFIC, "P3"),
    # The states passed sharing the verdict only once the lost state has a way back: the
    # case's knowledge base is not memory_v14's.
    ("memory_v14+grounded", ConflictPolicy.SPECIFIC, "P3"),
    # The pivot under way carried on where three or more sensors see the line: the
    # case's DRIVE frames and knowledge base are not memory_v15's.
    ("memory_v15+carry", ConflictPolicy.SPECIFIC, "P4"),
]


@pytest.mark.parametrize("backend", C_BUILDS, indirect=True)
@pytest.mark.parametrize("variant, conflict, target", OTHERS, ids=[v for v, _, _ in OTHERS])
def test_every_other_switch_and_conflict_policy_answers_as_the_model(variant: str, conflict: int,
                                                                     target: str, backend: str) -> None:
    assert_loops_alike(backend, variant, 4, RING, conflict, target, train_ticks=600)


def assert_loops_alike(backend: str, *args: Any, **kwargs: Any) -> None:
    """The C build's closed loop sends the model's frames and ends with its knowledge base."""
    model = model_loop(*args, **kwargs)
    board = closed_loop(backend, *args, **kwargs)
    assert comparable(board[0], backend) == comparable(model[0], backend)
    assert board[1] == model[1] and board[2] == model[2]


#: Switches that act only where a segment lies across the row, at a corner, which the
#: ring never shows: cases on `corners` instead, long enough to differ from the preset
#: without the switch.
ON_CORNERS = [
    # A rule's pivot going on into "all four see": DRIVE frames of source hypothesis
    # where memory_v16 draws.
    ("memory_v16+onward", 4, "P2", 600),
]


@pytest.mark.parametrize("backend", C_BUILDS, indirect=True)
@pytest.mark.parametrize("variant, seed, target, ticks", ON_CORNERS, ids=[v for v, _, _, _ in ON_CORNERS])
def test_the_corner_switches_answer_as_the_model(variant: str, seed: int, target: str, ticks: int,
                                                 backend: str) -> None:
    assert_loops_alike(backend, variant, seed, "corners", ConflictPolicy.SPECIFIC, target, train_ticks=ticks)


def test_a_short_djsm_run_on_the_avr_writes_the_models_json(tmp_path: Path, avr_built: None) -> None:
    runs = {}
    for where in ("--avr", "--inprocess"):
        out = tmp_path / f"run{where}.json"
        p = subprocess.run([sys.executable, "-m", "host.cli", "run", where, "--track", RING, "--seed", "3",
                            "--max-train-s", "20", "--quiet", "--log", str(tmp_path / f"run{where}.jsonl"),
                            "--json", str(out)],
                           capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
        assert p.returncode == 0, p.stderr
        runs[where] = json.loads(out.read_text())
    avr, model = runs["--avr"], runs["--inprocess"]
    assert avr["timing"]["where"] == "avr"
    assert avr["firmware"]["ram_used"] <= 2048 and avr["firmware"]["ram_used"] != model["firmware"]["ram_used"]
    for r in (avr, model):
        r.pop("timing")
        r["firmware"].pop("ram_used")
    assert avr == model
    assert avr["training"]["sim_seconds"] <= 20.0 and avr["link"]["crc_errors"] == 0


@pytest.mark.parametrize("backend", C_BUILDS, indirect=True)
def test_a_teacher_run_on_the_c_firmware_is_the_models(backend: str) -> None:
    spec = RunSpec(seed=2, track=RING, variant="paper", mode="teacher", max_train_s=4.0)
    model = run_experiment(spec, where="inprocess")
    board = run_experiment(spec, where=backend)
    for r in (model, board):
        r.pop("timing")
        if backend == "avr":
            r["firmware"].pop("ram_used")
    assert board == model and model["training"]["examples_pos"] > 0


def test_a_sweep_on_the_native_firmware_writes_the_models_runs(tmp_path: Path, native_built: None) -> None:
    """`djsm sweep --firmware native` and `--firmware model`: the same runs, field for field
    (the RAM figure too), only the timing differs; the sweep says which ran."""
    out = {}
    for firmware in ("native", "model"):
        out[firmware] = tmp_path / f"{firmware}.json"
        p = subprocess.run([sys.executable, "-m", "host.cli", "sweep", "--target", "P1 OR P2", "--seeds", "2",
                            "--track", RING, "--variant", "default+side", "--max-train-s", "30", "--quiet",
                            "--firmware", firmware, "--json", str(out[firmware])],
                           capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
        assert p.returncode == 0, p.stderr
        assert f"firmware {firmware}" in p.stdout
    native, model = (json.loads(out[f].read_text()) for f in ("native", "model"))
    assert native["timing"]["firmware"] == "native" and model["timing"]["firmware"] == "model"
    assert [r["timing"]["where"] for r in native["runs"]] == ["native", "native"]
    for sweep in (native, model):
        sweep.pop("timing")
        for r in sweep["runs"]:
            r.pop("timing")
    assert native == model
    assert any(r["training"]["examples_pos"] for r in model["runs"])
