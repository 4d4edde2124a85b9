"""How the built-in tracks are drawn; ``python -m sim.track_shapes`` rewrites their JSON.

The shipped files in ``sim/tracks/`` are what the sim loads; these builders only exist so
the files can be regenerated and checked (a test asserts they still agree).  The
never-tuned tracks of the results (``UNTUNED``) are drawn here too and shipped in
``docs/results/tracks/``, and the tracks to tune on (``TUNING``) in ``examples/tracks/``.
The three built-in tracks share the field (2.0 x 1.5 m) and electrical tape (0.02 m
wide).  Curves are sampled about every centimetre and coordinates rounded to 0.1 mm so
the JSON round-trips exactly.

The home pose is off the line, inside the loop, heading at 45 degrees towards it, as in
the paper ("the robot started moving out of the line, got into the line").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sim.polyline import ClosedPolyline
from sim.track import Track, track_json

FIELD = (0.0, 0.0, 2.0, 1.5)
LINE_WIDTH_M = 0.02
SAMPLE_M = 0.01
HOME_OFFSET_M = 0.20
HOME_ANGLE_RAD = math.radians(45.0)
_DECIMALS = 4


def _arc(cx: float, cy: float, r: float, a0: float, a1: float) -> list[tuple[float, float]]:
    """Points of an arc from angle a0 to a1, both ends included."""
    n = max(2, math.ceil(abs(a1 - a0) * r / SAMPLE_M))
    return [(cx + r * math.cos(a), cy + r * math.sin(a)) for a in np.linspace(a0, a1, n + 1)]


def _home(points: np.ndarray, s: float) -> tuple[float, float, float]:
    """A pose HOME_OFFSET_M to the left of the centreline at s, turned right towards it."""
    x, y, heading = ClosedPolyline(points).pose_at(s)
    left = heading + math.pi / 2
    return (
        round(x + HOME_OFFSET_M * math.cos(left), _DECIMALS),
        round(y + HOME_OFFSET_M * math.sin(left), _DECIMALS),
        round(heading - HOME_ANGLE_RAD, 6),
    )


def _track(name: str, raw: list[tuple[float, float]], home_s: float) -> Track:
    points = np.round(np.array(raw, dtype=np.float64), _DECIMALS)
    return Track(name, LINE_WIDTH_M, points, FIELD, _home(points, home_s))


def oval() -> Track:
    """A stadium: two 0.8 m straights and two 0.4 m radius half circles, counter-clockwise."""
    cx, cy, half, r = 1.0, 0.75, 0.4, 0.4
    raw = [(cx, cy - r)]
    raw += _arc(cx + half, cy, r, -math.pi / 2, math.pi / 2)
    raw += _arc(cx - half, cy, r, math.pi / 2, 3 * math.pi / 2)
    # s = 0 in the middle of the bottom straight; home 0.2 m above that straight.
    return _track("oval", raw, home_s=-0.2)


def corners() -> Track:
    """A rectangle with a notch bitten out of its top: six left and two right 90° corners."""
    raw = [
        (1.00, 0.35),
        (1.65, 0.35),
        (1.65, 1.10),
        (1.20, 1.10),
        (1.20, 0.80),
        (0.80, 0.80),
        (0.80, 1.10),
        (0.35, 1.10),
        (0.35, 0.35),
    ]
    return _track("corners", raw, home_s=-0.3)


def sbend() -> Track:
    """A peanut r = R (1 + e cos 2φ): the waists bend right between left-bending lobes."""
    cx, cy, radius, e = 1.0, 0.75, 0.5, 0.4
    phi = np.linspace(-math.pi / 2, 3 * math.pi / 2, 20001)
    r = radius * (1.0 + e * np.cos(2.0 * phi))
    xy = np.column_stack((cx + r * np.cos(phi), cy + r * np.sin(phi)))
    # Resample the dense curve at equal arc length so every segment is about SAMPLE_M.
    step = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(step)))
    n = math.ceil(s[-1] / SAMPLE_M)
    targets = np.linspace(0.0, s[-1], n, endpoint=False)
    raw = list(zip(np.interp(targets, s, xy[:, 0]), np.interp(targets, s, xy[:, 1]), strict=True))
    # Home inside the right lobe, 0.2 m in from its tip (a quarter of the way round).
    return _track("sbend", raw, home_s=s[-1] / 4)


def zigzag(turn_deg: float, width_m: float, segments: int = 8) -> Track:
    """A rectangle whose top is a zigzag: sharp corners of ``turn_deg`` to the left and
    to the right in turn, tape ``width_m`` wide, counter-clockwise.

    The zigzag's first leg climbs to the west by half the turn and each corner turns it
    by the whole turn, left and right in turn, so the corners where it meets the sides
    turn by 90 degrees less half the turn; the two bottom corners are 90 degrees."""
    half = math.radians(turn_deg) / 2
    x0, x1, y_bottom, y_top = 0.35, 1.65, 0.35, 1.05
    run = (x1 - x0) / segments
    rise = run * math.tan(half)
    raw = [(1.0, y_bottom), (x1, y_bottom)]
    raw += [(x1 - i * run, y_top + (rise if i % 2 else 0.0)) for i in range(segments + 1)]
    raw += [(x0, y_bottom)]
    points = np.round(np.array(raw, dtype=np.float64), _DECIMALS)
    name = f"zigzag{turn_deg:g}_w{width_m * 1000:g}mm"
    return Track(name, width_m, points, FIELD, _home(points, -0.3))


#: Tracks no variant or setting was ever tuned on (docs/results.md's generalisation check):
#: sharp corners of 45, 60 and 90 degrees turning both ways, tape 15 to 25 mm wide.
UNTUNED: dict[str, Callable[[], Track]] = {
    "zigzag45_w15mm": lambda: zigzag(45, 0.015),
    "zigzag60_w25mm": lambda: zigzag(60, 0.025),
    "zigzag90_w20mm": lambda: zigzag(90, 0.020),
}

#: Tracks to tune on, so that the set above stays blind: sharp corners too, of other
#: angles and widths (examples/tracks/).  A variant chosen on the built-in tracks alone
#: gained there and lost on the zigzags above (docs/djsm.md, *What `fleeting` does*).
#: The third has a narrow line: no track to tune on had one when the set above turned
#: ``passed`` down on its 15 mm line (*Why `memory_v14` is bad on a narrow line*).
TUNING: dict[str, Callable[[], Track]] = {
    "zigzag30_w22mm": lambda: zigzag(30, 0.022),
    "zigzag75_w18mm": lambda: zigzag(75, 0.018),
    "zigzag50_w16mm": lambda: zigzag(50, 0.016),
}


def write_untuned_tracks(directory: Path) -> list[Path]:
    """Write the never-tuned tracks' JSON into directory; returns the paths written."""
    return _write(UNTUNED, directory)


