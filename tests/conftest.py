"""Shared fixtures: every test is checked for leaked child processes and ptys, and the
suites that talk to a firmware process run against every backend of it.

A backend is how the firmware runs as its own process on a serial device: ``model``
(``python -m firmware_model``), ``avr`` (the C firmware for the ATmega328P in
simavr, :mod:`host.runtime.avr`) or ``native`` (the same C firmware compiled for this
machine, ``python -m firmware_model --native``).  Tests that take ``firmware_command`` run once per backend,
one contract over every implementation; the AVR runs are left out, with one line
at the end saying why and how to get them, where its toolchain is missing.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from paths import REPO

from host.errors import FirmwareProcessError
from host.lab.store import RunStore
from host.runtime import avr
from host.runtime.firmware_process import Command, model_command, native_unavailable

BACKENDS = ("model", "avr", "native")
_avr_state: dict[str, str | None] = {}


def avr_unavailable() -> str | None:
    """Why the AVR backend cannot run here (None: it is built and ready), checked once.
    Only a missing toolchain is a reason: a build that fails is a failure of every AVR
    test (:func:`avr_built`), or a C error would pass as a skip."""
    if "why" not in _avr_state:
        missing = avr.toolchain_missing()
        _avr_state["why"] = f"AVR firmware tests skipped: {missing} not installed; {avr.INSTALL_HINT}" if missing else None
        if not missing:
            try:
                avr.build()
                _avr_state["broken"] = None
            except FirmwareProcessError as exc:
                _avr_state["broken"] = f"the AVR firmware does not build: {exc}"
    return _avr_state["why"]


def _needs_avr(item: pytest.Item) -> bool:
    callspec = getattr(item, "callspec", None)
    backend = callspec.params.get("backend") if callspec is not None else None
    return backend == "avr" or "avr_built" in getattr(item, "fixturenames", ())


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Without the AVR toolchain its tests are left out and said so once (not one skip
    line per test): nothing is installed by the tests.

    The order of files is pytest-xdist's: under ``--dist loadfile`` it hands out the
    files with the most tests first (its ``--loadscope-reorder`` default).  The long
    files first instead (``--no-loadscope-reorder`` after sorting them so) made
    ``make test`` slower, 256 s against 224 s on 2 cores: two tests that each drive
    several processes then run side by side and the cores are oversubscribed."""
    missing = avr.toolchain_missing()
    if not missing:
        return
    left_out = [item for item in items if _needs_avr(item)]
    if left_out:
        config.hook.pytest_deselected(items=left_out)
        items[:] = [item for item in items if not _needs_avr(item)]
        config.stash[_AVR_LEFT_OUT] = len(left_out)
        workeroutput = getattr(config, "workeroutput", None)
        if workeroutput is not None:  # a pytest-xdist worker: its controller says it
            workeroutput["avr_left_out"] = len(left_out)


_AVR_LEFT_OUT = pytest.StashKey[int]()


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: object, error: object) -> None:
    """pytest-xdist: a worker that left AVR tests out tells the controller how many.
    Every worker collects every test, so the count is the same from each."""
    count = getattr(node, "workeroutput", {}).get("avr_left_out", 0)
    config = getattr(node, "config")
    config.stash[_AVR_LEFT_OUT] = max(count, config.stash.get(_AVR_LEFT_OUT, 0))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, exitstatus: int,
                            config: pytest.Config) -> None:
    if getattr(config, "workeroutput", None) is not None:
        return
    count = config.stash.get(_AVR_LEFT_OUT, 0)
    if count:
        terminalreporter.write_line(f"{count} AVR firmware tests skipped: {avr.toolchain_missing()} not "
                                    f"installed; {avr.INSTALL_HINT}")


@pytest.fixture(scope="session")
def avr_built() -> None:
    """The AVR firmware and its simavr host program, built by `make firmware` once."""
    why = avr_unavailable()
    if why:
        pytest.skip(why)
    broken = _avr_state.get("broken")
    if broken:
        pytest.fail(broken)


@pytest.fixture(scope="session")
def native_built() -> None:
    """The C firmware compiled for this machine (built on first use); skipped without a C compiler."""
    why = native_unavailable()
    if why is not None:
        if "no C compiler" in why:
            pytest.skip(f"native firmware tests skipped: {why}")
        pytest.fail(why)


@pytest.fixture(scope="session")
def page_store() -> RunStore:
    """The runs of docs/results.md (``docs/results/runs.jsonl``), read once per test
    process: the file is tens of megabytes of JSON, seconds to parse.  Tests only read it."""
    return RunStore(REPO / "docs" / "results" / "runs.jsonl")


def native_command(device: str, flash: str) -> list[str]:
    """``python -m firmware_model --native`` on ``device`` with ``flash``."""
    return [*model_command(device, flash), "--native"]


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    if request.param == "avr":
        request.getfixturevalue("avr_built")
    if request.param == "native":
        request.getfixturevalue("native_built")
    return str(request.param)


@pytest.fixture
def firmware_command(backend: str) -> Command | None:
    """What FirmwareProcess starts for this backend (None: the model, its default)."""
    return {"avr": avr.command, "native": native_command}.get(backend)


def _children() -> set[int]:
    pid = os.getpid()
    kids: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            kids.update(int(p) for p in (task / "children").read_text().split())
        except OSError:
            pass
    alive = set()
    for k in kids:
        try:
            state = Path(f"/proc/{k}/stat").read_text().split(") ", 1)[1][0]
        except (OSError, IndexError):
            continue
        if state != "Z":
            alive.add(k)
    return alive


def _pty_fds() -> set[int]:
    fds = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("/dev/pts/") or target == "/dev/ptmx":
            fds.add(int(fd))
    return fds


@pytest.fixture(autouse=True)
def no_leaks() -> Iterator[None]:
    """Fail a test that leaves a firmware process running or a pty open."""
    kids, ptys = _children(), _pty_fds()
    yield
    leaked_kids = _children() - kids
    leaked_ptys = _pty_fds() - ptys
    for k in leaked_kids:  # clean up so one leak does not fail every later test
        try:
            os.kill(k, 9)
        except OSError:
            pass
    assert not leaked_kids, f"test left child processes running: {sorted(leaked_kids)}"
    assert not leaked_ptys, f"test left pty descriptors open: {sorted(leaked_ptys)}"


@pytest.fixture
def flash_path(tmp_path: Path) -> Path:
    return tmp_path / "robot.flash"
