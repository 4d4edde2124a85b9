"""The ``djsm`` command (DESIGN section 6): one subcommand per module of host.commands."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from host.errors import HostError
from host.lab.presets import canonical
from host.outputs import check_outputs

#: The subcommands, each the module ``host.commands.NAME``, in the order of ``djsm --help``.
COMMANDS = ("run", "sweep", "variants", "bench", "firmware", "config", "flash", "kb", "replay", "report", "view",
            "evaluate", "baseline", "results", "vport", "verdicts")

#: The exit status of a command whose reader closed the pipe: a shell's for a SIGPIPE (128 + 13).
BROKEN_PIPE_EXIT = 141


def command_module(name: str) -> ModuleType:
    """The module of subcommand ``name`` (one of :data:`COMMANDS`)."""
    return importlib.import_module(f"host.commands.{name}")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``djsm`` parser; with ``only``, the one subcommand of that name and no other.

    A command imports only its own module: each pulls in what it needs (the simulator,
    matplotlib, Dask, gymnasium ...), and a ``djsm variants`` should not wait for a
    baseline's imports.  ``djsm --help`` and a name that is no command get them all."""
    parser = argparse.ArgumentParser(prog="djsm", description="DJSM line-robot: train, evaluate, run the firmware.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in (only,) if only in COMMANDS else COMMANDS:
        module = command_module(name)
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.register(p)
        p.set_defaults(handler=module.main)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(words[0] if words else None).parse_args(words)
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
    except BrokenPipeError:
        # The reader left (``djsm variants | head``): what is left unprinted has no reader.
        # Python flushes stdout again at exit, so it goes to the null device, not a traceback.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE_EXIT


if __name__ == "__main__":
    sys.exit(main())
