"""Where the firmware runs: its own process on a fresh pty, or this process in memory.

Both give a :class:`~host.runtime.link.Link` that has already seen the firmware's HELLO.
The subprocess is ``python -m firmware_model --port <pty> --flash <file>``, exactly
as a user would start it, or any other firmware that takes a port and a flash file
(``command``: the C firmware in simavr, :mod:`host.runtime.avr`); the in-process board goes
through ``firmware_model.boot``, the package's one public entry point, on an
in-memory port.  :func:`firmware_link` picks one of them, or a user's device, by name.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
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
    spin = [] if spin_us is None else ["--spin-us", str(spin_us)]
    return [python, "-m", "firmware_model", "--port", device, "--flash", flash, *spin]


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
        deadline = time.monotonic() + BOOT_TIMEOUT_S
        while self.hello is None:
            msg = self.link.wait_for(lambda m: isinstance(m, Hello), 0.2)
            if isinstance(msg, Hello):
                self.hello = msg
            elif self.proc.poll() is not None:
                err = self.proc.stderr.read().decode(errors="replace").strip() if self.proc.stderr else ""
                self.stop()
                raise FirmwareProcessError(f"the firmware process exited at boot: {err or 'no message'}")
            elif time.monotonic() > deadline:
                self.stop()
                raise FirmwareProcessError(f"the firmware sent no HELLO within {BOOT_TIMEOUT_S:g} s")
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

    def terminate(self) -> None:
        """Ask the process to stop (SIGTERM), not waiting for it: :meth:`stop` then waits.
        Stopping several, all are asked first, so that they wind down side by side."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()

    def stop(self) -> int | None:
        """Stop the process (SIGTERM, then SIGKILL) and close the pty; return its exit code."""
        code = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.terminate()
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(5)
            code = self.proc.returncode
            if self.proc.stderr:
                self.proc.stderr.close()
            self.proc = None
        if self.pty is not None:
            self.pty.close()
            self.pty = None
        return code

    def __enter__(self) -> Link:
        return self.start()

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


class InProcessFirmware:
    """The firmware model in this process, pumped by the link between its reads."""

    def __init__(self, flash_path: str | Path, attach: Callable[[Link], None] | None = None) -> None:
        host_end, board_end = memory_pair()
        self.board = firmware_model.boot(board_end, str(flash_path))
        self.link = Link(host_end, pump=self.board.poll)
        if attach is not None:
            attach(self.link)
        self.hello = wait_hello(self.link, 1.0)

    def __enter__(self) -> Link:
        return self.link

    def __exit__(self, *exc: object) -> None:
        self.board.flash.close()


#: Where a run's firmware can be started here: the model as its own process, the model
#: in this process, the C firmware for the ATmega328P in simavr as its own process.
STARTED_HERE = ("subprocess", "inprocess", "avr")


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
        elif where == "inprocess":
            with InProcessFirmware(flash_path, attach=attach) as link:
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
