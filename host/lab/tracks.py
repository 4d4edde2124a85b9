"""Where a run's track comes from: a built-in name, or a track file by its path.

A relative path is taken from the current directory and, failing that, from the
project's folder, where the track files of docs/results.md are: ``djsm results``, and
a Dask worker making its runs, find them whatever directory they run in, while the
run specs keep the short relative path that the run store knows them by.
"""

from __future__ import annotations

from pathlib import Path

from sim import BUILTIN_TRACKS, SimError, Track, load_track

from host.errors import UsageError

#: The project's folder (the checkout the project is installed from).
PROJECT_DIR = Path(__file__).resolve().parents[2]


def find_track(name: str) -> Track:
    """The track ``name`` names (UsageError saying where it was looked for)."""
    path = Path(name)
    if name not in BUILTIN_TRACKS and not path.is_absolute() and not path.is_file():
        in_project = PROJECT_DIR / path
        if not in_project.is_file():
            raise UsageError(f"no built-in track or track file {name!r} (a relative path is looked for "
                             f"in the current directory, then in {PROJECT_DIR}); built-in tracks are "
                             f"{', '.join(BUILTIN_TRACKS)}")
        name = str(in_project)
    try:
        return load_track(name)
    except SimError as exc:
        raise UsageError(str(exc)) from exc
