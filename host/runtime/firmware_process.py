"""Where the firmware runs: its own process on a fresh pty, or this process in memory.

Both give a :class:`~host.runtime.link.Link` that has already seen the firmware's HELLO.
The subprocess is ``python -m firmware_model --port <pty> --flash <file>``, exactly
as a user would start it, or any other firmware that takes a port and a flash file
(``command``: the C firmware in simavr, :mod:`host.runtime.avr`); the in-process board goes
through ``firmware_model.boot``, the package's one public entry point, on an
in-memory port: the model, or (``native``) the C firmware compiled for this machine.
:func:`firmware_link` picks one of them, or a user's device, by name.
"""

from __future__ import annotations

import functools
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

import firmware_model
from protocol import Hello, HelloReq

from host.errors import FirmwareProcessError
from host.runtime import avr
from host.runtime.link import Link
from host.runtime.transports import open_port
from host.runtime.transports.memory import memory_pair
from host.runtime.transports.pty import PtyPort

BOOT_TIMEOUT_S = 20.0

#: The signal that pulls the firmware model's reset pin (``python -m firmware_model``).
RESET_SIGNAL = signal.SIGUSR1

#: The command line of a firmware process: (serial device, flash file) -> argv.
Command = Callable[[str, str], list[str]]


def model_command(device: str, flash: str, python: str = sys.executable, spin_us: int | None = None) -> list[str]:
    """``python -m firmware_model``: the firmware model as its own process (``spin_us``:
    its ``--spin-us``, None for its default)."""
    return rack_command([(device, flash)], python, spin_us)


def rack_command(boards: Sequence[tuple[str, str]], python: str = sys.executable,
                 spin_us: int | None = None) -> list[str]:
    """``python -m firmware_model`` serving each (serial device, flash file) of ``boards``."""
    spin = [] if spin_us is None else ["--spin-us", str(spin_us)]
    pairs = [arg for device, flash in boards for arg in ("--port", device, "--flash", flash)]
    return [python, "-m", "firmware_model", *pairs, *spin]


def wait_hello(link: Link, timeout: float) -> Hello:
    msg = link.wait_for(lambda m: isinstance(m, Hello), timeout)
    if msg is None:
        raise FirmwareProcessError(f"the firmware sent no HELLO within {timeout:g} s of starting")
    assert isinstance(msg, Hello)
    return msg


class FirmwareProcess:
    """A firmware as a separate process on the slave side of a new pty: the model, or
    whatever ``command`` starts on that device and flash file.

    :meth:`start` is :meth:`spawn` and :meth:`boot` in one; apart, the process can be
    started early and its boot waited for when it is needed (its Python imports then
    run while the host does something else).  ``spin_s`` is the host pty's spin
    (:class:`~host.runtime.transports.pty.PtyPort`; None: the module's default), and
    ``spin_us`` the model's (its ``--spin-us``; None: its default)."""

    def __init__(self, flash_path: str | Path, python: str = sys.executable,
                 attach: Callable[[Link], None] | None = None, command: Command | None = None,
                 spin_s: float | None = None, spin_us: int | None = None) -> None:
        self.flash_path = str(flash_path)
        self.attach = attach
        self.python = python
        self.command = command
        self.spin_s = spin_s
        self.spin_us = spin_us
        self.pty: PtyPort | None = None
        self.proc: subprocess.Popen[bytes] | None = None
        self.link: Link | None = None
        self.hello: Hello | None = None

    def pty_device(self) -> str:
        """The slave side of this process's pty (made on first use)."""
        if self.pty is None:
            self.pty = PtyPort(self.spin_s)
        return self.pty.device

    def start(self) -> Link:
        """Start the process and wait for its HELLO: the link, which has seen it."""
        self.spawn()
        return self.boot()

    def spawn(self) -> None:
        """Start the process, not waiting for anything."""
        device = self.pty_device()
        try:
            if self.command is not None:
                cmd = self.command(device, self.flash_path)
            else:
                cmd = model_command(device, self.flash_path, self.python, self.spin_us)
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE)
        except (OSError, FirmwareProcessError) as exc:
            self.stop()
            if isinstance(exc, FirmwareProcessError):
                raise
            raise FirmwareProcessError(f"cannot start the firmware process: {exc}") from exc

    def boot(self) -> Link:
        """Wait for the HELLO of the boot under way: a new link, which has seen it (its
        counters start there) and which ``attach`` saw before that frame."""
        assert self.pty is not None and self.proc is not None, "spawn() first"
        self.link = Link(self.pty)
        if self.attach is not None:
            self.attach(self.link)
        self.hello = None
        try:
            self.hello = await_boot(self.link, self.proc)
        except FirmwareProcessError:
            self.stop()
            raise
        return self.link

    def reset(self) -> Link:
        """Pull the reset pin of a model that has booted (its HELLO seen): it boots again
        from what its flash file holds now.  The link of the new boot, as :meth:`boot`.

        Only the firmware model has the pin; another ``command`` is refused."""
        if self.command is not None:
            raise FirmwareProcessError("only the firmware model has a reset pin (SIGUSR1)")
        if self.proc is None or self.hello is None:
            raise FirmwareProcessError("reset before the firmware had booted")
        self.proc.send_signal(RESET_SIGNAL)
        return self.boot()

    def stop(self) -> int | None:
        """Stop the process (SIGTERM, then SIGKILL) and close the pty; return its exit code."""
        code = None
        if self.proc is not None:
            code = stop_process(self.proc)
            self.proc = None
        if self.pty is not None:
            self.pty.close()
            self.pty = None
        return code

    def __enter__(self) -> Link:
        return self.start()

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


