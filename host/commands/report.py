"""``djsm report``: PNG figures and a one-page summary of a session log."""

from __future__ import annotations

import argparse

from host.outputs import Out, OutputPath

NAME = "report"
HELP = "draw the figures of a session log (PNG) and a one-page summary"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="a session log written by djsm (JSON Lines, plain or .jsonl.gz)")
    p.add_argument("-o", "--out", metavar="DIR", required=True, action=OutputPath, kind=Out.DIR,
                   help="directory for the PNG files and summary.md (made when missing)")


def main(args: argparse.Namespace) -> int:
    from host.ui.report import make_report  # matplotlib: paid for by the command that draws, not by every djsm

    for path in make_report(args.log, args.out):
        print(path)
    return 0
