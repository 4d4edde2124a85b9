"""The ``djsm`` command: run, sweep, firmware (DESIGN section 6)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

import firmware_model
from protocol import ConflictPolicy, Variant
from protocol.words import parse_word
from sim import BUILTIN_TRACKS

from .errors import HostError
from .experiment import DEFAULT_MAX_TRAIN_S, DEFAULT_TRACK, DEFAULT_VARIANT, RUN_MODES, RunSpec, run_experiment
from .kb_table import format_kb
from .live import LiveProgress
from .sweep import map_runs, seed_specs, summarise

VARIANTS = [v.name.lower() for v in Variant]
CONFLICTS = [c.name.lower() for c in ConflictPolicy]


def _add_run_options(p: argparse.ArgumentParser, target_required: bool = False) -> None:
    p.add_argument("--target", default=None if target_required else "P2", required=target_required,
                   help="target expression T over P1..P4 with NOT/AND/OR (default P2)")
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track ({', '.join(BUILTIN_TRACKS)}) or a track JSON file (default {DEFAULT_TRACK})")
    p.add_argument("--variant", default=DEFAULT_VARIANT, choices=VARIANTS, help="DJSM variant")
    p.add_argument("--mode", default="rl", choices=RUN_MODES, help="learn by reinforcement or from the teacher")
    p.add_argument("--conflict", default="specific", choices=CONFLICTS, help="conflict policy of work mode")
    p.add_argument("--max-train-s", type=float, default=DEFAULT_MAX_TRAIN_S,
                   help="cap on simulated training time, s (default %(default)s)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON to FILE")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="djsm", description="DJSM line-robot: train, evaluate, run the firmware.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="train from the home pose, evaluate, print the knowledge base")
    _add_run_options(run)
    run.add_argument("--seed", type=int, default=1, help="seed of the run (firmware RNG and sensor noise)")
    run.add_argument("--port", metavar="DEVICE",
                     help="a firmware already running on this device or pyserial URL; "
                          "without it the firmware model is started on a fresh virtual port")
    run.add_argument("--flash", metavar="FILE", help="keep the firmware's flash in FILE (with the firmware started here)")
    run.add_argument("--inprocess", action="store_true",
                     help="run the firmware in this process on an in-memory port (faster; same bytes)")
    run.add_argument("--quiet", action="store_true", help="no live progress")

    sweep = sub.add_parser("sweep", help="N independent runs with seeds 1..N")
    _add_run_options(sweep, target_required=True)
    sweep.add_argument("--seeds", type=int, required=True, help="number of runs (seeds 1..N)")
    sweep.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")

    bench = sub.add_parser("bench", help="measure the speed figures of the project")
    bench.add_argument("--json", metavar="FILE", help="write the figures as JSON to FILE")
    bench.add_argument("--quick", action="store_true", help="short measurements (a smoke test, not figures)")
    bench.add_argument("--track", help="track of the timed runs (default: the default track)")

    fw = sub.add_parser("firmware", help="run the firmware model on a serial port (as python -m firmware_model)")
    fw.add_argument("--port", help="serial device path or pyserial URL")
    fw.add_argument("--flash", default="robot.flash", help="the EEPROM file (default robot.flash)")
    fw.add_argument("--memory-map", action="store_true", help="print the memory map and exit")
    return parser


def _spec(args: argparse.Namespace, seed: int) -> RunSpec:
    return RunSpec(target=args.target, seed=seed, track=args.track, variant=args.variant, mode=args.mode,
                   conflict=args.conflict, max_train_s=args.max_train_s)


def _write_json(path: str | None, data: Any) -> None:
    if path:
        Path(path).write_text(json.dumps(data, indent=2) + "\n")


def cmd_run(args: argparse.Namespace) -> int:
    spec = _spec(args, args.seed)
    spec.check()  # a bad target or track is reported before anything starts
    where = args.port or ("inprocess" if args.inprocess else "subprocess")
    if args.flash and args.port:
        raise HostError("--flash names the flash of a firmware started here; it cannot go with --port")
    console = Console()
    if args.quiet:
        result = run_experiment(spec, where, args.flash)
    else:
        with LiveProgress() as live:
            result = run_experiment(spec, where, args.flash, on_tick=live)
    print(format_kb([parse_word(w) for w in result["positive"]], [parse_word(w) for w in result["negative"]],
                    result["result"]))
    t, e = result["training"], result["evaluation"]
    console.print(
        f"training: {t['sim_seconds']:.1f} s simulated, {t['laps']:.2f} laps, "
        f"{t['examples_pos']} (+) / {t['examples_neg']} (-) examples, {t['homes']} homes"
        f"{'' if t['complete'] else ' (stopped at the time cap)'}; "
        f"evaluation: {e['starts_passed']}/{len(e['starts'])} starts passed; "
        f"wall {result['timing']['wall_s']:.1f} s",
        highlight=False,
    )
    _write_json(args.json, result)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise HostError(f"--seeds {args.seeds}: give at least 1")
    if args.jobs < 1:
        raise HostError(f"--jobs {args.jobs}: give at least 1")
    base = _spec(args, 1)
    base.check()
    specs = seed_specs(base, range(1, args.seeds + 1))
    t0 = time.perf_counter()
    if args.quiet:
        runs = map_runs(specs, args.jobs)
    else:
        columns = (TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("good {task.fields[good]}"),
                   TimeElapsedColumn())
        with Progress(*columns, console=Console(stderr=True)) as bar:
            task = bar.add_task("runs", total=len(specs), good=0)
            good = [0]

            def done(run: dict[str, Any]) -> None:
                good[0] += run["result"] == "good"
                bar.update(task, advance=1, good=good[0])

            runs = map_runs(specs, args.jobs, done)
    wall = time.perf_counter() - t0
    summary = summarise(runs)
    out = {
        "good_rate": summary["good_rate"],
        "target": args.target,
        "variant": args.variant,
        "track": runs[0]["track"] if runs else args.track,
        "seeds": args.seeds,
        "timing": {"wall_s": round(wall, 3), "jobs": args.jobs,
                   "runs_per_min": round(len(runs) / wall * 60, 2) if wall > 0 else None},
        "runs": runs,
    }
    print(f"{summary['good']}/{summary['count']} good (good_rate {summary['good_rate']:.2f}), "
          f"{out['timing']['runs_per_min']} runs/min with {args.jobs} jobs")
    _write_json(args.json, out)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    import platform

    from .bench import format_bench, run_bench

    results = run_bench(quick=args.quick, log=lambda text: print(text, file=sys.stderr, flush=True), track=args.track)
    results["machine"] = {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
                          "system": platform.system(), "cores": __import__("os").cpu_count()}
    print(format_bench(results))
    _write_json(args.json, results)
    return 0


def cmd_firmware(args: argparse.Namespace) -> int:
    argv = ["--flash", args.flash]
    if args.port:
        argv += ["--port", args.port]
    if args.memory_map:
        argv.append("--memory-map")
    return firmware_model.main(argv, prog="djsm firmware")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = {"run": cmd_run, "sweep": cmd_sweep, "bench": cmd_bench, "firmware": cmd_firmware}[args.command]
    try:
        return handler(args)
    except HostError as exc:
        print(f"djsm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"djsm {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
