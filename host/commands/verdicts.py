"""``djsm verdicts``: how a target's rules judge the built-in teacher's moves."""

from __future__ import annotations

import argparse

from sim import BUILTIN_TRACKS

from host.commands.common import write_json
from host.lab.experiment import DEFAULT_TRACK, RunSpec
from host.lab.verdicts import teacher_verdicts
from host.outputs import OutputPath

NAME = "verdicts"
HELP = ("judge the built-in teacher's moves by a target's rules 1-4, state by state: where its move gets "
        "both verdicts, the target cannot teach it")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", default="P2", help="target expression T over P1..P4 with NOT/AND/OR (default P2)")
    p.add_argument("--track", default=DEFAULT_TRACK,
                   help=f"built-in track ({', '.join(BUILTIN_TRACKS)}) or a track JSON file (default {DEFAULT_TRACK})")
    p.add_argument("--json", metavar="FILE", action=OutputPath, help="write the rows as JSON to FILE")


def main(args: argparse.Namespace) -> int:
    spec = RunSpec(target=args.target, track=args.track)
    config = spec.firmware_config()  # a bad target is an error before any driving
    track = spec.load_track()
    rows = teacher_verdicts(track, config)
    write_json(args.json, {"target": args.target, "track": track.name, "states": [r.to_json() for r in rows]})
    print(f"the teacher's moves on {track.name}, judged by T = {args.target} "
          "(2 laps from each of the 4 evaluation starts)")
    print(f"{'11223344':<9} {'move':<4} {'rule 1':>6} {'rule 2':>6} {'rule 3':>6} {'rule 4':>6}"
          f"   {'paper +/-':>9}   {'strict +/-':>10}")
    for r in rows:
        print(f"{r.state:<9} {r.move:<4} {r.rules[0]:>6} {r.rules[1]:>6} {r.rules[2]:>6} {r.rules[3]:>6}"
              f"   {_pair(r.positive, r.negative, 9):<15}{_pair(*r.strict, 8)}")
    return 0


def _pair(positive: int, negative: int, width: int) -> str:
    """``+/-`` right-aligned in ``width``, marked when the move got both verdicts."""
    return f"{f'{positive}/{negative}':>{width}}{'  both' if positive and negative else ''}"
