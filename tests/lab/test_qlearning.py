"""Tabular Q-learning on the env, its greedy controller under DESIGN section 5, djsm baseline."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from host.cli import main
from host.errors import UsageError
from host.lab.baseline import DJSM, QLEARNING, budget_summary, parse_budgets
from host.lab.experiment import evaluation_limit_s
from host.lab.gym_env import MOVES, LineFollowEnv
from host.lab.qlearning import QParams, QPolicy, episode_return, evaluate, train
from protocol import FirmwareConfig
from sim import EdgeFollower, LineWorld, load_track
from sim.evaluation import evaluation_starts, run_start
from paths import RING


def test_same_seed_same_q_table_other_seed_differs() -> None:
    a = train(LineFollowEnv(RING, "P2"), 8.0, seed=5)
    b = train(LineFollowEnv(RING, "P2"), 8.0, seed=5)
    c = train(LineFollowEnv(RING, "P2"), 8.0, seed=6)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.visits, b.visits)
    assert not np.array_equal(a.q, c.q)


def test_budget_is_simulated_seconds_summed_over_episodes() -> None:
    policy = train(LineFollowEnv(RING, "P2", max_episode_s=1.0), 5.0, seed=1)
    assert policy.train_sim_s == 5.0
    assert policy.steps == 500 and policy.episodes >= 5
    held = train(LineFollowEnv(RING, "P2", decision_ticks=3), 1.0, seed=1)
    assert held.steps == 34 and held.train_sim_s == pytest.approx(1.02)
    with pytest.raises(UsageError):
        train(LineFollowEnv(RING, "P2"), 0.0, seed=1)
    with pytest.raises(UsageError):
        train(LineFollowEnv(RING, "P2"), 1.0, seed=1, params=QParams(gamma=1.0))


def test_greedy_policy_after_training_beats_a_random_policy() -> None:
    policy = train(LineFollowEnv(RING, "P2"), 60.0, seed=3)
    # Started on the line, as the evaluation starts: T = P2 rewards staying on its edge.
    env = LineFollowEnv(RING, "P2", max_episode_s=20.0, start="line")
    rng = np.random.default_rng(0)
    greedy = [episode_return(env, policy.action, seed) for seed in (1, 2, 3)]
    rand = [episode_return(env, lambda _mask: int(rng.integers(4)), seed) for seed in (1, 2, 3)]
    assert sum(greedy) > 5 * sum(rand)
    assert policy.visits.sum() == policy.steps


def _teacher_table() -> np.ndarray:
    q = np.zeros((16, 4))
    teacher = EdgeFollower()
    for mask in range(16):
        adc = tuple(920 if mask >> k & 1 else 80 for k in range(4))
        q[mask, MOVES.index(teacher(adc))] = 1.0  # type: ignore[arg-type]
    return q


def test_controller_runs_under_the_design_evaluation_and_a_teacher_table_is_good() -> None:
    track = load_track(RING)
    # A table whose every state was visited in training: what it does is what it learned.
    policy = QPolicy(q=_teacher_table(), visits=np.ones((16, 4), np.int64))
    result = evaluate(policy, track)
    assert result["result"] == "good" and result["starts_passed"] == 4 and result["rule_share"] == 1.0
    # The same moves with no state ever visited: the tie rule, not knowledge, drives.
    untrained = evaluate(QPolicy(q=_teacher_table()), track)
    assert untrained["result"] == "bad" and untrained["result_v1"] == "good" and untrained["rule_share"] == 0.0
    assert result["time_limit_s"] == pytest.approx(evaluation_limit_s(track, FirmwareConfig()), abs=1e-3)
    # The controller is a plain sim controller: run_start drives it directly.
    start = run_start(LineWorld(track), policy.controller(), evaluation_starts(track)[1], 30.0)
    assert start.passed


def test_summary_time_to_good_is_the_smallest_good_budget() -> None:
    def run(method: str, seed: int, budget: float, good: bool, used: float) -> dict[str, object]:
        return {"method": method, "seed": seed, "budget_s": budget, "result": "good" if good else "bad",
                "train_sim_s": used, "complete": used < budget}

    runs = [
        run(DJSM, 1, 15, False, 15), run(DJSM, 1, 30, True, 22), run(DJSM, 1, 60, True, 22),
        run(DJSM, 2, 15, False, 15), run(DJSM, 2, 30, False, 30), run(DJSM, 2, 60, False, 60),
        run(QLEARNING, 1, 15, False, 15), run(QLEARNING, 1, 30, False, 30), run(QLEARNING, 1, 60, True, 60),
        run(QLEARNING, 2, 15, False, 15), run(QLEARNING, 2, 30, True, 30), run(QLEARNING, 2, 60, False, 60),
    ]
    s = budget_summary(runs)
    assert list(s) == [DJSM, QLEARNING]
    assert s[DJSM]["budgets"]["30"] == {"good": 1, "count": 2, "good_rate": 0.5, "median_train_s": 26.0,
                                        "complete": 1}
    assert s[DJSM]["time_to_good"]["per_seed"] == {"1": {"budget_s": 30, "train_sim_s": 22}, "2": None}
    assert s[DJSM]["time_to_good"]["never"] == 1 and s[DJSM]["time_to_good"]["median_train_s"] == 22
    assert s[QLEARNING]["time_to_good"]["median_budget_s"] == 45 and s[QLEARNING]["time_to_good"]["never"] == 0


def test_budgets_parse_and_bad_ones_are_usage_errors() -> None:
    assert parse_budgets("30, 15,60") == (15.0, 30.0, 60.0)
    for bad in ("", "15,x", "0,15", "15,15"):
        with pytest.raises(UsageError):
            parse_budgets(bad)


def test_baseline_command_on_tiny_inputs_writes_every_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "baseline.json"
    code = main(["baseline", "--target", "P2", "--track", RING, "--seeds", "1", "--budgets", "5,10",
                 "--jobs", "2", "--json", str(out), "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "djsm good" in printed and "qlearning good" in printed and "become good" in printed
    data = json.loads(out.read_text())
    assert {"target", "track", "variant", "seeds", "budgets_s", "qlearning_params", "summary", "runs"} <= data.keys()
    assert data["budgets_s"] == [5.0, 10.0]
    assert sorted((r["method"], r["budget_s"]) for r in data["runs"]) == [
        (DJSM, 5.0), (DJSM, 10.0), (QLEARNING, 5.0), (QLEARNING, 10.0)]
    for r in data["runs"]:
        assert {"seed", "result", "train_sim_s", "starts_passed", "evaluation", "complete", "wall_s"} <= r.keys()
        assert r["train_sim_s"] <= r["budget_s"] + 1e-9
    for method in (DJSM, QLEARNING):
        assert {"budgets", "time_to_good"} <= data["summary"][method].keys()
        assert {"5", "10"} == data["summary"][method]["budgets"].keys()
    q_run = next(r for r in data["runs"] if r["method"] == QLEARNING)
    assert len(q_run["q"]) == 16 and len(q_run["greedy"]) == 16


def test_baseline_command_rejects_a_bad_target_before_running(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["baseline", "--target", "P5", "--seeds", "1", "--budgets", "5"]) == 2
    assert "P5" in capsys.readouterr().err