def write_tuning_tracks(directory: Path) -> list[Path]:
    """Write the tracks to tune on's JSON into directory; returns the paths written."""
    return _write(TUNING, directory)


# Keyed in the order of BUILTIN_TRACKS (a test holds the two together).
BUILDERS: dict[str, Callable[[], Track]] = {"oval": oval, "corners": corners, "sbend": sbend}


def write_builtin_tracks(directory: Path) -> list[Path]:
    """Write every built-in track's JSON into directory; returns the paths written."""
    return _write(BUILDERS, directory)


def _write(builders: dict[str, Callable[[], Track]], directory: Path) -> list[Path]:
    written = []
    for name, build in builders.items():
        path = directory / f"{name}.json"
        path.write_text(track_json(build()), encoding="utf-8")
        written.append(path)
    return written


if __name__ == "__main__":
    import sys

    # `python -m sim.track_shapes` rewrites the built-in tracks; `... --untuned DIR`
    # writes the never-tuned set into DIR (docs/results/tracks), `... --tuning DIR` the
    # tracks to tune on (examples/tracks).
    sets = {"--untuned": write_untuned_tracks, "--tuning": write_tuning_tracks}
    if len(sys.argv) == 3 and sys.argv[1] in sets:
        paths = sets[sys.argv[1]](Path(sys.argv[2]))
    elif len(sys.argv) == 1:
        paths = write_builtin_tracks(Path(__file__).with_name("tracks"))
    else:
        sys.exit("usage: python -m sim.track_shapes [--untuned DIR | --tuning DIR]")
    for written_path in paths:
        print(written_path.name)
