"""Shared fixtures: every test is checked for leaked child processes and ptys."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest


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
