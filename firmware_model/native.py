"""The C firmware compiled for this machine, run in this process: a board like :class:`Board`.

The ATmega328P build's own sources (``avr/*.c``) with ``avr/native/native.c`` in place
of the part's UART, EEPROM and watchdog, compiled once by the system's C compiler into
a shared library that ctypes loads.  On the wire it is the model: the same frames byte
for byte, sequence numbers and the RAM figure included (the differential tests hold it
to that).  It exists for speed: a sweep spends a third of its time in the model's
superloop, and this one costs a few microseconds a tick.

Each board loads its own copy of the library, because a copy's static memory is the
part's RAM: two boards in one process must not share it, and the watchdog reset after
CFG_COMMIT must leave it as a reset does (a fresh copy), keeping only what the part
keeps in ``.noinit``.

| call                   | what it does                                             |
|------------------------|----------------------------------------------------------|
| :func:`library_path`   | builds the library if its sources changed; its path      |
| :func:`available`      | None when it builds here, else why not (one line)        |
| :class:`NativeBoard`   | a board on a port with its EEPROM in a flash file        |
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import _ctypes

from .errors import FirmwareError, FlashError
from .uart import Port

_SOURCES = Path(__file__).with_name("avr")
_FILES = ("board.c", "cfgimage.c", "flash.c", "frame.c", "kb.c", "learner.c")
#: -O2 as a host build is; the warnings left out are the part's 16-bit addresses held in
#: pointers and CRC complements compared across widths, both right on either machine.
_CFLAGS = ("-O2", "-std=c99", "-D_DEFAULT_SOURCE", "-DDJSM_NATIVE", "-Wall", "-Wextra", "-Werror",
           "-Wno-int-to-pointer-cast", "-Wno-sign-compare", "-shared", "-fPIC")
#: Where the library is built, beside the AVR build; DJSM_NATIVE_DIR moves it.
_BUILD_DIR = Path(os.environ.get("DJSM_NATIVE_DIR", Path(__file__).resolve().parent.parent / "build" / "native"))


class NativeBuildError(FirmwareError):
    """The C firmware cannot be built or loaded for this machine."""


def _source_files() -> list[Path]:
    return sorted([*_SOURCES.glob("*.[ch]"), *(_SOURCES / "native").rglob("*.[ch]")])


def _compiler() -> str:
    """The C compiler: $CC where set, else cc or gcc on PATH."""
    names = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"]
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    raise NativeBuildError(f"no C compiler ({' or '.join(names)}) found: the native firmware needs one "
                           "(Debian: apt-get install gcc libc6-dev); the model runs without it")


def library_path() -> Path:
    """The built library, compiled first when its sources or flags changed."""
    cc = _compiler()
    digest = hashlib.sha256(" ".join((cc, *_CFLAGS)).encode())
    for f in _source_files():
        digest.update(f.name.encode())
        digest.update(f.read_bytes())
    lib = _BUILD_DIR / f"libdjsm-{digest.hexdigest()[:16]}.so"
    if lib.exists():
        return lib
    try:
        _BUILD_DIR.mkdir(parents=True, exist_ok=True)
        with open(_BUILD_DIR / ".lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # the suite's workers may all ask at once
            if not lib.exists():
                tmp = lib.with_suffix(f".{os.getpid()}.tmp")
                cmd = [cc, *_CFLAGS, f"-I{_SOURCES / 'native'}", f"-I{_SOURCES}", "-o", str(tmp),
                       str(_SOURCES / "native" / "native.c")]
                done = subprocess.run(cmd, capture_output=True, text=True, check=False)
                if done.returncode != 0:
                    tmp.unlink(missing_ok=True)
                    raise NativeBuildError(f"the native firmware did not compile ({' '.join(cmd)}):\n"
                                           f"{done.stderr.strip()}")
                tmp.replace(lib)
    except OSError as exc:
        raise NativeBuildError(f"cannot build the native firmware in {_BUILD_DIR}: {exc}") from exc
    return lib


def available() -> str | None:
    """None when the native firmware builds and loads here, else the reason, one line."""
    try:
        _Copy(library_path()).close()
    except NativeBuildError as exc:
        return str(exc).splitlines()[0]
    return None


class _Copy:
    """One loaded copy of the library: one part's RAM."""

    def __init__(self, lib: Path) -> None:
        fd, name = tempfile.mkstemp(prefix="djsm-native-", suffix=".so")
        try:
            with os.fdopen(fd, "wb") as out:
                out.write(lib.read_bytes())
            self.dll = ctypes.CDLL(name)
        except OSError as exc:
            raise NativeBuildError(f"cannot load the native firmware {lib}: {exc}") from exc
        finally:
            os.unlink(name)  # the mapping outlives the name
        d = self.dll
        d.djsm_open.argtypes = [ctypes.c_char_p]
        d.djsm_feed.argtypes = [ctypes.c_char_p, ctypes.c_int]
        d.djsm_tx_len.restype = ctypes.c_uint32
        d.djsm_noinit_get.argtypes = [ctypes.c_char_p]
        d.djsm_noinit_set.argtypes = [ctypes.c_char_p]
        d.djsm_tx.restype = ctypes.c_void_p
        self.feed_max: int = d.djsm_feed_max()
        self.feed = d.djsm_feed
        self.tx: int = d.djsm_tx()  # the TX buffer's address: a copy's static memory

    def close(self) -> None:
        if self.dll is not None:
            self.dll.djsm_close()
            _ctypes.dlclose(self.dll._handle)
            self.dll = None  # type: ignore[assignment]


