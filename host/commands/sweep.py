"""``djsm sweep``: N independent runs with seeds 1..N over worker processes or a Dask cluster."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from host.commands.common import (
    add_engine_options,
    add_run_options,
    engine_from,
    require_at_least_one,
    spec_from,
    write_json,
)
from host.lab.sweep import firmware_used, map_runs, seed_specs, summary_figure, sweep_summary
from host.runtime.firmware_process import FIRMWARE_CHOICES, in_process_where
from host.outputs import Out, OutputPath

NAME = "sweep"
HELP = "N independent runs with seeds 1..N"


def register(p: argparse.ArgumentParser) -> None:
    add_run_options(p, target_required=True)
    p.add_argument("--seeds", type=int, required=True, help="number of runs (seeds 1..N)")
    add_engine_options(p, default_jobs=1)
    p.add_argument("--firmware", choices=FIRMWARE_CHOICES, default="auto",
                   help="the firmware each run puts in its worker's process: native (the C firmware "
                        "compiled for this machine, built on first use), model (the Python model), or "
                        "auto (native where a C compiler builds it; default). The runs are the same")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--figure", metavar="PNG", action=OutputPath, help="draw a summary figure of the runs into PNG")
    p.add_argument("--log-dir", metavar="DIR", action=OutputPath, kind=Out.DIR,
                   help="write a session log of each run into DIR (djsm-sweep-seed-N.jsonl.gz); "
                        "without it a sweep writes no logs")


def main(args: argparse.Namespace) -> int:
    require_at_least_one(seeds=args.seeds)
    base = spec_from(args, 1)
    base.check()
    specs = seed_specs(base, range(1, args.seeds + 1))
    in_process_where(args.firmware)  # --firmware native where it cannot build: said before any run
    with engine_from(args) as engine:  # a bad address ends the command here, before any run
        if args.log_dir:
            Path(args.log_dir).mkdir(exist_ok=True)
        t0 = time.perf_counter()
        if args.quiet:
            runs = map_runs(specs, engine, log_dir=args.log_dir, firmware=args.firmware)
        else:
            columns = (TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                       TextColumn("good {task.fields[good]}"), TimeElapsedColumn())
            with Progress(*columns, console=Console(stderr=True)) as bar:
                task = bar.add_task("runs", total=len(specs), good=0)
                good = [0]

                def done(run: dict[str, Any]) -> None:
                    good[0] += run["result"] == "good"
                    bar.update(task, advance=1, good=good[0])

                runs = map_runs(specs, engine, done, args.log_dir, args.firmware)
        wall = time.perf_counter() - t0
    summary = sweep_summary(runs)
    out = {
        "good_rate": summary["good_rate"],
        "target": args.target,
        "variant": args.variant,
        "track": runs[0]["track"] if runs else args.track,
        "seeds": args.seeds,
        # The only part that depends on what ran the runs: the runs are the same on every engine.
        "timing": {"wall_s": round(wall, 3), "jobs": engine.width, "engine": engine.name,
                   "firmware": firmware_used(runs),
                   "runs_per_min": round(len(runs) / wall * 60, 2) if wall > 0 else None},
        "runs": runs,
    }
    print(f"{summary['good']}/{summary['count']} good (good_rate {summary['good_rate']:.2f}), "
          f"{out['timing']['runs_per_min']} runs/min on {engine.name}, firmware {out['timing']['firmware']}")
    write_json(args.json, out)
    if args.figure:
        summary_figure(runs, args.figure, f"target {args.target}, variant {args.variant}, track {out['track']}")
        print(f"figure: {args.figure}")
    return 0
