"""DJSM against tabular Q-learning at equal budgets of simulated training time.

Every run is a pure function of its :class:`BaselineTask` (method, target, track, seed,
budget and the method's settings), so the runs can be mapped over worker processes in
any order.  The summary answers two questions side by side: the good rate of each
method at each budget, and how much simulated time each needs to become good.
"""

from __future__ import annotations

import dataclasses
import itertools
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from host.errors import UsageError
from host.lab.experiment import DEFAULT_VARIANT, RunSpec, run_experiment
from host.lab.gym_env import LineFollowEnv
from host.lab.pool import Jobs, map_ordered
from host.lab.qlearning import QParams, evaluate, train

DJSM = "djsm"
QLEARNING = "qlearning"
METHODS = (DJSM, QLEARNING)
DEFAULT_BUDGETS = (15.0, 30.0, 60.0, 120.0, 300.0)


@dataclasses.dataclass(frozen=True)
class BaselineTask:
    """One training run and its evaluation; everything that decides its result."""

    method: str
    target: str
    track: str
    seed: int
    budget_s: float
    variant: str = DEFAULT_VARIANT
    params: QParams = QParams()


def run_task(task: BaselineTask) -> dict[str, Any]:
    """Train by the task's method for at most its budget, evaluate (DESIGN section 5)."""
    wall0 = time.perf_counter()
    if task.method == DJSM:
        row = _run_djsm(task)
    elif task.method == QLEARNING:
        row = _run_qlearning(task)
    else:
        raise UsageError(f"method {task.method!r} is not one of {', '.join(METHODS)}")
    row["wall_s"] = round(time.perf_counter() - wall0, 3)
    return row


def _common(task: BaselineTask, result: str, train_s: float, evaluation: dict[str, Any]) -> dict[str, Any]:
    return {
        "method": task.method,
        "target": task.target,
        "track": task.track,
        "seed": task.seed,
        "budget_s": task.budget_s,
        "result": result,
        "train_sim_s": round(train_s, 3),
        "starts_passed": evaluation["starts_passed"],
        "evaluation": evaluation,
    }


def _run_djsm(task: BaselineTask) -> dict[str, Any]:
    spec = RunSpec(target=task.target, seed=task.seed, track=task.track, variant=task.variant,
                   max_train_s=task.budget_s)
    run = run_experiment(spec, where="inprocess")
    training = run["training"]
    row = _common(task, run["result"], training["sim_seconds"], run["evaluation"])
    row.update({
        "variant": run["variant"],  # canonical: what ran, whatever `default` means later
        # DJSM stops by itself once a whole lap passes without an unknown state.
        "complete": training["complete"],
        "homes": training["homes"],
        "positive": run["positive"],
        "negative": run["negative"],
    })
    return row


def _run_qlearning(task: BaselineTask) -> dict[str, Any]:
    env = LineFollowEnv(task.track, task.target)
    policy = train(env, task.budget_s, task.seed, task.params)
    evaluation = evaluate(policy, env.track)
    row = _common(task, evaluation.pop("result"), policy.train_sim_s, evaluation)
    row.update({
        "params": dataclasses.asdict(task.params),
        "complete": False,
        "episodes": policy.episodes,
        "steps": policy.steps,
        "greedy": policy.greedy_moves(),
        "q": [[round(float(v), 4) for v in row_] for row_ in policy.q],
    })
    return row


