"""The README's learning goals: each per-cell goal is judged on its worst cell, named."""

from __future__ import annotations

from typing import Any

from host.lab.pages import learning_goals
from host.lab.presets import canonical
from host.lab.studies import PAPER_TARGETS, Plan
from paths import RING

PLAN = Plan(tracks=(RING,))
REC = canonical(PLAN.recommended)


def run(target: str, good: bool = True, ratio: float = 1.0, complete: bool = True, track: str = "ring",
        variant: str = REC, **extra: Any) -> dict[str, Any]:
    return {"variant": variant, "target": target, "track": track, "result": "good" if good else "bad",
            "result_v1": "good" if good else "bad", "positive": ["x"], "negative": [],
            "training": {"sim_seconds": 30.0, "laps": 1.5, "complete": complete, "stuck_under_rule_s": 0.0,
                         "homes": 0},
            "evaluation": {"rule_share": 1.0, "lap_time_ratio": ratio}, **extra}


def studies(**change: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    match = {"met": 3, "same_met": 3}
    runs = {
        "recommended": [run(t) for t in PAPER_TARGETS for _ in range(20)],
        "recommended control": [run(t, good=False) for t in PAPER_TARGETS for _ in range(20)],
        "generalisation": [run("P3", track="hairpin") for _ in range(20)],
        "teacher": [run("P2", teacher_match=match) for _ in range(20)],
    }
    runs.update(change)
    return runs


def verdicts(runs: dict[str, list[dict[str, Any]]]) -> dict[str, tuple[str, bool]]:
    return {goal: (measured, met) for goal, _, measured, met in learning_goals(PLAN, runs)}


def test_every_goal_met_by_runs_that_meet_them() -> None:
    got = verdicts(studies())
    assert len(got) == 10 and all(met for _, met in got.values()), got


def test_one_cell_under_a_goal_is_a_no_that_names_the_cell() -> None:
    soft = PAPER_TARGETS[1]
    rec = [run("P2") for _ in range(20)] + [run(soft, good=i >= 2) for i in range(20)]
    got = verdicts(studies(recommended=rec))
    assert got["good, each built-in track and target"] == (f"90% ({soft}, ring)", False)
    slow = [run("P2", ratio=1.5 if i < 11 else 1.0) for i in range(20)] + [run(soft) for _ in range(20)]
    got = verdicts(studies(recommended=slow))
    assert got["median two-lap time / teacher's, each of them"] == ("1.50 (P2, ring)", False)
    assert got["good, each built-in track and target"][1]


def test_the_controls_the_laps_the_set_never_tuned_on_and_the_teacher_can_each_say_no() -> None:
    control = [run("P2", good=i == 0) for i in range(20)]
    assert verdicts(studies(**{"recommended control": control}))[
        "untrained control (training cut to 0.01 s) good"] == ("1 of 20", False)
    rec = [run(t, complete=i % 4 != 0) for t in PAPER_TARGETS for i in range(20)]
    assert verdicts(studies(recommended=rec))["training complete within two laps, of all those runs"] == \
        ("30 of 40 (75.0%)", False)
    # Short of the bound by less than a whole percent: the figure shown does not reach it.
    rec = [run(t, complete=not (t == "P2" and i < 21)) for t in PAPER_TARGETS for i in range(100)]
    assert verdicts(studies(recommended=rec))["training complete within two laps, of all those runs"] == \
        ("179 of 200 (89.5%)", False)
    # One cell under the bound while all the runs together are over it: the cell says no.
    rec = [run(t, complete=not (t == "P2" and i < 18)) for t in PAPER_TARGETS for i in range(100)]
    got = verdicts(studies(recommended=rec))
    assert got["training complete within two laps, of all those runs"] == ("182 of 200 (91.0%)", True)
    assert got["training complete within two laps, each of them"] == ("82.0% (P2, ring)", False)
    new = [run("P3", track="hairpin", good=i >= 3) for i in range(20)]
    measured, met = verdicts(studies(generalisation=new))["good, each track and target never tuned on"]
    assert measured.startswith("85% (P3, hairpin)") and not met
    # A pair of the main table inside the generalisation study is not a new pair.
    both = [run("P3", track="hairpin") for _ in range(20)] + [run("P2", good=False) for _ in range(20)]
    assert verdicts(studies(generalisation=both))["good, each track and target never tuned on"][1]
    teacher = [run("P2", teacher_match={"met": 3, "same_met": 3 if i else 2}) for i in range(20)]
    assert verdicts(studies(teacher=teacher))["teacher mode: moves as the teacher in every state it met"] == \
        ("19 of 20 runs", False)
    # Runs of other variants in a study are not the default's.
    other = studies()["recommended control"] + [run("P2", variant="paper")]
    assert verdicts(studies(**{"recommended control": other}))[
        "untrained control (training cut to 0.01 s) good"] == ("0 of 40", True)
