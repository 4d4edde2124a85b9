"""The real firmware for the ATmega328P, run in simavr: where its build is and how it starts.

``make firmware`` builds ``build/avr/djsm.elf`` (the C firmware of
``firmware_model/avr/``) and ``build/avr/djsm-simavr`` (a small host program on
libsimavr that runs the ELF with its UART0 on a serial device and its EEPROM in a
flash file of the model's format).  :func:`command` is the command line that
:class:`host.runtime.firmware_process.FirmwareProcess` starts in place of
``python -m firmware_model``; everything else on the wire is the same.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from pathlib import Path

from host.errors import FirmwareProcessError

#: The source checkout this package runs from (an editable install).
REPO = Path(__file__).resolve().parents[2]
#: Where `make firmware` puts the build; DJSM_AVR_BUILD names another folder.
BUILD = Path(os.environ.get("DJSM_AVR_BUILD", REPO / "build" / "avr"))
ELF = BUILD / "djsm.elf"
SIMHOST = BUILD / "djsm-simavr"
#: The line before the pty path when the host program makes its own pty.
PTY_MARKER = "djsm-simavr: uart0 on "
#: The Debian packages the build needs, and what each brings.
PACKAGES = ("gcc-avr", "avr-libc", "binutils-avr", "simavr", "libsimavr-dev", "libelf-dev")
INSTALL_HINT = ("apt-get install --no-install-recommends " + " ".join(PACKAGES)
                + ", then make firmware (docs/firmware-avr.md)")


def toolchain_missing() -> str | None:
    """None when the AVR toolchain and libsimavr are installed, else what is missing."""
    missing = [tool for tool in ("avr-gcc", "avr-objcopy", "avr-size", "gcc", "pkg-config")
               if shutil.which(tool) is None]
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        missing.append("libsimavr-dev")
    elif shutil.which("pkg-config") and subprocess.run(
            ["pkg-config", "--exists", "simavr"], capture_output=True).returncode != 0:
        missing.append("libelf-dev (pkg-config simavr fails without it)")
    return ", ".join(missing) if missing else None


def build(quiet: bool = True) -> None:
    """``make firmware`` in the checkout (FirmwareProcessError with its output when it fails)."""
    lock = REPO / "build" / ".make-firmware.lock"
    lock.parent.mkdir(exist_ok=True)
    # One make at a time: test workers side by side would otherwise write the same files.
    with open(lock, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-s", "-C", str(REPO), "firmware"], capture_output=True, text=True)
    if proc.returncode != 0:
        raise FirmwareProcessError(f"make firmware failed:\n{proc.stdout}{proc.stderr}".rstrip())
    if not quiet:
        print(proc.stdout, end="")


def check_built() -> None:
    """FirmwareProcessError in one sentence when the ELF or the host program is missing."""
    for path, what in ((ELF, "the AVR firmware"), (SIMHOST, "its simavr host program")):
        if not path.exists():
            why = toolchain_missing()
            need = f"the toolchain is missing ({why}): {INSTALL_HINT}" if why else "run make firmware"
            raise FirmwareProcessError(f"{what} is not built ({path} is missing); {need}")


def command(device: str | None, flash: str, stats: str | None = None, realtime: bool = False) -> list[str]:
    """The command line of the AVR firmware on ``device`` (None: a fresh pty it prints)."""
    check_built()
    argv = [str(SIMHOST)]
    if device:
        argv += ["--port", device]
    argv += ["--flash", flash]
    if stats:
        argv += ["--stats", stats]
    if realtime:
        argv.append("--realtime")
    return argv + [str(ELF)]
