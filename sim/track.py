"""The track: a black line (closed centreline and width) on a walled field, and a home pose.

Tracks come from JSON files in the format of DESIGN section 6; the built-in ones live in
``sim/tracks/`` and double as examples of that format.
"""

from __future__ import annotations

import functools
import json
from dataclasses import InitVar, dataclass
from dataclasses import field as dc_field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sim.errors import TrackError
from sim.polyline import ClosedPolyline
from sim.track_schema import (
    check_field,
    check_home,
    check_keys,
    check_layout,
    check_line_width,
    check_name,
    check_points,
)

BUILTIN_TRACKS: tuple[str, ...] = ("oval", "corners", "sbend")
DEFAULT_TRACK = "oval"

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Track:
    """A validated track; construction checks every value as a track file would be checked.

    ``points`` is the closed centreline in metres, first point not repeated at the end,
    read-only.  Arc length s runs from points[0] in the order of the points.
    """

    name: str
    line_width_m: float
    points: np.ndarray = dc_field(repr=False)
    field: tuple[float, float, float, float]
    home: tuple[float, float, float]
    # Where the values came from, for error messages only (e.g. the file path).
    source: InitVar[str | None] = None
    _line: ClosedPolyline = dc_field(init=False, repr=False, compare=False)
    _key: tuple[Any, ...] = dc_field(init=False, repr=False, compare=False)

    def __post_init__(self, source: str | None) -> None:
        source = source or f"track {self.name!r}"
        name = check_name(self.name, source)
        width = check_line_width(self.line_width_m, source)
        points = check_points(self.points, source)
        area = check_field(self.field, source)
        home = check_home(self.home, source)
        check_layout(points, area, home, source)
        # Frozen: the normalised values are written once, here, and never again.
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "line_width_m", width)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "field", area)
        object.__setattr__(self, "home", home)
        object.__setattr__(self, "_line", ClosedPolyline(points))
        object.__setattr__(self, "_key", (name, width, points.tobytes(), area, home))

    # numpy arrays have no truth value, so the generated __eq__/__hash__ cannot be used;
    # hashing by value lets per-track caches (the sensor raster) key on the track.
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Track):
            return NotImplemented
        return self._key == other._key

    def __hash__(self) -> int:
        return hash(self._key)

    @property
    def length(self) -> float:
        """Length of the closed centreline in metres."""
        return self._line.length

    @property
    def segment_count(self) -> int:
        return self._line.count

    def project(self, x: float, y: float, hint: int | None = None) -> tuple[float, float, int]:
        """Nearest centreline point to (x, y): (s in [0, length), distance m, segment index).

        With ``hint`` (a segment index from a previous call) only segments near it are
        searched, walking along the line while that gets nearer: constant work per call
        for a moving robot, but a local answer.  Without it every segment is searched.
        """
        return self._line.project(x, y, hint)

    def pose_at(self, s: float) -> Pose:
        """(x, y, heading_rad) of the centreline at arc length s (modulo the length)."""
        return self._line.pose_at(s)

    def to_dict(self) -> dict[str, Any]:
        """The track in the JSON layout of DESIGN section 6 (plain Python values)."""
        return {
            "name": self.name,
            "line_width_m": self.line_width_m,
            "points": self.points.tolist(),
            "field": list(self.field),
            "home": list(self.home),
        }

    @classmethod
    def from_dict(cls, data: object, source: str = "track") -> Track:
        """A track from the object of a track file; errors name ``source``."""
        values = check_keys(data, source)
        return cls(
            name=values["name"],  # type: ignore[arg-type]
            line_width_m=values["line_width_m"],  # type: ignore[arg-type]
            points=values["points"],  # type: ignore[arg-type]
            field=values["field"],  # type: ignore[arg-type]
            home=values["home"],  # type: ignore[arg-type]
            source=source,
        )


def track_json(track: Track) -> str:
    """The track as JSON text, one point per line so a file stays readable and diffable."""
    head = {key: value for key, value in track.to_dict().items() if key != "points"}
    lines = ["{"]
    for key in ("name", "line_width_m", "field", "home"):
        lines.append(f"  {json.dumps(key)}: {json.dumps(head[key])},")
    lines.append('  "points": [')
    rows = [f"    {json.dumps(point)}" for point in track.points.tolist()]
    lines.append(",\n".join(rows))
    lines.append("  ]")
    lines.append("}")
    return "\n".join(lines) + "\n"


def parse_track(text: str, source: str = "track") -> Track:
    """A track from the text of a track file."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TrackError(
            f"{source}: not valid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from exc
    return Track.from_dict(data, source)


@functools.lru_cache(maxsize=len(BUILTIN_TRACKS))
def _builtin(name: str) -> Track:
    text = (
        resources.files("sim")
        .joinpath("tracks")
        .joinpath(f"{name}.json")
        .read_text(encoding="utf-8")
    )
    return parse_track(text, f"built-in track {name!r}")


def load_track(name_or_path: str | Path) -> Track:
    """A built-in track by name, or a track file by path."""
    if isinstance(name_or_path, str) and name_or_path in BUILTIN_TRACKS:
        return _builtin(name_or_path)
    path = Path(name_or_path)
    if not path.is_file():
        raise TrackError(
            f"no built-in track or track file {str(name_or_path)!r}; built-in tracks are "
            f"{', '.join(BUILTIN_TRACKS)}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrackError(f"track file {str(path)!r} cannot be read: {exc}") from exc
    return parse_track(text, f"track file {str(path)!r}")
