"""DESIGN section 5: an empty knowledge base is bad for every preset on every track.

The measure must be able to say no: a robot trained for 0.01 s has learned nothing,
and whatever drives it (random draws, a reflex, a scripted approach) is not knowledge.
Under the earlier definition (``result_v1``) the reflexes alone were judged good; the
test keeps that finding in view, since it is why the definition changed.
"""

from __future__ import annotations

import functools
from typing import Any

import pytest

from host.lab.experiment import RunSpec, run_experiment
from host.lab.presets import presets
from host.runtime.firmware_process import in_process_where
from sim import BUILTIN_TRACKS

pytestmark = pytest.mark.slow  # many full runs: left out of the fast inner loop


@functools.cache
def untrained(preset: str, track: str) -> dict[str, Any]:
    """The run of ``preset`` on ``track`` trained for 0.01 s, made once: a run is a pure
    function of its spec, and the earlier verdict is read from a run the first test made.
    On the C firmware where it builds here, as a sweep runs it (the same frames as the
    model's, tests/firmware/test_c_differential.py), else on the model."""
    return run_experiment(RunSpec(variant=preset, track=track, seed=1, max_train_s=0.01), where=in_process_where())


@pytest.mark.parametrize("track", BUILTIN_TRACKS)
@pytest.mark.parametrize("preset", [p.name for p in presets()])
def test_an_empty_knowledge_base_is_bad(preset: str, track: str) -> None:
    run = untrained(preset, track)
    assert run["positive"] == [] and run["training"]["examples_pos"] == 0
    assert run["result"] == "bad"
    assert run["evaluation"]["starts_passed"] == 0 and run["evaluation"]["rule_share"] == 0.0


def test_the_earlier_verdict_called_the_untrained_reflexes_good() -> None:
    run = untrained("reflex_v2", "oval")
    assert run["result_v1"] == "good" and run["result"] == "bad"
    assert {s["reason"] for s in run["evaluation"]["starts"]} == {"rule_share"}
