"""``djsm report``: PNG figures and a one-page summary of a session log, or how the
failed evaluation starts of many logs ended."""

from __future__ import annotations

import argparse
from pathlib import Path

from host.errors import UsageError
from host.outputs import Out, OutputPath

NAME = "report"
HELP = "draw the figures of a session log (PNG) and a one-page summary"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", nargs="+",
                   help="a session log written by djsm (JSON Lines, plain or .jsonl.gz); several with --endings")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("-o", "--out", metavar="DIR", action=OutputPath, kind=Out.DIR,
                     help="directory for the PNG files and summary.md (made when missing)")
    how.add_argument("--endings", action="store_true",
                     help="print how each failed evaluation start of the LOGs ended, and a tally; write nothing")


def main(args: argparse.Namespace) -> int:
    if args.endings:
        from host.logs.reader import read_log
        from host.ui.endings import endings, tally_markdown

        # Every log is read before anything is printed: a bad one is an error, not half a table.
        found = [(Path(log).name, endings(read_log(log))) for log in args.log]
        print("\n".join(tally_markdown(found, len(args.log))))
        return 0
    if len(args.log) > 1:
        raise UsageError(f"-o draws one log; {len(args.log)} were given (--endings reads several)")
    from host.ui.report import make_report  # matplotlib: paid for by the command that draws, not by every djsm

    for path in make_report(args.log[0], args.out):
        print(path)
    return 0
