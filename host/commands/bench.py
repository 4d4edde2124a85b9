"""``djsm bench``: measure the speed figures of the project."""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path
from typing import Any

from ..bench import format_bench, run_bench
from .common import write_json

NAME = "bench"
HELP = "measure the speed figures of the project"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON to FILE")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke test, not figures)")
    p.add_argument("--track", help="track of the timed runs (default: the default track)")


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
    results = run_bench(quick=args.quick, log=lambda text: print(text, file=sys.stderr, flush=True), track=args.track)
    results["machine"] = machine()
    print(format_bench(results))
    write_json(args.json, results)
    return 0
