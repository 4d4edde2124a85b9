"""Options and output shared by several subcommands."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from protocol import ConflictPolicy
from sim import BUILTIN_TRACKS

from host.doc_blocks import read_text
from host.errors import FlashProblemError, UsageError
from host.lab.engines import open_engine
from host.lab.experiment import (
    DEFAULT_MAX_TRAIN_LAPS,
    DEFAULT_MAX_TRAIN_S,
    DEFAULT_TRACK,
    DEFAULT_VARIANT,
    RUN_MODES,
    RunSpec,
)
from host.lab.pool import Engine
from host.outputs import OutputPath, write_text_whole

CONFLICTS = [c.name.lower() for c in ConflictPolicy]


def add_run_options(p: argparse.ArgumentParser, target_required: bool = False) -> None:
    p.add_argument("--target", default=None if target_required else "P2", required=target_required,
                   help="target expression T over P1..P4 with NOT/AND/OR (default P2)")
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track ({', '.join(BUILTIN_TRACKS)}) or a track JSON file (default {DEFAULT_TRACK})")
    add_variant_option(p)
    p.add_argument("--mode", default="rl", choices=RUN_MODES, help="learn by reinforcement or from the teacher")
    p.add_argument("--conflict", default="specific", choices=CONFLICTS, help="conflict policy of work mode")
    p.add_argument("--max-train-s", type=float, default=DEFAULT_MAX_TRAIN_S,
                   help="cap on simulated training time, s (default %(default)s)")
    p.add_argument("--max-train-laps", type=float, default=DEFAULT_MAX_TRAIN_LAPS,
                   help="also stop training after this many laps of progress (default %(default)s; 0: no such cap)")
    p.add_argument("--json", metavar="FILE", action=OutputPath, help="write the result as JSON to FILE")


def add_variant_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variant", default=DEFAULT_VARIANT, metavar="PRESET[+F|-F...]",
                   help="DJSM variant: a preset (default, paper, ...) with optional +feature/-feature terms, "
                        "e.g. paper+ban+closed; 'djsm variants' lists them (default %(default)s)")


def spec_from(args: argparse.Namespace, seed: int) -> RunSpec:
    """The RunSpec of the run options (UsageError, naming the option, for a bad cap)."""
    if not (math.isfinite(args.max_train_s) and args.max_train_s > 0):
        raise UsageError(f"--max-train-s {args.max_train_s:g}: give the seconds of simulated training, above 0")
    # 0 keeps its documented meaning, no lap cap; a negative cap would end training at once.
    if not (math.isfinite(args.max_train_laps) and args.max_train_laps >= 0):
        raise UsageError(f"--max-train-laps {args.max_train_laps:g}: give the laps of training, above 0 "
                         "(or 0 for no lap cap)")
    return RunSpec(target=args.target, seed=seed, track=args.track, variant=args.variant, mode=args.mode,
                   conflict=args.conflict, max_train_s=args.max_train_s,
                   max_train_laps=args.max_train_laps or None)


def add_engine_options(p: argparse.ArgumentParser, default_jobs: int) -> None:
    """``--jobs J`` (worker processes here) or ``--dask ADDRESS`` (a Dask cluster), not both."""
    p.add_argument("--jobs", type=int, default=None,
                   help=f"worker processes on this machine (default {default_jobs}; not with --dask)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster instead: tcp://HOST:PORT of a running `dask scheduler`, or "
                        "local:N for N worker processes here (needs the cluster extra)")
    p.set_defaults(default_jobs=default_jobs)


def engine_from(args: argparse.Namespace) -> Engine:
    """The open engine of ``--jobs``/``--dask`` (UsageError for both, a bad count or address)."""
    if args.dask is not None and args.jobs is not None:
        raise UsageError(f"--jobs {args.jobs} and --dask {args.dask}: give one of them "
                         "(the cluster's workers run the runs; --dask local:N starts N here)")
    jobs = args.default_jobs if args.jobs is None else args.jobs
    require_at_least_one(jobs=jobs)
    return open_engine(args.dask, jobs)


def require_at_least_one(**counts: int) -> None:
    """UsageError for a count option below 1, named as on the command line."""
    for name, value in counts.items():
        if value < 1:
            raise UsageError(f"--{name} {value}: give at least 1")


def write_json(path: str | None, data: Any) -> None:
    """``data`` as JSON into ``path`` (nothing for None); an earlier file survives a failed write."""
    if path:
        write_text_whole(path, json.dumps(data, indent=2) + "\n")


def read_json(path: str) -> Any:
    """A JSON file written by an earlier command (UsageError naming what is wrong)."""
    text = read_text(path)
    try:
        return json.loads(text)
    except ValueError as exc:
        raise UsageError(f"{path} is not JSON: {exc}") from exc


def add_strict_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--strict", action="store_true",
                   help="exit with code 2 when boot found a damaged region in flash (a knowledge-base copy, "
                        "a config slot, a short file) or there is no knowledge base")


def warn_flash(command: str, where: str, problems: Sequence[str], strict: bool) -> None:
    """Each problem as a warning on stderr; with ``strict`` they end the command."""
    for problem in problems:
        print(f"djsm {command}: warning: {where}: {problem}", file=sys.stderr, flush=True)
    if strict and problems:
        raise FlashProblemError(f"--strict: {where}: {'; '.join(problems)}")