def map_tasks(tasks: Sequence[BaselineTask], jobs: Jobs,
              on_done: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run every task; results in the order of ``tasks``."""
    return map_ordered(run_task, tasks, jobs, on_done, cost=_cost)


def _cost(task: BaselineTask) -> float:
    # Rough wall seconds: a DJSM run is dominated by its lockstep evaluation.
    return (5.0 + task.budget_s / 60.0) if task.method == DJSM else (1.0 + task.budget_s / 150.0)


def make_tasks(target: str, track: str, seeds: Iterable[int], budgets: Iterable[float],
               variant: str = DEFAULT_VARIANT, params: QParams = QParams(),
               methods: Sequence[str] = METHODS) -> list[BaselineTask]:
    return [
        BaselineTask(method, target, track, seed, float(budget), variant, params)
        for method, seed, budget in itertools.product(methods, seeds, budgets)
    ]


def _median(values: Sequence[float]) -> float | None:
    return round(float(statistics.median(values)), 3) if values else None


def budget_summary(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per method: good rate and median training time per budget; time to become good.

    A seed's time to become good is the smallest budget at which its run was good,
    together with the simulated seconds that run actually trained (DJSM may stop
    before its budget).  Medians are over the seeds that became good at some budget;
    ``never`` counts the others.
    """
    out: dict[str, Any] = {}
    for method in sorted({r["method"] for r in runs}, key=lambda m: (m not in METHODS, m)):
        mine = [r for r in runs if r["method"] == method]
        budgets = sorted({r["budget_s"] for r in mine})
        per_budget = {}
        for budget in budgets:
            at = [r for r in mine if r["budget_s"] == budget]
            good = sum(r["result"] == "good" for r in at)
            per_budget[_key(budget)] = {
                "good": good,
                "count": len(at),
                "good_rate": round(good / len(at), 4),
                "median_train_s": _median([r["train_sim_s"] for r in at]),
                "complete": sum(bool(r.get("complete")) for r in at),
            }
        first_good: dict[str, Any] = {}
        for seed in sorted({r["seed"] for r in mine}):
            good_runs = sorted((r for r in mine if r["seed"] == seed and r["result"] == "good"),
                               key=lambda r: r["budget_s"])
            first_good[str(seed)] = (
                {"budget_s": good_runs[0]["budget_s"], "train_sim_s": good_runs[0]["train_sim_s"]}
                if good_runs else None
            )
        reached = [v for v in first_good.values() if v is not None]
        out[method] = {
            "budgets": per_budget,
            "time_to_good": {
                "median_budget_s": _median([v["budget_s"] for v in reached]),
                "median_train_s": _median([v["train_sim_s"] for v in reached]),
                "reached": len(reached),
                "never": len(first_good) - len(reached),
                "per_seed": first_good,
            },
        }
    return out


def _key(budget: float) -> str:
    return f"{budget:g}"


def format_table(summary: dict[str, Any], title: str = "") -> str:
    """The side-by-side table: one row per budget, one column group per method."""
    methods = list(summary)
    budgets = sorted({float(b) for m in methods for b in summary[m]["budgets"]})
    head = f"{'budget s':>9}"
    for m in methods:
        head += f" | {m + ' good':>16} {'median train s':>14}"
    lines = [title] if title else []
    lines += [head, "-" * len(head)]
    for b in budgets:
        line = f"{b:>9g}"
        for m in methods:
            cell = summary[m]["budgets"].get(_key(b))
            if cell is None:
                line += f" | {'':>16} {'':>14}"
                continue
            rate = f"{cell['good']}/{cell['count']} ({cell['good_rate']:.2f})"
            line += f" | {rate:>16} {_fmt(cell['median_train_s']):>14}"
        lines.append(line)
    lines.append("")
    lines.append("simulated time to become good (smallest good budget, and the seconds that run "
                 "trained; medians over the seeds that became good):")
    width = max(len(m) for m in methods)
    for m in methods:
        ttg = summary[m]["time_to_good"]
        total = ttg["reached"] + ttg["never"]
        if ttg["reached"]:
            text = f"budget {_fmt(ttg['median_budget_s'])} s, trained {_fmt(ttg['median_train_s'])} s"
        else:
            text = "never good"
        lines.append(f"  {m:<{width}}  {text}; {ttg['never']}/{total} seeds never good")
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:g}"


def parse_budgets(text: str) -> tuple[float, ...]:
    """``"15,30,60"`` -> (15.0, 30.0, 60.0); positive, distinct."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError as exc:
        raise UsageError(f"budgets {text!r}: give comma-separated seconds, e.g. 15,30,60") from exc
    if not values or any(not v > 0 for v in values) or len(set(values)) != len(values):
        raise UsageError(f"budgets {text!r}: give distinct positive seconds, e.g. 15,30,60")
    return tuple(sorted(values))


def tuning_grid(target: str, track: str, seeds: Iterable[int], budgets: Iterable[float],
                grid: dict[str, Sequence[float]], jobs: Jobs) -> list[dict[str, Any]]:
    """Q-learning's good count for every combination of the grid's hyperparameters.

    How the defaults of :class:`QParams` were chosen (docs/baseline.md); run it on a
    tuning track and tuning seeds only, never on the tracks results are reported for.
    """
    names = sorted(grid)
    combos = [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))]
    seeds, budgets = list(seeds), list(budgets)
    tasks = [
        BaselineTask(QLEARNING, target, track, seed, float(budget), params=QParams(**combo))
        for combo in combos for seed in seeds for budget in budgets
    ]
    runs = map_tasks(tasks, jobs)
    per = len(seeds) * len(budgets)
    out = []
    for i, combo in enumerate(combos):
        mine = runs[i * per:(i + 1) * per]
        out.append({
            **combo,
            "good": sum(r["result"] == "good" for r in mine),
            "starts_passed": sum(r["starts_passed"] for r in mine),
            "count": len(mine),
        })
    return sorted(out, key=lambda r: (-r["good"], -r["starts_passed"]))
