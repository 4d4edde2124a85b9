"""``djsm kb``: the robot's knowledge base: dump, load, clear over the link; show from a flash file."""

from __future__ import annotations

import argparse

from host.commands.common import add_strict_option, warn_flash
from host.logs.writer import add_log_options, open_session_log
from host.outputs import OutputPath
from host.runtime import kb_tools
from host.ui.tables import format_report

NAME = "kb"
HELP = "the robot's knowledge base: dump, load, clear (over the link), show (from a flash file)"


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="kb_command", required=True, metavar="{dump,load,clear,show}")
    dump = sub.add_parser("dump", help="read the knowledge base from the robot",
                          description="Read the knowledge base from the robot and print it as the paper's table.")
    dump.add_argument("--port", metavar="DEVICE", required=True, help="the robot's serial device or pyserial URL")
    dump.add_argument("--json", metavar="FILE", action=OutputPath, help="also write it as a knowledge-base file (JSON)")
    add_strict_option(dump)
    add_log_options(dump, by_default=False)
    dump.set_defaults(kb_handler=_dump)

    load = sub.add_parser("load", help="replace the robot's knowledge base by a file's and save it to flash",
                          description="Replace the robot's knowledge base by the one in FILE (JSON, as "
                                      "`kb dump --json` or `run --json` write it) and save it to flash.")
    load.add_argument("file", metavar="FILE", help="a knowledge-base file (JSON)")
    load.add_argument("--port", metavar="DEVICE", required=True, help="the robot's serial device or pyserial URL")
    load.add_argument("--no-save", action="store_true", help="leave it in RAM only: gone at the next reboot")
    add_log_options(load)
    load.set_defaults(kb_handler=_load)

    clear = sub.add_parser("clear", help="empty the robot's knowledge base and save that to flash",
                           description="Empty the robot's knowledge base and save the empty base to flash.")
    clear.add_argument("--port", metavar="DEVICE", required=True, help="the robot's serial device or pyserial URL")
    clear.add_argument("--no-save", action="store_true", help="clear RAM only: the saved base comes back at reboot")
    add_log_options(clear)
    clear.set_defaults(kb_handler=_clear)

    show = sub.add_parser("show", help="the knowledge base saved in a flash file (offline)",
                          description="Print the knowledge base the robot would boot with from a flash file, "
                                      "and what it found damaged. The file is not changed.")
    show.add_argument("--flash", metavar="FILE", required=True, help="the flash (EEPROM) file")
    show.add_argument("--json", metavar="FILE", action=OutputPath, help="also write it as a knowledge-base file (JSON)")
    add_strict_option(show)
    add_log_options(show, by_default=False)
    show.set_defaults(kb_handler=_show)


def main(args: argparse.Namespace) -> int:
    return int(args.kb_handler(args))


def _print_and_save(args: argparse.Namespace, port: str | None, flash: str | None) -> int:
    with open_session_log(args, NAME) as log:
        log.meta(kb_command=args.kb_command, port=port, flash=flash)
        with kb_tools.robot_link(port, flash, attach=log.attach) as (link, hello):
            kb = kb_tools.read_kb(link)
            found = kb_tools.status(link).flash_status
        print(format_report(kb, found, hello.config_crc))
        where = f"port {port}" if port else f"flash file {flash}"
        warn_flash(NAME, where, kb_tools.flash_problems(found, kb), args.strict)
        if args.json:
            kb_tools.write_kb_file(args.json, kb, {
                "config_crc": f"0x{hello.config_crc:08X}",
                "flash_status": found,
            })
    return 0


def _dump(args: argparse.Namespace) -> int:
    return _print_and_save(args, args.port, None)


def _show(args: argparse.Namespace) -> int:
    return _print_and_save(args, None, args.flash)


def _load(args: argparse.Namespace) -> int:
    kb = kb_tools.load_kb_file(args.file)  # a bad file stops here: nothing is sent
    with open_session_log(args, NAME) as log:
        log.meta(kb_command="load", port=args.port, file=args.file, save=not args.no_save)
        with kb_tools.robot_link(args.port, attach=log.attach) as (link, _hello):
            got = kb_tools.write_kb(link, kb, save=not args.no_save)
        derived = ((len(got.hypotheses_pos) - len(kb.hypotheses_pos))
                   + (len(got.hypotheses_neg) - len(kb.hypotheses_neg)))
        counts = ", ".join(f"{len(t)} {title}" for t, title in zip(got.tables(), kb_tools.TABLE_TITLES))
        print(f"loaded {args.file}: {counts}"
              + (f" ({derived} hypotheses derived from the examples)" if derived else "")
              + ("; not saved (RAM only)" if args.no_save else "; saved to flash"))
    return 0


def _clear(args: argparse.Namespace) -> int:
    with open_session_log(args, NAME) as log:
        log.meta(kb_command="clear", port=args.port, save=not args.no_save)
        with kb_tools.robot_link(args.port, attach=log.attach) as (link, _hello):
            kb_tools.clear_kb(link, save=not args.no_save)
        print("knowledge base cleared" + ("; not saved (RAM only)" if args.no_save else " and saved to flash"))
    return 0