class NativeBoard:
    """The C firmware on ``port`` with its EEPROM in ``flash_path``; HELLO is sent at once.

    ``poll()`` runs the superloop until the port is drained, as :meth:`Board.poll`.
    ``flash.close()`` (the board itself) releases the file and the library's copy."""

    def __init__(self, port: Port, flash_path: str) -> None:
        self.port = port
        self.flash_path = flash_path
        self._lib = library_path()
        self.boots = 0
        self._copy = self._power_on(warm=None)
        self.flash = self

    def _power_on(self, warm: bytes | None) -> _Copy:
        """A fresh copy started cold, or warm with the .noinit bytes of the last one."""
        copy = _Copy(self._lib)
        flags = copy.dll.djsm_open(os.fsencode(self.flash_path))
        if flags < 0:
            copy.close()
            raise FlashError(f"cannot use the flash file {self.flash_path}: {os.strerror(-flags)}")
        if warm is not None:
            copy.dll.djsm_noinit_set(warm)
        copy.dll.djsm_start(int(warm is not None), 0 if warm is not None else flags)
        self.boots += 1
        self._copy = copy
        self._send()
        return copy

    def _send(self) -> None:
        dll = self._copy.dll
        n = dll.djsm_tx_len()
        if n:
            self.port.write(ctypes.string_at(self._copy.tx, n))
            dll.djsm_tx_clear()

    def poll(self) -> int:
        """Feed what the port has to the firmware; returns the bytes taken."""
        taken = 0
        port = self.port
        while True:
            copy = self._copy
            step = copy.feed_max
            data = port.read_some(step)
            if not data:
                return taken
            short = len(data) < step
            while data:
                got = copy.feed(data, len(data))
                if got >= 0:
                    # One call a tick in lockstep: what it took is all of it.
                    if got:
                        port.write(ctypes.string_at(copy.tx, got))
                    taken += len(data)
                    break
                if got < -1:
                    port.write(ctypes.string_at(copy.tx, -1 - got))
                n = copy.dll.djsm_taken()
                taken += n
                noinit = ctypes.create_string_buffer(copy.dll.djsm_noinit_size())
                copy.dll.djsm_noinit_get(noinit)
                copy.close()
                copy = self._power_on(warm=noinit.raw)
                data = data[n:]
            if short:
                return taken  # the line gave less than a call takes: it had no more just now

    def run(self, should_stop: Callable[[], bool] = lambda: False, idle_s: float = 0.05) -> None:
        """Serve the port until ``should_stop`` says so, sleeping on it when idle (as :meth:`Board.run`)."""
        port = self.port
        while not should_stop():
            if port.wait(idle_s):
                self.poll()

    def close(self) -> None:
        self._copy.close()
