"""The paper's two failure modes, each shown by a run that has it (docs/results.md).

1. Stuck under a rule: a (+)hypothesis's action is never judged (no timeout applies to
   it), so a robot that drives against the field's wall under a rule sits there for
   minutes.
2. The home trap: rule 5 sends the robot home when an action leaves S unchanged for the
   timeout, and rule 1 calls every move bad that leaves one off-target state for another;
   a robot whose every way from home is judged bad is sent home again and again and ends
   with no (+)hypothesis at all.
"""

from __future__ import annotations

import pytest

from host.lab.experiment import RunSpec, run_experiment
from host.lab.pages import HOME_TRAP_HOMES, STUCK_S, is_home_trap

pytestmark = pytest.mark.slow  # many full runs: left out of the fast inner loop


def test_paper_can_sit_for_minutes_under_a_rule() -> None:
    run = run_experiment(RunSpec(variant="paper", target="P2", track="oval", seed=2), where="inprocess")
    training = run["training"]
    assert training["stuck_under_rule_s"] >= 4 * STUCK_S, training
    assert run["positive"] and run["result"] == "bad"


def test_paper_can_be_caught_in_the_home_trap() -> None:
    run = run_experiment(RunSpec(variant="paper", target="P2", track="oval", seed=6), where="inprocess")
    assert is_home_trap(run) and run["training"]["homes"] >= HOME_TRAP_HOMES
    assert run["positive"] == [] and run["training"]["classified"].get("5", 0) >= HOME_TRAP_HOMES
    assert run["result"] == "bad"
