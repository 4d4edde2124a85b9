"""The ``djsm`` command (DESIGN section 6): one subcommand per module of host.commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from host.commands import (
    baseline,
    bench,
    config,
    evaluate,
    firmware,
    flash,
    kb,
    replay,
    report,
    results,
    run,
    sweep,
    variants,
    view,
    vport,
)
from host.errors import HostError
from host.lab.presets import canonical
from host.outputs import check_outputs

COMMANDS = (run, sweep, variants, bench, firmware, config, flash, kb, replay, report, view, evaluate, baseline, results, vport)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="djsm", description="DJSM line-robot: train, evaluate, run the firmware.")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.register(p)
        p.set_defaults(handler=module.main)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "variant", None) is not None:
            # One spelling from here on: what the run reports and the store keys it by.
            args.variant = canonical(args.variant)
        check_outputs(args)  # before any work: a run must not end by failing to write its JSON
        return int(args.handler(args))
    except HostError as exc:
        print(f"djsm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"djsm {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
