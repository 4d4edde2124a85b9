"""``djsm bench``: measure the speed figures of the project."""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path
from typing import Any

from host.commands.common import read_json, write_json
from host.doc_blocks import read_block, read_text, update_file
from host.errors import UsageError
from host.lab.bench import avr_bench, format_avr, format_bench, readme_speed, run_bench
from host.outputs import Out, OutputPath

NAME = "bench"
HELP = "measure the speed figures of the project"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="FILE", action=OutputPath, help="write the figures as JSON to FILE")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke test, not figures)")
    p.add_argument("--track", help="track of the timed runs (default: the default track)")
    p.add_argument("--readme", metavar="FILE", action=OutputPath, kind=Out.EXISTING,
                   help="also rewrite the block '<!-- djsm:speed -->' of this Markdown file with the figures")
    p.add_argument("--from-json", metavar="FILE",
                   help="measure nothing: take the figures of an earlier --json (to rewrite --readme)")
    p.add_argument("--avr", action="store_true",
                   help="measure only the C firmware's control tick in simavr (needs make firmware)")


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "system": platform.system()}


def main(args: argparse.Namespace) -> int:
    if args.avr:
        if args.readme or args.from_json:
            raise UsageError("--avr measures the AVR figures alone; --readme and --from-json take the whole bench")
        results = avr_bench(quick=args.quick, track=args.track)
        results["machine"] = machine()
        print(format_avr(results))
        write_json(args.json, results)
        return 0
    if args.readme:
        # A README without the block fails now, not after the measurements.
        read_block(read_text(args.readme), "speed", args.readme)
    if args.from_json:
        results = read_json(args.from_json)
    else:
        results = run_bench(quick=args.quick, log=lambda text: print(text, file=sys.stderr, flush=True),
                            track=args.track)
        results["machine"] = machine()
    try:
        table = format_bench(results)
        block = readme_speed(results) if args.readme else ""
    except (KeyError, TypeError) as exc:
        raise UsageError(f"{args.from_json} is not the JSON of djsm bench (missing or bad figure {exc})") from exc
    print(table)
    write_json(args.json, results)
    if args.readme:
        update_file(args.readme, "speed", block)
    return 0
