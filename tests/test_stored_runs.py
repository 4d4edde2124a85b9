"""A run is a pure function of its spec: stored runs made again give the same knowledge
base, training figures and verdict, whatever the variant's spelling when it was stored.

This holds the restructurings of the code to "no change of behaviour": the rows below
were stored under the old long variant names and are run again under today's presets.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host.experiment import RunSpec, run_experiment
from host.presets import canonical
from host.results import RunStore, spec_key

STORE = Path(__file__).resolve().parent.parent / "docs" / "results" / "runs.jsonl"
#: (variant as stored, seed): paper good and bad, and the recommended preset.
SAMPLE = (("paper", 4), ("paper", 3), ("forward_closed_strict_ban_goal_approach_analogy_recover_cases_untried_wide_"
                                       "crossing_hold", 3))
TRAINING_KEYS = ("sim_seconds", "laps", "complete", "examples_pos", "examples_neg", "homes", "unknown_states",
                 "classified")


def _stored(variant: str, seed: int) -> tuple[dict, dict]:
    for line in STORE.read_text().splitlines():
        row = json.loads(line)
        spec = row["spec"]
        if (spec["variant"], spec["seed"], spec["target"], spec["track"], spec["mode"]) == (variant, seed, "P2",
                                                                                             "oval", "rl"):
            return spec, row["result"]
    raise AssertionError(f"no stored run of {variant} seed {seed}")


@pytest.mark.parametrize(("variant", "seed"), SAMPLE, ids=[f"{canonical(v)}-{s}" for v, s in SAMPLE])
def test_a_stored_run_made_again_is_the_same(variant: str, seed: int) -> None:
    spec_row, stored = _stored(variant, seed)
    spec = RunSpec(**{**spec_row, "variant": canonical(variant)})
    fresh = run_experiment(spec, where="inprocess")
    for key in ("positive", "negative", "examples"):
        assert fresh[key] == stored[key], key
    for key in TRAINING_KEYS:
        assert fresh["training"][key] == stored["training"][key], key
    if "result_v1" in stored:
        assert (fresh["result"], fresh["result_v1"]) == (stored["result"], stored["result_v1"])
        assert fresh["evaluation"]["starts"] == stored["evaluation"]["starts"]
    else:  # stored before DESIGN section 5 changed: its verdict is today's result_v1
        assert fresh["result_v1"] == stored["result"]
        assert [s["v1"] for s in fresh["evaluation"]["starts"]] == stored["evaluation"]["starts"]
    assert fresh["variant"] == canonical(variant) and fresh["features"] == RunStore(STORE).get([spec])[0]["features"]


def test_the_store_finds_a_run_by_its_features_whatever_the_spelling() -> None:
    store = RunStore(STORE)
    long = RunSpec(variant="forward_closed_ban_goal", seed=1, track="oval")
    for spelling in ("jsm_v1", "paper+forward+closed+ban+goal", "analogy_v1-analogy-approach-strict"):
        assert spec_key(RunSpec(variant=spelling, seed=1, track="oval")) == spec_key(long)
    assert spec_key(RunSpec(variant="jsm_v1+strict", seed=1, track="oval")) != spec_key(long)
    assert store.get([long]) and store.get([long])[0]["variant"] == "jsm_v1"
