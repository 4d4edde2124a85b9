"""``djsm verdicts``: the teacher's moves judged by a target's rules 1-4, state by state."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from protocol import FirmwareConfig
from sim import EdgeFollower, load_track

from host.lab.verdicts import teacher_verdicts
from paths import RING

P2 = 0b0010  # the seen-mask bit of sensor 2


def _rows(track: str, target: str) -> list:
    return teacher_verdicts(load_track(track), FirmwareConfig(target=target))


def test_a_target_that_always_holds_judges_every_change_by_rule_4_and_one_that_never_by_rule_1() -> None:
    always, never = _rows(RING, "TRUE"), _rows(RING, "FALSE")
    assert [r.rules[:3] for r in always] == [(0, 0, 0)] * len(always) and all(r.rules[3] for r in always)
    assert [r.rules[1:] for r in never] == [(0, 0, 0)] * len(never) and all(r.rules[0] for r in never)
    # The same drive either way: the target only judges it.
    assert [(r.seen, r.move, sum(r.rules)) for r in always] == [(r.seen, r.move, sum(r.rules)) for r in never]


def test_each_state_is_judged_once_with_the_teacher_s_move_and_the_rule_its_target_gives() -> None:
    rows = _rows("corners", "P2")
    teacher = EdgeFollower()
    assert len({r.seen for r in rows}) == len(rows) > 5
    for r in rows:
        adc = tuple(900 if r.seen >> k & 1 else 80 for k in range(4))
        assert teacher(adc) == r.move, r.state  # type: ignore[arg-type]
        on = bool(r.seen & P2)
        assert (r.rules[0] + r.rules[1] == 0) if on else (r.rules[2] + r.rules[3] == 0), r.state
        assert r.state[2:4] == ("01" if on else "10")


def test_on_corners_p2_gives_the_teacher_s_moves_both_verdicts_where_the_soft_target_gives_none() -> None:
    """What docs/djsm.md says of the two targets of the paper."""
    p2 = _rows("corners", "P2")
    assert any(r.positive and r.negative for r in p2)
    soft = _rows("corners", "P1 OR P2 OR P3 OR P4")
    assert all(r.negative == 0 for r in soft) and any(all(r.strict) for r in soft)


def test_the_command_prints_the_table_writes_json_and_refuses_a_bad_target_first(tmp_path: Path) -> None:
    out = tmp_path / "v.json"
    cmd = [sys.executable, "-m", "host.cli", "verdicts", "--track", RING, "--target", "P2", "--json", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    assert data["target"] == "P2" and data["states"]
    first = data["states"][0]
    assert first["positive"] == sum(first["rules"][k] for k in "234")
    assert f"{first['state']:<9} {first['move']:<4}" in p.stdout
    bad = tmp_path / "bad.json"
    p = subprocess.run([*cmd[:-4], "--target", "P5", "--json", str(bad)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2 and "'P5'" in p.stderr and "allowed" in p.stderr and not bad.exists()
