"""``djsm firmware``: run a firmware on a serial port: the model (as ``python -m
firmware_model``) or, with ``--avr``, the C firmware for the ATmega328P in simavr."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import firmware_model

from host.errors import FirmwareProcessError
from host.runtime import avr

NAME = "firmware"
HELP = "run the firmware on a serial port: the model, or with --avr the real one in simavr"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", help="serial device path or pyserial URL (with --avr: a device path; "
                                  "without --port the AVR gets a fresh pty whose path it prints)")
    p.add_argument("--flash", default="robot.flash", help="the EEPROM file (default robot.flash)")
    p.add_argument("--memory-map", action="store_true", help="print the memory map and exit")
    p.add_argument("--avr", action="store_true",
                   help="run the C firmware for the ATmega328P in simavr (build it with make firmware)")
    p.add_argument("--native", action="store_true",
                   help="run the C firmware compiled for this machine in place of the model "
                        "(built on first use with the system's C compiler)")
    p.add_argument("--realtime", action="store_true",
                   help="with --avr: simulated time follows wall time, as on a real part "
                        "(default: as fast as the simulation goes)")


def _avr_memory_map() -> int:
    avr.check_built()
    proc = subprocess.run(["avr-size", "-A", str(avr.ELF)], capture_output=True, text=True)
    print(proc.stdout.rstrip() or proc.stderr.rstrip())
    stack = avr.BUILD / "stack.json"
    if stack.exists():
        print(f"measured stack over the workload of make firmware: {stack.read_text().strip()}")
    return proc.returncode


def main(args: argparse.Namespace) -> int:
    if args.avr and args.native:
        print("error: --avr and --native: give one of them (the C firmware in simavr, or compiled "
              "for this machine)", file=sys.stderr)
        return 2
    if args.avr:
        try:
            if args.memory_map:
                return _avr_memory_map()
            argv = avr.command(args.port, args.flash, realtime=args.realtime)
        except FirmwareProcessError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        sys.stdout.flush()
        # The host program takes this process's place: signals reach it directly.
        os.execv(argv[0], argv)
    argv = ["--flash", args.flash]
    if args.port:
        argv += ["--port", args.port]
    if args.memory_map:
        argv.append("--memory-map")
    if args.native:
        argv.append("--native")
    return firmware_model.main(argv, prog="djsm firmware")
