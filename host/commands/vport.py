"""``djsm vport``: a linked pair of virtual serial ports, optionally a slow and noisy line.

The first two lines of output are the two device paths, A then B; the relay runs
until SIGINT or SIGTERM and then reports what it carried and what it did to it.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import time
from typing import Any

from host.outputs import OutputPath, write_text_whole
from host.runtime.transports.pty_pair import PtyPair
from host.runtime.vport import Channel, LineModel, describe

NAME = "vport"
HELP = "a linked pair of virtual serial ports (A, B) that can act as a slow, noisy UART line"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--baud", type=int, default=0,
                   help="pace the bytes as a UART at this rate would, 8N1 (default 0: as fast as the ptys)")
    p.add_argument("--ber", type=float, default=0.0, help="bit error rate: each data bit flipped with this probability")
    p.add_argument("--drop", type=float, default=0.0, help="each byte lost with this probability")
    p.add_argument("--garbage", type=float, default=0.0,
                   help="before each byte, a burst of 1..16 random bytes with this probability")
    p.add_argument("--seed", type=int, default=1, help="seed of the faults, so a line can be replayed (default 1)")
    p.add_argument("--json", metavar="FILE", action=OutputPath,
                   help="write what the relay did as JSON to FILE when stopped")


def _lines(args: argparse.Namespace) -> tuple[LineModel, LineModel]:
    # LineModel checks the values (UsageError naming the option) before any pty is made.
    common = dict(baud=args.baud, ber=args.ber, drop=args.drop, garbage=args.garbage, seed=args.seed)
    return LineModel(stream="a_to_b", **common), LineModel(stream="b_to_a", **common)


def main(args: argparse.Namespace) -> int:
    a_to_b, b_to_a = _lines(args)
    stop: list[int] = []
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    old_wake = signal.set_wakeup_fd(wake_w)
    started = time.monotonic()
    try:
        with PtyPair(Channel(a_to_b), Channel(b_to_a)) as pair:
            print(pair.devices[0])
            print(pair.devices[1], flush=True)
            pair.serve(lambda: bool(stop), wake_r)
    finally:
        signal.set_wakeup_fd(old_wake)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        os.close(wake_r)
        os.close(wake_w)
    seconds = time.monotonic() - started
    print(f"vport: relayed for {seconds:.1f} s, stopped by {signal.Signals(stop[0]).name}")
    print(describe("A->B", a_to_b.stats, args.baud))
    print(describe("B->A", b_to_a.stats, args.baud), flush=True)
    if args.json:
        report: dict[str, Any] = {
            "seconds": round(seconds, 3),
            "devices": list(pair.devices),
            "line": {"baud": args.baud, "ber": args.ber, "drop": args.drop, "garbage": args.garbage,
                     "seed": args.seed},
            "a_to_b": a_to_b.stats.as_json(),
            "b_to_a": b_to_a.stats.as_json(),
        }
        write_text_whole(args.json, json.dumps(report, indent=2) + "\n")
    return 0
