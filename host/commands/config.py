"""``djsm config``: write the documented defaults, compile a config file, show a robot's config."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocol.config_image import IMAGE_SIZE

from host.commands.common import warn_flash
from host.errors import LinkError, UsageError
from host.lab import config_file
from host.logs.writer import add_log_options, open_session_log
from host.outputs import OutputPath
from host.runtime import flasher, kb_tools

NAME = "config"
HELP = "the robot's config file: init, build (to .bin / .hex), show (read back from a robot)"


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="config_command", required=True, metavar="{init,build,show}")
    init = sub.add_parser("init", help="write the defaults (djsm run's variant) as a documented config file",
                          description="Write the defaults (the factory image's, with djsm run's variant) as a "
                                      "documented TOML config file.")
    init.add_argument("-o", "--output", metavar="FILE", action=OutputPath, help="write to FILE (default: print)")
    init.set_defaults(config_handler=_init)

    build = sub.add_parser("build", help="check a config file and compile it to the binary image",
                           description="Check a TOML config file and compile it to the binary config image.")
    build.add_argument("file", metavar="FILE", help="the TOML config file")
    build.add_argument("-o", "--output", metavar="OUT", required=True, action=OutputPath,
                       help="OUT.bin (the raw image) or OUT.hex (Intel HEX, the image at address 0)")
    build.set_defaults(config_handler=_build)

    show = sub.add_parser("show", help="read back the active config and print it as TOML",
                          description="Read the active config back from the robot and print it as TOML.")
    where = show.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", metavar="DEVICE", help="the robot's serial device or pyserial URL")
    where.add_argument("--flash", metavar="FILE", help="a flash file, read without changing it")
    add_log_options(show, by_default=False)
    show.set_defaults(config_handler=_show)


def main(args: argparse.Namespace) -> int:
    return int(args.config_handler(args))


def _init(args: argparse.Namespace) -> int:
    # The defaults of a file: the factory image's, but the variant djsm run uses.
    text = config_file.format_config(config_file.loads_config(""))
    if args.output:
        path = Path(args.output)
        if path.exists():
            raise UsageError(f"{path} exists; remove it first or name another file")
        try:
            path.write_text(text)
        except OSError as exc:
            raise UsageError(f"cannot write {path}: {exc.strerror}") from exc
        print(f"wrote the defaults to {path}")
    else:
        sys.stdout.write(text)
    return 0


def _build(args: argparse.Namespace) -> int:
    config = config_file.load_config(args.file)
    image = config.to_image()
    config_file.write_image(args.output, image)
    print(f"{args.file} -> {args.output}: {len(image)} bytes, config CRC 0x{flasher.config_crc(image):08X}")
    return 0


def _show(args: argparse.Namespace) -> int:
    with open_session_log(args, NAME) as log:
        log.meta(config_command="show", port=args.port, flash=args.flash)
        with kb_tools.robot_link(args.port, args.flash, attach=log.attach) as (link, hello):
            image = flasher.read_image(link, IMAGE_SIZE)
            found = kb_tools.status(link).flash_status
    if flasher.config_crc(image) != hello.config_crc:
        raise LinkError(
            f"the image read back has CRC 0x{flasher.config_crc(image):08X}, "
            f"but HELLO says the firmware runs 0x{hello.config_crc:08X}"
        )
    config = kb_tools.config_from_image(image)
    where = f"port {args.port}" if args.port else f"flash file {args.flash}"
    header = (
        f"The active config of the robot on {where}, read back with CFG_READ.",
        f"config CRC 0x{hello.config_crc:08X}, firmware {hello.fw_version >> 8}.{hello.fw_version & 0xFF}",
        f"flash at boot: {kb_tools.flash_status_text(found)}",
        "Every key, its unit and range: docs/config.md.",
    )
    sys.stdout.write(config_file.format_config(config, header))
    warn_flash(NAME, where, kb_tools.flash_problems(found), strict=False)
    return 0
