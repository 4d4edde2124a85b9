"""``djsm run --flash`` keeps what the robot learned; ``djsm evaluate --flash`` judges it again
from that flash, in work mode, learning nothing, with the same ``evaluation`` block."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from host import cli
from host.lab.experiment import RunSpec, evaluate_only, run_experiment
from host.runtime import kb_tools
from paths import RING

KB_KEYS = ("positive", "negative", "examples")


def test_a_trained_robot_keeps_what_it_learned(flash_path: Path) -> None:
    # Seed 5 of analogy_v1 learns a rule set on the ring within 20 s that drives every tick
    # from any start (rule share 1.0): evaluating it again from flash must find it as good.
    # A base that needed lucky draws would be bad by the rule share, whatever the draws.
    run = run_experiment(RunSpec(seed=5, track=RING, max_train_s=20, variant="analogy_v1"), where="inprocess",
                         flash=str(flash_path))
    assert run["result"] == "good"
    with kb_tools.robot_link(flash=flash_path) as (link, _hello):
        saved = kb_tools.kb_json(kb_tools.read_kb(link))
    assert saved == {k: run[k] for k in KB_KEYS}
    before = flash_path.read_bytes()
    again = evaluate_only("inprocess", str(flash_path), RING, seed=5)
    assert {k: again[k] for k in KB_KEYS} == saved  # evaluating learned nothing
    assert again["result"] == "good"
    assert again["evaluation"].keys() == run["evaluation"].keys()
    assert again["evaluation"]["starts_passed"] == 4
    assert again["firmware"]["config_crc"] == run["firmware"]["config_crc"]
    assert flash_path.read_bytes() == before  # and changed nothing in flash


@pytest.mark.slow
def test_run_then_evaluate_from_the_flash_file_over_a_real_pty(tmp_path: Path) -> None:
    flash = tmp_path / "robot.flash"

    def djsm(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "host.cli", *args], capture_output=True, text=True,
                              timeout=300, cwd=tmp_path, stdin=subprocess.DEVNULL)

    p = djsm("run", "--seed", "1", "--track", RING, "--max-train-s", "20", "--flash", str(flash), "--quiet",
             "--json", "run.json")
    assert p.returncode == 0, p.stderr
    p = djsm("evaluate", "--flash", str(flash), "--track", RING, "--quiet", "--json", "eval.json")
    assert p.returncode == 0, p.stderr
    run, ev = json.loads((tmp_path / "run.json").read_text()), json.loads((tmp_path / "eval.json").read_text())
    assert ev["positive"] and {k: ev[k] for k in KB_KEYS} == {k: run[k] for k in KB_KEYS}
    assert ev["evaluation"].keys() == run["evaluation"].keys()
    assert ev["result"] == ("good" if ev["evaluation"]["starts_passed"] == 4 else "bad")
    assert f"result      {ev['result']}" in p.stdout and "flash: ok" in p.stdout
    assert ev["timing"]["where"] == "subprocess"


def test_evaluate_needs_an_existing_flash_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "none.flash"
    assert cli.main(["evaluate", "--flash", str(missing), "--quiet"]) == 2
    assert "no flash file" in capsys.readouterr().err
    assert not missing.exists()
