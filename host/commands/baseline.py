"""``djsm baseline``: DJSM and tabular Q-learning side by side at equal simulated budgets."""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from host.commands.common import add_engine_options, add_variant_option, engine_from, require_at_least_one, write_json
from host.lab.baseline import DEFAULT_BUDGETS, budget_summary, format_table, make_tasks, map_tasks, parse_budgets
from host.lab.experiment import DEFAULT_TRACK, RunSpec
from host.lab.qlearning import QParams
from host.outputs import OutputPath

NAME = "baseline"
HELP = "DJSM against tabular Q-learning (Gymnasium env) at equal budgets of simulated training time"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", required=True, help="target expression T over P1..P4 with NOT/AND/OR")
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track or a track JSON file (default {DEFAULT_TRACK})")
    p.add_argument("--seeds", type=int, required=True, help="number of seeds per method and budget (seeds 1..N)")
    p.add_argument("--budgets", default=",".join(f"{b:g}" for b in DEFAULT_BUDGETS),
                   help="training budgets, simulated seconds, comma-separated (default %(default)s)")
    add_variant_option(p)
    add_engine_options(p, default_jobs=1)
    p.add_argument("--json", metavar="FILE", action=OutputPath, help="write the summary and every run as JSON to FILE")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    require_at_least_one(seeds=args.seeds)
    budgets = parse_budgets(args.budgets)
    # Checks the target, track and variant once, before any worker starts.
    RunSpec(target=args.target, track=args.track, variant=args.variant, max_train_s=max(budgets)).check()
    tasks = make_tasks(args.target, args.track, range(1, args.seeds + 1), budgets, args.variant)
    with engine_from(args) as engine:  # a bad address ends the command here, before any run
        t0 = time.perf_counter()
        if args.quiet:
            runs = map_tasks(tasks, engine)
        else:
            columns = (TextColumn("baseline"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
            with Progress(*columns, console=Console(stderr=True)) as bar:
                task = bar.add_task("runs", total=len(tasks))

                def done(_run: dict[str, Any]) -> None:
                    bar.update(task, advance=1)

                runs = map_tasks(tasks, engine, done)
        wall = time.perf_counter() - t0
    summary = budget_summary(runs)
    title = (f"target {args.target}, track {args.track}, seeds 1..{args.seeds}, "
             f"DJSM variant {args.variant}, Q-learning {_params_text(QParams())}")
    print(format_table(summary, title))
    write_json(args.json, {
        "target": args.target,
        "track": args.track,
        "variant": args.variant,
        "seeds": args.seeds,
        "budgets_s": list(budgets),
        "qlearning_params": dataclasses.asdict(QParams()),
        "summary": summary,
        "timing": {"wall_s": round(wall, 3), "jobs": engine.width, "engine": engine.name},
        "runs": runs,
    })
    return 0


def _params_text(params: QParams) -> str:
    return ", ".join(f"{k} {v:g}" for k, v in dataclasses.asdict(params).items())