def await_boot(link: Link, proc: subprocess.Popen[bytes]) -> Hello:
    """The HELLO of the boot under way on ``link``; FirmwareProcessError, with what the
    process said, when it exits first or stays silent for BOOT_TIMEOUT_S."""
    deadline = time.monotonic() + BOOT_TIMEOUT_S
    while True:
        msg = link.wait_for(lambda m: isinstance(m, Hello), 0.2)
        if isinstance(msg, Hello):
            return msg
        if proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace").strip() if proc.stderr else ""
            raise FirmwareProcessError(f"the firmware process exited at boot: {err or 'no message'}")
        if time.monotonic() > deadline:
            raise FirmwareProcessError(f"the firmware sent no HELLO within {BOOT_TIMEOUT_S:g} s")


def stop_process(proc: subprocess.Popen[bytes]) -> int:
    """Stop ``proc`` (SIGTERM, then SIGKILL) and return its exit code."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    if proc.stderr:
        proc.stderr.close()
    return proc.returncode


class FirmwareRack:
    """Several boards of the firmware model in one command (``python -m firmware_model``
    with a ``--port``/``--flash`` pair per board), each on a pty of its own.

    The model forks a process per board once its imports are done, so the boards
    cost one Python start-up between them, not one each, and still compute side by
    side; its first process passes each signal on to the others, so one reset pin
    pulled resets them all.  :meth:`spawn` starts it, :meth:`boot` waits for every
    board's HELLO, :meth:`reset` boots every board again from its flash file.  The
    pty ends do not spin unless ``spin_s``/``spin_us`` say so: the boards of a rack
    share the cores with the host that drives them."""

    def __init__(self, flash_paths: Sequence[str | Path], python: str = sys.executable,
                 spin_s: float = 0.0, spin_us: int | None = 0) -> None:
        self.flash_paths = [str(p) for p in flash_paths]
        self.python = python
        self.spin_s = spin_s
        self.spin_us = spin_us
        self.ptys: list[PtyPort] = []
        self.proc: subprocess.Popen[bytes] | None = None
        self.links: list[Link] = []
        self.hellos: list[Hello] = []

    def spawn(self) -> None:
        """Start the rack, not waiting for anything."""
        try:
            self.ptys = [PtyPort(self.spin_s) for _ in self.flash_paths]
            boards = [(pty.device, flash) for pty, flash in zip(self.ptys, self.flash_paths)]
            self.proc = subprocess.Popen(rack_command(boards, self.python, self.spin_us),
                                         stdin=subprocess.DEVNULL, stderr=subprocess.PIPE)
        except OSError as exc:
            self.stop()
            raise FirmwareProcessError(f"cannot start the firmware rack: {exc}") from exc

    def boot(self) -> list[Link]:
        """Wait for the HELLO of every board's boot under way: a new link per board, in
        the order of ``flash_paths``, each having seen its HELLO."""
        assert self.proc is not None, "spawn() first"
        self.links = [Link(pty) for pty in self.ptys]
        self.hellos = []
        try:
            self.hellos = [await_boot(link, self.proc) for link in self.links]
        except FirmwareProcessError:
            self.stop()
            raise
        return self.links

    def reset(self) -> list[Link]:
        """Pull the reset pin of every board (all booted): each boots again from what its
        flash file holds now.  The links of the new boots, as :meth:`boot`."""
        if self.proc is None or len(self.hellos) != len(self.flash_paths):
            raise FirmwareProcessError("reset before every board of the rack had booted")
        self.proc.send_signal(RESET_SIGNAL)
        return self.boot()

    def stop(self) -> int | None:
        """Stop every board (SIGTERM, then SIGKILL) and close the ptys; the rack's exit code."""
        code = None
        if self.proc is not None:
            code = stop_process(self.proc)
            self.proc = None
        for pty in self.ptys:
            pty.close()
        self.ptys = []
        return code

    def __enter__(self) -> "FirmwareRack":
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


