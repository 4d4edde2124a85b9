"""djsm results: every table comes from stored runs; a second call resumes and redoes nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host.doc_blocks import read_block
from host.lab.pages import cost_line, regenerate
from host.lab.experiment import RunSpec
from host.lab.presets import canonical, parse_variant
from host.lab.store import RunStore, spec_key
from host.lab.studies import Plan
from paths import RING


@pytest.mark.slow
def test_regenerate_writes_the_page_from_runs_and_resumes(tmp_path: Path) -> None:
    # The ablation names variants other studies run too: the store makes each spec once,
    # so the page's every section is there for the price of the runs behind sections 1-2.
    # A quick page: training capped at 10 s, where `paper` would sit on the ring for 300.
    # The default still learns a good robot in it on every target, the teacher completes
    # its lessons, and at the baseline's 5 s one of the two DJSM runs is good: the page
    # has good and bad runs to show.
    plan = Plan(seeds=1, ablation_seeds=1, baseline_seeds=1, teacher_seeds=1, tracks=(RING,),
                new_tracks=(), new_targets=("P3",), ablation=("paper", "default"), budgets=(5.0,),
                reflexes=("reflex_v2",), teacher_variants=("paper+exact",), max_train_s=10.0)
    logged: list[str] = []
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- djsm:learning -->\n<!-- /djsm:learning -->\nrest\n")
    page = regenerate(tmp_path, plan, 2, logged.append, {"cores": 2, "cpu": "test", "python": "3"}, readme=readme)
    text = page.read_text()
    store = RunStore(tmp_path / "results" / "runs.jsonl")
    runs = list(store.runs.values())
    planned = {spec_key(s) for study in plan.studies().values() for s in study.specs()}
    assert set(store.runs) == planned
    for r in runs:
        assert f"{r['result']}" in text
    assert "## 1. The paper's method" in text and "11223344 FBLR" in text
    assert "| reflex_v2 | P2 | ring |" in text, "the reflex presets have their table"
    controls = [r for r in runs if r["training"]["max_train_s"] == 0.01]
    assert controls and all(r["result"] == "bad" for r in controls), "every untrained control is bad"
    assert "untrained control" in text and "paper+exact" in text
    assert {r["training"]["max_train_s"] for r in runs} == {10.0, 0.01}
    assert "or 10 s of simulated time" in text and "--teacher-seeds 1 --max-train-s 10`" in text
    block = read_block(readme.read_text(), "learning")
    paper_good = sum(r["result"] == "good" for r in runs if r["variant"] == "paper" and r["target"] == "P2"
                     and r["mode"] == "rl" and r["training"]["max_train_s"] != 0.01)
    assert f"| P2 | ring | {paper_good}/1 (control 0/1" in block and readme.read_text().endswith("rest\n")
    for png in ("good_rate.png", "training.png", "ablation.png"):
        data = (tmp_path / "results" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    baseline_rows = [json.loads(l) for l in (tmp_path / "results" / "baseline.jsonl").read_text().splitlines()]
    assert {r["method"] for r in baseline_rows} == {"djsm", "qlearning"}
    before = (tmp_path / "results" / "runs.jsonl").read_text()
    logged.clear()
    regenerate(tmp_path, plan, 2, logged.append, {"cores": 2})
    assert (tmp_path / "results" / "runs.jsonl").read_text() == before, "a second call redoes nothing"
    assert not any("to do" in line for line in logged)


def test_the_baseline_cache_tells_djsm_variants_apart(tmp_path: Path) -> None:
    from host.lab.pages import _baseline_section

    logged: list[str] = []
    for variant in ("paper", "forward", "paper"):
        # The shortest budget: the cache's keys, not what the runs learn, are under test.
        plan = Plan(baseline_seeds=1, tracks=(RING,), budgets=(1.0,), recommended=variant)
        logged.clear()
        text = _baseline_section(plan, 1, logged.append, tmp_path)
        assert f"DJSM variant {canonical(variant)}" in text
    assert not logged, "a variant measured before is not run again"
    rows = [json.loads(line) for line in (tmp_path / "baseline.jsonl").read_text().splitlines()]
    # Stored by what ran (the canonical spelling), so a row outlives a move of `default`.
    assert sorted(r["variant"] for r in rows if r["method"] == "djsm") == ["paper"] * 2 + ["paper+forward"] * 2


def test_the_store_drops_runs_judged_otherwise_and_keeps_the_rest_as_stored(tmp_path: Path) -> None:
    path = tmp_path / "runs.jsonl"
    current = {"spec": {"seed": 1}, "result": {"variant": "paper", "result_v1": "bad",
                                               "evaluation": {"start_seeds": [1001, 1002, 1003, 1004]}}}
    old = {"spec": {"seed": 2}, "result": {"variant": "paper", "result_v1": "bad", "evaluation": {}}}
    again = {"spec": {"seed": 1}, "result": {**current["result"], "result": "good"}}
    lines = [json.dumps(current), json.dumps(old), json.dumps(again)]
    path.write_text("".join(line + "\n" for line in lines))
    store = RunStore(path)
    assert store.stale == 2 and len(store.runs) == 1 and store.runs[next(iter(store.runs))]["result"] == "good"
    store.compact()
    assert path.read_text() == lines[2] + "\n"  # the later line of seed 1, byte for byte
    assert RunStore(path).stale == 0


def test_a_stored_run_is_found_by_what_it_ran_not_by_what_its_spelling_means_now(tmp_path: Path) -> None:
    # A run stored as `default` when default was another preset is that preset's run.
    path = tmp_path / "runs.jsonl"
    result = {"variant": "memory_v1", "features": parse_variant("memory_v1").names, "result_v1": "bad",
              "evaluation": {"start_seeds": [1001, 1002, 1003, 1004]}}
    spec = {"variant": "default", "seed": 1}
    path.write_text(json.dumps({"spec": spec, "result": result}) + "\n")
    store = RunStore(path)
    assert store.get([RunSpec(variant="memory_v1", seed=1)]) == [result]
    assert store.missing([RunSpec(variant="default", seed=1)]) == ([RunSpec(variant="default", seed=1)]
                                                                   if canonical("default") != "memory_v1" else [])


def test_the_generalisation_check_has_its_own_seed_count() -> None:
    studies = Plan(seeds=4, ablation_seeds=3, generalisation_seeds=7).studies()
    assert studies["generalisation"].seeds == studies["generalisation control"].seeds == 7
    assert studies["ablation"].seeds == studies["reflex"].seeds == 3
    plan = Plan(seeds=5, ablation_seeds=3, generalisation_seeds=7, baseline_seeds=2, teacher_seeds=4)
    assert plan.options() == ("--seeds 5 --ablation-seeds 3 --generalisation-seeds 7 --baseline-seeds 2 "
                              "--teacher-seeds 4")
    assert Plan.from_options(f"From `djsm results {plan.options()} --readme README.md`") == plan
    quick = Plan(seeds=2, max_train_s=12.5)
    again = Plan.from_options(quick.options())
    assert quick.options().endswith(" --max-train-s 12.5") and again.options() == quick.options()
    assert again.max_train_s == 12.5
    assert {s.max_train_s for s in quick.studies()["recommended"].specs()} == {12.5}
    assert {s.max_train_s for s in plan.studies()["recommended"].specs()} == {300.0}
    assert Plan(ablation_seeds=3).studies()["generalisation"].seeds == 3, "by default the ablation's count"


def test_djsm_results_refuses_a_training_cap_not_above_zero_before_anything_is_written(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    assert cli.main(["results", "--out", str(tmp_path), "--max-train-s", "-5"]) == 2
    assert "--max-train-s -5: give the seconds of simulated training, above 0" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [], "nothing is written"


@pytest.mark.parametrize("option", ["--seeds", "--ablation-seeds", "--generalisation-seeds", "--baseline-seeds",
                                    "--teacher-seeds"])
def test_djsm_results_refuses_a_seed_count_below_one_before_anything_is_written(
        tmp_path: Path, option: str, capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    assert cli.main(["results", "--out", str(tmp_path), option, "0"]) == 2
    assert f"{option} 0: give at least 1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [], "nothing is written"


def test_djsm_results_takes_the_ablation_seeds_for_the_generalisation_check_unless_told(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from host import cli
    from host.commands import results

    seen: list[Plan] = []

    def regenerate_nothing(out: Path, plan: Plan, *args: object, **kwargs: object) -> Path:
        seen.append(plan)
        return out / "results.md"

    monkeypatch.setattr(results, "regenerate", regenerate_nothing)
    base = ["results", "--out", str(tmp_path), "--no-run", "--jobs", "1", "--ablation-seeds", "4"]
    assert cli.main(base) == 0 and cli.main([*base, "--generalisation-seeds", "9"]) == 0
    assert [(p.ablation_seeds, p.generalisation_seed_count()) for p in seen] == [(4, 4), (4, 9)]


def test_djsm_results_no_run_without_stored_runs_is_one_error_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from host import cli

    assert cli.main(["results", "--no-run", "--out", str(tmp_path), "--seeds", "1", "--ablation-seeds", "1",
                     "--baseline-seeds", "1", "--teacher-seeds", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("djsm results: error: --no-run: ") and "holds no run of reproduction" in err
    assert err.count("\n") == 1 and list(tmp_path.iterdir()) == [], "nothing is written"


def test_the_cost_line_says_which_firmware_ran_the_runs() -> None:
    native = {"timing": {"wall_s": 90.0, "where": "native"}}
    model = {"timing": {"wall_s": 30.0, "where": "inprocess"}}
    line = cost_line({"a": [native, model], "b": [native]}, {"cores": 2})
    # A run shared by two studies counts once.
    assert line.startswith("Its 2 DJSM runs (1 on the C firmware compiled for this machine, 1 on the firmware "
                           "model) took 2 min of one core in all")
    assert "about 1 min of wall time with `--jobs 2`" in line
