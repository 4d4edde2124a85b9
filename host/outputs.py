"""The files and folders a ``djsm`` command writes, checked before it does any work.

A command declares each option that names something it writes with
``action=OutputPath`` (and the ``kind`` of output); :func:`check_outputs`, which
``host.cli`` calls between parsing and the command, checks every one the user gave.
So a run that would end by failing to write its ``--json`` fails at once instead,
before it trains for a minute, and nothing is created or truncated by the check.
"""

from __future__ import annotations

import argparse
import enum
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from host.errors import UsageError

#: Where the parsed arguments keep the outputs given: {dest: (option, value, kind)}.
_GIVEN = "_outputs_given"


class Out(enum.Enum):
    """What an output option names."""

    FILE = "file"  #: a file, in a folder that exists
    FILE_IN_NEW_DIRS = "file_in_new_dirs"  #: a file; missing folders on the way are made
    DIR = "dir"  #: a folder, made when missing, inside a folder that exists
    EXISTING = "existing"  #: a file that exists and is rewritten (a README block)


class OutputPath(argparse.Action):
    """``store`` for an option that names an output; records it for :func:`check_outputs`."""

    def __init__(self, option_strings: Sequence[str], dest: str, kind: Out = Out.FILE, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.kind = kind

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[Any] | None, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        # A fresh dict each time: a subcommand's namespace is copied into its parent's.
        given = dict(getattr(namespace, _GIVEN, None) or {})
        given[self.dest] = (option_string or self.dest, str(values), self.kind)
        setattr(namespace, _GIVEN, given)


def check_output(path: str | Path, option: str, kind: Out = Out.FILE) -> Path:
    """UsageError unless ``path`` can be written as ``kind``; creates and changes nothing."""
    p = Path(path)
    named = f"{option} {path}"
    if str(path) == "":
        raise UsageError(f"{option}: give a file name")
    if kind is Out.EXISTING:
        if not p.is_file():
            raise UsageError(f"{named}: no such file; it must exist (the command rewrites a block of it)")
        if not os.access(p, os.W_OK):
            raise UsageError(f"{named}: the file cannot be written (permission denied)")
        return p
    if kind is Out.DIR:
        if p.exists() and not p.is_dir():
            raise UsageError(f"{named}: is a file; name a folder (it is made when missing)")
        if p.is_dir():
            _writable_dir(p, named)
            return p
    elif p.is_dir():
        raise UsageError(f"{named}: is a folder; name a file")
    elif p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{named}: the file cannot be written (permission denied)")
    parent = p.parent
    if kind is Out.FILE_IN_NEW_DIRS:
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if parent.exists() and not parent.is_dir():
            raise UsageError(f"{named}: {parent} is a file, so no folder can be made there")
    elif not parent.exists():
        raise UsageError(f"{named}: the folder {parent} does not exist; name a file in an existing folder")
    _writable_dir(parent, named)
    return p


def _writable_dir(folder: Path, named: str) -> None:
    if not folder.is_dir():
        raise UsageError(f"{named}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{named}: the folder {folder} cannot be written (permission denied)")


def check_outputs(args: argparse.Namespace) -> None:
    """Check every output option given on the command line, and that no two name one file."""
    seen: dict[str, str] = {}
    for option, value, kind in (getattr(args, _GIVEN, None) or {}).values():
        path = check_output(value, option, kind)
        key = os.path.realpath(path)
        if key in seen:
            raise UsageError(f"{seen[key]} and {option} both name {value}; give each output its own file")
        seen[key] = option


def write_text_whole(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (UsageError naming the file).

    It goes to a temporary file beside ``path`` that then replaces it, so a full disk
    or a kill half-way leaves the earlier file as it was, not a truncated one."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise UsageError(f"cannot write {target}: {exc.strerror or exc}") from exc
