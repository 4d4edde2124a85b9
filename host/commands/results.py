"""``djsm results``: regenerate docs/results.md and its figures (resumable)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from host.commands.bench import machine
from host.commands.common import add_engine_options, engine_from, require_at_least_one
from host.doc_blocks import read_block, read_text
from host.errors import UsageError
from host.lab.experiment import DEFAULT_MAX_TRAIN_S
from host.lab.pages import regenerate
from host.lab.studies import Plan, ablation_variants
from host.outputs import Out, OutputPath

NAME = "results"
HELP = "run the result sweeps (resuming) and write docs/results.md with its figures"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="docs", action=OutputPath, kind=Out.DIR,
                   help="folder of results.md; runs and figures go to OUT/results/")
    p.add_argument("--seeds", type=int, default=100, help="seeds per target and track for sections 1 and 2")
    p.add_argument("--ablation-seeds", type=int, default=30, help="seeds per variant and target of the ablation")
    p.add_argument("--generalisation-seeds", type=int, default=None,
                   help="seeds per target and track of the check on tracks and targets never tuned on "
                        "(default: as --ablation-seeds)")
    p.add_argument("--baseline-seeds", type=int, default=10, help="seeds per budget of the Q-learning comparison")
    p.add_argument("--ablation", default="",
                   help="comma-separated variants for the ablation table (default: each feature of the default "
                        f"preset alone from paper and dropped from it, {len(ablation_variants())} variants)")
    p.add_argument("--teacher-seeds", type=int, default=10, help="seeds per variant and track in teacher mode")
    p.add_argument("--max-train-s", type=float, default=DEFAULT_MAX_TRAIN_S,
                   help="cap on every trained run's simulated training time, s (default %(default)s; "
                        "a smaller one makes a quick page, and the page says so)")
    add_engine_options(p, default_jobs=2)
    p.add_argument("--no-run", action="store_true", help="write the page from the stored runs only")
    p.add_argument("--readme", metavar="FILE", action=OutputPath, kind=Out.EXISTING,
                   help="also rewrite the block '<!-- djsm:learning -->' of this Markdown file")


def main(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.max_train_s) and args.max_train_s > 0):
        raise UsageError(f"--max-train-s {args.max_train_s:g}: give the seconds of simulated training, above 0")
    plan = Plan(seeds=args.seeds, ablation_seeds=args.ablation_seeds, generalisation_seeds=args.generalisation_seeds,
                baseline_seeds=args.baseline_seeds, teacher_seeds=args.teacher_seeds,
                ablation=tuple(v for v in args.ablation.split(",") if v), max_train_s=args.max_train_s)
    require_at_least_one(**plan.seed_counts())
    if args.readme:
        # A README without the block fails now, not after the sweeps.
        read_block(read_text(args.readme), "learning", args.readme)
    with engine_from(args) as engine:  # a bad address ends the command here, before any run
        path = regenerate(Path(args.out), plan, engine, lambda t: print(t, file=sys.stderr, flush=True), machine(),
                          run=not args.no_run, readme=Path(args.readme) if args.readme else None)
    print(f"wrote {path}")
    return 0
