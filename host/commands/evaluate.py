"""``djsm evaluate``: evaluate the knowledge base the robot already has, learning nothing."""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from pathlib import Path

from protocol.limits import DEFAULT_BAUD
from sim import BUILTIN_TRACKS

from host.commands.common import add_strict_option, warn_flash, write_json
from host.errors import UsageError
from host.lab.experiment import DEFAULT_TRACK, evaluate_only
from host.lab.tracks import find_track
from host.logs.writer import add_log_options, open_session_log
from host.outputs import OutputPath
from host.runtime import kb_tools
from host.runtime.kb_tools import flash_status_text
from host.runtime.link import Link
from host.ui.dashboard import Dashboard
from host.ui.tables import format_run_kb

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
    p.add_argument("--json", metavar="FILE", action=OutputPath, help="write the result as JSON to FILE")
    p.add_argument("--quiet", action="store_true", help="no live dashboard")
    add_strict_option(p)
    add_log_options(p)


def main(args: argparse.Namespace) -> int:
    if args.flash and not Path(args.flash).is_file():
        raise UsageError(f"no flash file {args.flash}; `djsm run --flash {args.flash}` makes one")
    if not 0 <= args.seed <= 0xFFFFFFFF:
        raise UsageError(f"--seed {args.seed} out of range 0..4294967295")
    where = args.port or ("inprocess" if args.inprocess else "subprocess")
    robot = f"port {args.port}" if args.port else f"flash file {args.flash}"

    def check(link: Link) -> None:
        # Before the evaluation: with --strict a damaged flash costs no four starts.
        kb = kb_tools.read_kb(link)
        warn_flash(NAME, robot, kb_tools.flash_problems(kb_tools.status(link).flash_status, kb), args.strict)

    with ExitStack() as stack:
        # Evaluating only reads the robot: the firmware boots from a copy, since boot
        # formats a short file and fills an empty config slot.
        flash = str(stack.enter_context(kb_tools.flash_copy(args.flash))) if args.flash else None
        log = stack.enter_context(open_session_log(args, NAME))
        log.meta(where=where, flash=args.flash, seed=args.seed, baud=DEFAULT_BAUD,
                 track=_track_dict(args.track))
        with ExitStack() as shown:
            if not args.quiet:
                log.subscribe(shown.enter_context(Dashboard()).apply)
            result = evaluate_only(where, flash, args.track, args.seed, on_tick=log.on_tick, attach=log.attach,
                                   check=check)
        log.event("result", result=result)
        print(format_run_kb(result))
        e = result["evaluation"]
        print(
            f"evaluation on {result['track']}: {e['starts_passed']}/{len(e['starts'])} starts passed, "
            f"{e['laps']:.2f} laps; config CRC {result['firmware']['config_crc']}; "
            f"flash: {flash_status_text(result['firmware']['flash_status'])}; wall {result['timing']['wall_s']:.1f} s"
        )
        write_json(args.json, result)
    return 0


def _track_dict(name: str) -> dict[str, object] | None:
    """The track for the report's path figure; a bad name is evaluate_only's to report."""
    try:
        return find_track(name).to_dict()
    except UsageError:
        return None
