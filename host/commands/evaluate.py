"""``djsm evaluate``: evaluate the knowledge base the robot already has, learning nothing."""

from __future__ import annotations

import argparse
from pathlib import Path

from protocol.words import parse_word
from sim import BUILTIN_TRACKS

from ..errors import UsageError
from ..experiment import DEFAULT_TRACK, evaluate_only
from ..kb_table import format_kb
from ..kb_tools import flash_status_text
from ..live import LiveProgress
from .common import write_json

NAME = "evaluate"
HELP = "evaluate the robot's saved knowledge base in work mode (four starts), learning nothing"


def register(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--flash", metavar="FILE",
                       help="start the firmware model from this flash file (as `djsm run --flash` left it)")
    where.add_argument("--port", metavar="DEVICE", help="a robot already running on this device or pyserial URL")
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track ({', '.join(BUILTIN_TRACKS)}) or a track JSON file (default {DEFAULT_TRACK})")
    p.add_argument("--seed", type=int, default=1, help="seed of the simulated sensors' noise (default 1)")
    p.add_argument("--inprocess", action="store_true",
                   help="run the firmware in this process on an in-memory port (faster; same bytes)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON to FILE")
    p.add_argument("--quiet", action="store_true", help="no live progress")


def main(args: argparse.Namespace) -> int:
    if args.flash and not Path(args.flash).is_file():
        raise UsageError(f"no flash file {args.flash}; `djsm run --flash {args.flash}` makes one")
    if not 0 <= args.seed <= 0xFFFFFFFF:
        raise UsageError(f"--seed {args.seed} out of range 0..4294967295")
    where = args.port or ("inprocess" if args.inprocess else "subprocess")
    if args.quiet:
        result = evaluate_only(where, args.flash, args.track, args.seed)
    else:
        with LiveProgress() as live:
            result = evaluate_only(where, args.flash, args.track, args.seed, on_tick=live)
    print(format_kb([parse_word(w) for w in result["positive"]], [parse_word(w) for w in result["negative"]],
                    result["result"]))
    e = result["evaluation"]
    print(
        f"evaluation on {result['track']}: {e['starts_passed']}/{len(e['starts'])} starts passed, "
        f"{e['laps']:.2f} laps; config CRC {result['firmware']['config_crc']}; "
        f"flash: {flash_status_text(result['firmware']['flash_status'])}; wall {result['timing']['wall_s']:.1f} s"
    )
    write_json(args.json, result)
    return 0
