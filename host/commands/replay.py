"""``djsm replay``: the live dashboard of a session, driven by its log."""

from __future__ import annotations

import argparse

from host.logs.reader import check_log
from host.ui.dashboard import Dashboard, plain_line
from host.ui.replay import replay

NAME = "replay"
HELP = "show a session log on the live dashboard"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="a session log written by djsm (JSON Lines, plain or .jsonl.gz)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="seconds of the session per second of wall time; 0 = as fast as possible (default 1)")


def main(args: argparse.Namespace) -> int:
    check_log(args.log)  # not a log: the error report gives, before any panel is drawn
    with Dashboard(keep=True, replay=True) as dashboard:
        state = replay(args.log, dashboard, args.speed)
    if dashboard.plain:
        print(plain_line(state))
        link = state.link
        print(f"link: {link.frames_tx} tx / {link.frames_rx} rx frames, {link.bad_frames} bad; "
              f"result {state.result.get('result', '?') if state.result else 'not logged'}")
    return 0
