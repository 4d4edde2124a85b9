"""A run is a pure function of its spec: stored runs made again give the same knowledge
base, training figures and verdicts, whatever the variant's spelling when it was stored.

This holds the restructurings of the code to "no change of behaviour": a change that
alters a stored run must regenerate the store (``djsm results``) in the same change.
"""

from __future__ import annotations

import pytest

from host.lab.experiment import RunSpec, run_experiment
from host.lab.presets import canonical, parse_variant
from host.lab.store import RunStore, spec_key

pytestmark = pytest.mark.slow  # many full runs: left out of the fast inner loop

#: (variant, seed): paper twice (a good run and a bad one, both short: the long ones
#: are the failure modes of tests/lab/test_failure_modes.py), the recommended preset,
#: an earlier one, and a reflex preset.
SAMPLE = (("paper", 59), ("paper", 32), ("default", 3), ("memory_v1", 3), ("reflex_v2", 2))
TRAINING_KEYS = ("sim_seconds", "laps", "complete", "examples_pos", "examples_neg", "homes", "unknown_states",
                 "classified")


def _stored(store: RunStore, variant: str, seed: int) -> tuple[RunSpec, dict]:
    """The stored run of ``variant`` (P2 on oval, reinforcement, the default caps):
    found by the features that ran, not by the spelling (``default`` moves)."""
    spec = RunSpec(variant=canonical(variant), seed=seed)
    found = store.get([spec])
    assert found and "result_v1" in found[0], f"no stored run of {variant} seed {seed}"
    return spec, found[0]


@pytest.mark.parametrize(("variant", "seed"), SAMPLE, ids=[f"{canonical(v)}-{s}" for v, s in SAMPLE])
def test_a_stored_run_made_again_is_the_same(page_store: RunStore, variant: str, seed: int) -> None:
    spec, stored = _stored(page_store, variant, seed)
    fresh = run_experiment(spec, where="inprocess")
    for key in ("positive", "negative", "examples"):
        assert fresh[key] == stored[key], key
    for key in TRAINING_KEYS:
        assert fresh["training"][key] == stored["training"][key], key
    assert (fresh["result"], fresh["result_v1"]) == (stored["result"], stored["result_v1"])
    assert fresh["evaluation"]["starts"] == stored["evaluation"]["starts"]
    assert fresh["variant"] == canonical(variant) and fresh["features"] == stored["features"]


def test_the_store_finds_a_run_by_its_features_whatever_the_spelling(page_store: RunStore) -> None:
    store = page_store
    long = RunSpec(variant="forward_closed_ban_goal", seed=1, track="oval")
    for spelling in ("jsm_v1", "paper+forward+closed+ban+goal", "analogy_v1-analogy-approach-strict"):
        assert spec_key(RunSpec(variant=spelling, seed=1, track="oval")) == spec_key(long)
    assert spec_key(RunSpec(variant="jsm_v1+strict", seed=1, track="oval")) != spec_key(long)
    default = RunSpec(variant="default", seed=1, track="oval")
    spelled = RunSpec(variant="paper+" + "+".join(parse_variant("default").names), seed=1, track="oval")
    assert store.get([default]) and store.get([spelled]) == store.get([default])
    assert store.get([default])[0]["variant"] == canonical("default")
