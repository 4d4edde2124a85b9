"""``djsm flash``: check a config, upload it as a bootloader would, verify it, report the new CRC."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.progress import BarColumn, DownloadColumn, Progress, TextColumn

from protocol import Hello, HelloReq

from host.commands.common import warn_flash
from host.errors import UsageError
from host.lab import config_file
from host.logs.writer import add_log_options, open_session_log
from host.runtime import flasher, kb_tools
from host.runtime.firmware_process import firmware_link

NAME = "flash"
HELP = "check a config file, upload it to the robot, read it back and report the new config CRC"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a TOML config file, or an image built by `djsm config build` (.bin/.hex)")
    p.add_argument("--port", metavar="DEVICE", required=True, help="the robot's serial device or pyserial URL")
    p.add_argument("--chunk", type=int, default=flasher.DEFAULT_CHUNK,
                   help="bytes per CFG_DATA chunk, 1..200 (default %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_log_options(p)


def main(args: argparse.Namespace) -> int:
    config = config_file.load_any(args.file)  # a bad file stops here: nothing is sent
    if not 1 <= args.chunk <= 200:
        raise UsageError(f"--chunk {args.chunk}: allowed 1..200 bytes")
    image = config.to_image()
    new_crc = flasher.config_crc(image)
    err = Console(stderr=True, highlight=False)
    err.print(f"{args.file}: valid, {len(image)} bytes, config CRC 0x{new_crc:08X}")
    stats = flasher.UploadStats()
    with open_session_log(args, NAME) as log:
        log.meta(file=args.file, port=args.port, image_size=len(image), config_crc=f"0x{new_crc:08X}")
        with firmware_link(args.port, attach=log.attach) as link:
            old = link.ask(HelloReq(), Hello)
            if args.quiet:
                hello = flasher.upload(link, config, chunk=args.chunk, stats=stats)
            else:
                columns = (TextColumn("uploading"), BarColumn(), DownloadColumn())
                with Progress(*columns, console=err) as bar:
                    task = bar.add_task("upload", total=len(image))
                    hello = flasher.upload(link, config, chunk=args.chunk, stats=stats,
                                           progress=lambda done, total: bar.update(task, completed=done))
            after = kb_tools.status(link)
        log.event("flashed", config_crc=f"0x{hello.config_crc:08X}", previous_crc=f"0x{old.config_crc:08X}",
                  resends=stats.resends, restarts=stats.restarts)
        faults = ""
        if stats.resends or stats.restarts:
            faults = f" ({stats.resends} chunks resent, {stats.restarts} restarts)"
        print(f"flashed {args.file}: the robot runs config CRC 0x{hello.config_crc:08X} "
              f"(was 0x{old.config_crc:08X}), read back and verified{faults}")
        print(f"flash: {kb_tools.flash_status_text(after.flash_status)}")
        warn_flash(NAME, f"port {args.port}", kb_tools.flash_problems(after.flash_status), strict=False)
    return 0