class InProcessFirmware:
    """The firmware in this process, pumped by the link between its reads: the model,
    or with ``native`` the C firmware compiled for this machine."""

    def __init__(self, flash_path: str | Path, attach: Callable[[Link], None] | None = None,
                 native: bool = False) -> None:
        host_end, board_end = memory_pair()
        try:
            self.board = firmware_model.boot(board_end, str(flash_path), native=native)
        except firmware_model.NativeBuildError as exc:
            raise FirmwareProcessError(str(exc)) from exc
        self.link = Link(host_end, pump=self.board.poll)
        if attach is not None:
            attach(self.link)
        self.hello = wait_hello(self.link, 1.0)

    def __enter__(self) -> Link:
        return self.link

    def __exit__(self, *exc: object) -> None:
        self.board.flash.close()


#: Where a run's firmware can be started here: the model as its own process, the model
#: in this process, the C firmware for the ATmega328P in simavr as its own process, the
#: same C firmware compiled for this machine in this process.
STARTED_HERE = ("subprocess", "inprocess", "avr", "native")
#: Of those, the ones that run in this process (pumped, on an in-memory port).
IN_PROCESS = ("inprocess", "native")


#: What ``--firmware`` of a sweep takes: the firmware its runs put in their process.
FIRMWARE_CHOICES = ("auto", "native", "model")


@functools.cache
def native_unavailable() -> str | None:
    """None when the C firmware builds and loads for this machine, else why not (once a process)."""
    return firmware_model.native_available()


def in_process_where(firmware: str = "auto") -> str:
    """The ``where`` of a run whose firmware is in this process: ``native`` (the C firmware
    compiled here) or ``inprocess`` (the model).  ``auto`` takes the C one where it builds:
    the same frames, byte for byte, in about 70% of the time."""
    if firmware not in FIRMWARE_CHOICES:
        raise FirmwareProcessError(f"firmware {firmware!r}: give one of {', '.join(FIRMWARE_CHOICES)}")
    if firmware == "model":
        return "inprocess"
    why = native_unavailable()
    if why is None:
        return "native"
    if firmware == "native":
        raise FirmwareProcessError(f"the native firmware cannot run here: {why}")
    return "inprocess"


@contextmanager
def firmware_link(where: str, flash: str | None = None,
                  attach: Callable[[Link], None] | None = None,
                  avr_stats: str | None = None) -> Iterator[Link]:
    """``subprocess`` (the model as its own process on a new pty), ``inprocess``,
    ``avr`` (the C firmware in simavr on a new pty), or a device/URL.

    ``attach`` sees the link before its first frame (observers such as a log);
    ``avr_stats`` is where the AVR's host program writes its cycle figures."""
    with tempfile.TemporaryDirectory(prefix="djsm-") as tmp:
        flash_path = flash or str(Path(tmp) / "robot.flash")
        if where in ("subprocess", "avr"):
            command = (lambda device, path: avr.command(device, path, stats=avr_stats)) if where == "avr" else None
            with FirmwareProcess(flash_path, attach=attach, command=command) as link:
                yield link
        elif where in IN_PROCESS:
            with InProcessFirmware(flash_path, attach=attach, native=where == "native") as link:
                yield link
        else:
            # Short reads, so that a resend on a lossy line waits its own timeout, not the port's.
            port = open_port(where, timeout=0.005)
            try:
                link = Link(port)
                if attach is not None:
                    attach(link)
                link.ask(HelloReq(), Hello)
                yield link
            finally:
                port.close()
