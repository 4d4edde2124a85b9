"""``djsm firmware``: run the firmware model on a serial port (as ``python -m firmware_model``)."""

from __future__ import annotations

import argparse

import firmware_model

NAME = "firmware"
HELP = "run the firmware model on a serial port (as python -m firmware_model)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", help="serial device path or pyserial URL")
    p.add_argument("--flash", default="robot.flash", help="the EEPROM file (default robot.flash)")
    p.add_argument("--memory-map", action="store_true", help="print the memory map and exit")


def main(args: argparse.Namespace) -> int:
    argv = ["--flash", args.flash]
    if args.port:
        argv += ["--port", args.port]
    if args.memory_map:
        argv.append("--memory-map")
    return firmware_model.main(argv, prog="djsm firmware")
