"""``djsm run``: train from the home pose, evaluate, print the knowledge base."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any


from protocol import Drive
from sim import Observation

from host.commands.common import add_run_options, spec_from, write_json
from host.errors import HostError, LinkError
from host.lab import config_file
from host.lab.experiment import TickCallback, log_meta, run_experiment
from host.logs.writer import add_log_options, open_session_log
from host.outputs import OutputPath
from host.runtime import kb_tools
from host.runtime.link import Link
from host.runtime.session import Session
from host.ui.dashboard import Dashboard
from host.ui.tables import format_run_kb, summary_line

NAME = "run"
HELP = "train from the home pose, evaluate, print the knowledge base"


def register(p: argparse.ArgumentParser) -> None:
    add_run_options(p)
    p.add_argument("--seed", type=int, default=1, help="seed of the run (firmware RNG and sensor noise)")
    p.add_argument("--port", metavar="DEVICE",
                   help="a firmware already running on this device or pyserial URL; "
                        "without it the firmware model is started on a fresh virtual port")
    p.add_argument("--flash", metavar="FILE", action=OutputPath,
                   help="keep the firmware's flash in FILE (with the firmware started here); "
                        "the knowledge base learned is saved there at the end")
    p.add_argument("--inprocess", action="store_true",
                   help="run the firmware in this process on an in-memory port (faster; same bytes)")
    p.add_argument("--avr", action="store_true",
                   help="run the C firmware for the ATmega328P in simavr on a fresh virtual port "
                        "(build it with make firmware)")
    p.add_argument("--quiet", action="store_true", help="no live dashboard")
    p.add_argument("--view", action="store_true", help="a live window of the simulated world (needs pygame)")
    add_log_options(p)


def _chain(callbacks: list[TickCallback]) -> TickCallback:
    if len(callbacks) == 1:
        return callbacks[0]

    def each(phase: str, session: Session, obs: Observation, drive: Drive) -> None:
        for callback in callbacks:
            callback(phase, session, obs, drive)

    return each


def faults_line(result: dict[str, Any]) -> str:
    """What the link and the firmware survived, in one line; empty when nothing happened."""
    link, fw = result["link"], result["firmware"]
    parts = []
    if link.get("retries"):
        parts.append(f"{link['retries']} frames sent again, {link['dropped_frames']} damaged frames dropped, "
                     f"{link.get('rx_lost', 0)} of the firmware's frames lost")
    if fw.get("reboots"):
        at = ", ".join(f"t_ms={r['t_ms']}" for r in fw.get("reboot_log", []))
        parts.append(f"the firmware rebooted {fw['reboots']} time(s) ({at}); its mode and knowledge base "
                     "were restored")
    return "faults survived: " + "; ".join(parts) if parts else ""


def flash_lines(path: str, size_before: int | None, result: dict[str, Any]) -> list[str]:
    """What a run did to its ``--flash`` file (``size_before``: None when it did not exist)."""
    fw = result["firmware"]
    lines: list[str] = []
    if size_before is None:
        lines.append(f"created ({fw['eeprom_total']} bytes)")
    elif size_before != fw["eeprom_total"]:
        lines.append(f"was {size_before} bytes, not {fw['eeprom_total']}: formatted to {fw['eeprom_total']} "
                     "bytes, the regions that were readable kept")
    examples = result["examples"]
    lines.append(f"now holds the run's config (CRC {fw['config_crc']}) and the knowledge base learned "
                 f"({len(result['positive'])} (+) / {len(result['negative'])} (-) hypotheses, "
                 f"{len(examples['positive'])} (+) / {len(examples['negative'])} (-) examples)")
    return [f"flash file {path}: {line}" for line in lines]


def settings_lines(changes: Sequence[tuple[str, str, str]]) -> list[str]:
    """The settings the run's config changes on the robot (``config_changes``), for stderr."""
    if not changes:
        return []
    width = max(len(key) for key, _, _ in changes)
    return ([f"the run's config replaces {len(changes)} setting(s) on the robot (old -> new; "
             "`djsm flash FILE` puts a config back):"]
            + [f"  {key:<{width}}  {before} -> {after}" for key, before, after in changes])


def main(args: argparse.Namespace) -> int:
    if args.view:
        from host.ui.view import check_display  # pygame is optional: load it only when asked

        check_display()
    spec = spec_from(args, args.seed)
    spec.check()  # a bad target or track is reported before anything starts
    if args.flash and args.port:
        raise HostError("--flash names the flash of a firmware started here; it cannot go with --port")
    if sum(map(bool, (args.port, args.inprocess, args.avr))) > 1:
        raise HostError("--port, --inprocess and --avr each say where the firmware runs: give one")
    where = args.port or ("inprocess" if args.inprocess else "avr" if args.avr else "subprocess")
    track = spec.load_track()
    flash_size = Path(args.flash).stat().st_size if args.flash and Path(args.flash).is_file() else None
    with open_session_log(args, NAME) as log:
        log.meta(**log_meta(spec, where, track))

        def compare(link: Link) -> None:
            # A robot flashed by hand (djsm flash) loses its settings to the run's: say which.
            try:
                old = kb_tools.read_config(link)
            except LinkError as exc:
                print(f"djsm run: warning: the robot's config could not be read before the upload ({exc}); "
                      "the run's config replaces it", file=sys.stderr, flush=True)
                return
            changes = config_file.config_changes(old, spec.firmware_config())
            log.event("settings_replaced", changes=[list(c) for c in changes])
            for line in settings_lines(changes):
                print(f"djsm run: {line}", file=sys.stderr, flush=True)

        with ExitStack() as stack:
            if not args.quiet:
                log.subscribe(stack.enter_context(Dashboard()).apply)
            # A log nothing reads (--no-log --quiet) is handed no tick and no link: a run
            # with no watcher here evaluates its starts side by side (host.lab.starts).
            ticks: list[TickCallback] = [log.on_tick] if log.watching else []
            if args.view:
                from host.ui.view import WorldView  # pygame is optional: load it only when asked

                ticks.append(stack.enter_context(WorldView(track, title=f"djsm run, seed {spec.seed}")).on_tick)
            result = run_experiment(spec, where, args.flash, on_tick=_chain(ticks) if ticks else None,
                                    attach=log.attach if log.watching else None,
                                    before_upload=compare if args.port or flash_size is not None else None)
        log.event("result", result=result)
        print(format_run_kb(result))
        # Plain print: rich would wrap the line at 80 columns mid-phrase when not on a terminal.
        print(f"{summary_line(result)}; wall {result['timing']['wall_s']:.1f} s")
        faults = faults_line(result)
        if faults:
            print(faults)  # one line, whatever the width: a log reader or a test greps for it
        if args.flash:
            for line in flash_lines(args.flash, flash_size, result):
                print(f"djsm run: {line}", file=sys.stderr)
        write_json(args.json, result)
    return 0
