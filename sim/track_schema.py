"""Validation of track values, shared by track files and tracks built in code.

Each check names the key, shows the offending value and says what is allowed, because
the person reading the message is editing a JSON file by hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from numbers import Real

import numpy as np

from sim.errors import TrackError

TRACK_KEYS: tuple[str, ...] = ("name", "line_width_m", "points", "field", "home")

# The robot's chassis reaches about 0.094 m from its axle centre; a line or home pose
# closer than this to the wall would put the robot into the wall.
FIELD_MARGIN_M = 0.10
MAX_LINE_WIDTH_M = 0.2
MAX_FIELD_SIDE_M = 20.0
# A closing point this close to the first one is the same point written twice.
_CLOSING_TOLERANCE_M = 1e-9


def _is_number(value: object) -> bool:
    # bool is an int subclass; `true` in a JSON file is a mistake, not the number 1.
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _short(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_keys(data: object, source: str) -> Mapping[str, object]:
    """The object of a track file, checked to hold exactly the keys of DESIGN section 6."""
    if not isinstance(data, Mapping):
        raise TrackError(
            f"{source}: a track file must hold a JSON object with keys {', '.join(TRACK_KEYS)}; "
            f"found {type(data).__name__}"
        )
    missing = [key for key in TRACK_KEYS if key not in data]
    if missing:
        raise TrackError(f"{source}: missing key(s) {', '.join(repr(k) for k in missing)}")
    unknown = sorted(str(key) for key in data if key not in TRACK_KEYS)
    if unknown:
        raise TrackError(
            f"{source}: unknown key(s) {', '.join(repr(k) for k in unknown)}; "
            f"allowed keys are {', '.join(TRACK_KEYS)}"
        )
    return data


def check_name(value: object, source: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise TrackError(f"{source}: key 'name' is {_short(value)}; it must be a non-empty string")
    return value


def check_line_width(value: object, source: str) -> float:
    if not _is_number(value) or not 0.0 < float(value) <= MAX_LINE_WIDTH_M:  # type: ignore[arg-type]
        raise TrackError(
            f"{source}: key 'line_width_m' is {_short(value)}; it must be a positive number "
            f"of metres, at most {MAX_LINE_WIDTH_M}"
        )
    return float(value)  # type: ignore[arg-type]


def _check_numbers(
    value: object, count: int, key: str, source: str, what: str
) -> tuple[float, ...]:
    if (
        isinstance(value, (str, bytes))
        or not isinstance(value, (Sequence, np.ndarray))
        or len(value) != count
        or not all(_is_number(v) for v in value)
    ):
        raise TrackError(f"{source}: key {key!r} is {_short(value)}; it must be {what}")
    return tuple(float(v) for v in value)


def check_points(value: object, source: str) -> np.ndarray:
    """Centreline points as a read-only (N, 2) array, the closing duplicate dropped."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TrackError(
            f"{source}: key 'points' is {_short(value)}; it must be a list of [x, y] pairs"
        )
    pairs = []
    for index, point in enumerate(value):
        pairs.append(
            _check_numbers(point, 2, f"points[{index}]", source, "an [x, y] pair of finite numbers")
        )
    if len(pairs) >= 2 and math.dist(pairs[0], pairs[-1]) <= _CLOSING_TOLERANCE_M:
        pairs.pop()
    if len(pairs) < 3:
        raise TrackError(
            f"{source}: key 'points' has {len(pairs)} distinct point(s); a closed centreline "
            "needs at least 3"
        )
    for index in range(len(pairs)):
        following = (index + 1) % len(pairs)
        if math.dist(pairs[index], pairs[following]) <= _CLOSING_TOLERANCE_M:
            raise TrackError(
                f"{source}: key 'points' repeats {list(pairs[index])} at indices {index} and "
                f"{following}; consecutive points must differ"
            )
    points = np.array(pairs, dtype=np.float64)
    if _on_one_line(points):
        raise TrackError(f"{source}: key 'points' encloses no area (all points on one line)")
    crossing = _first_crossing(points)
    if crossing is not None:
        i, j, where = crossing
        n = len(points)
        raise TrackError(
            f"{source}: key 'points' crosses itself: the segment points[{i}]-points[{(i + 1) % n}] "
            f"meets points[{j}]-points[{(j + 1) % n}] near [{where[0]:.4g}, {where[1]:.4g}]; "
            "the centreline must be one simple closed loop that never crosses or touches itself "
            "(no figure-eight, star or bow-tie)"
        )
    points.flags.writeable = False
    return points


def _on_one_line(points: np.ndarray) -> bool:
    """True when every point lies on the line through the first and the farthest one."""
    rel = points - points[0]
    far = rel[int(np.argmax(np.hypot(rel[:, 0], rel[:, 1])))]
    span = math.hypot(far[0], far[1])
    # Distance of each point from that line, in metres.
    off = np.abs(rel[:, 0] * far[1] - rel[:, 1] * far[0]) / span
    return bool(np.all(off <= _CLOSING_TOLERANCE_M))


def _first_crossing(points: np.ndarray) -> tuple[int, int, tuple[float, float]] | None:
    """A pair of segments (i, j) of the closed polyline that share a point, and a point
    they share; None for a simple loop.

    Segment k runs from points[k] to points[k + 1].  Neighbours share their common
    vertex by construction, so between them only folding back over each other counts.
    Touching counts as crossing: on the floor a touch is a crossing of the taped line.
    """
    n = len(points)
    a = points
    d = np.roll(points, -1, axis=0) - points
    lengths = np.hypot(d[:, 0], d[:, 1])
    # Areas (cross products) are compared with a length times the tolerance of a point.
    tol = _CLOSING_TOLERANCE_M * lengths

    nxt = np.roll(d, -1, axis=0)
    turn = d[:, 0] * nxt[:, 1] - d[:, 1] * nxt[:, 0]
    back = d[:, 0] * nxt[:, 0] + d[:, 1] * nxt[:, 1] < 0
    folds = np.flatnonzero((np.abs(turn) <= tol * np.roll(lengths, -1)) & back)
    if folds.size:
        i = int(folds[0])
        corner = a[(i + 1) % n]
        return i, (i + 1) % n, (float(corner[0]), float(corner[1]))

    for i in range(n - 2):
        # Every later segment but the neighbours of i (segment n-1 closes onto segment 0).
        j = np.arange(i + 2, n - 1 if i == 0 else n)
        if j.size == 0:
            continue
        ai, di = a[i], d[i]
        aj, dj, bj = a[j], d[j], a[j] + d[j]
        # Twice the signed area of each triangle: which side of a segment's line a point is on.
        s1 = di[0] * (aj[:, 1] - ai[1]) - di[1] * (aj[:, 0] - ai[0])
        s2 = di[0] * (bj[:, 1] - ai[1]) - di[1] * (bj[:, 0] - ai[0])
        s3 = dj[:, 0] * (ai[1] - aj[:, 1]) - dj[:, 1] * (ai[0] - aj[:, 0])
        s4 = dj[:, 0] * (ai[1] + di[1] - aj[:, 1]) - dj[:, 1] * (ai[0] + di[0] - aj[:, 0])
        meet = (
            (np.minimum(s1, s2) <= tol[i]) & (np.maximum(s1, s2) >= -tol[i])
            & (np.minimum(s3, s4) <= tol[j]) & (np.maximum(s3, s4) >= -tol[j])
        )
        # Segments on one line pass those tests without overlapping: compare their extents.
        collinear = (np.abs(s1) <= tol[i]) & (np.abs(s2) <= tol[i])
        if np.any(collinear & meet):
            axis = 0 if abs(di[0]) >= abs(di[1]) else 1
            lo_i, hi_i = sorted((ai[axis], ai[axis] + di[axis]))
            lo_j = np.minimum(aj[:, axis], bj[:, axis])
            hi_j = np.maximum(aj[:, axis], bj[:, axis])
            overlap = (lo_j <= hi_i + _CLOSING_TOLERANCE_M) & (hi_j >= lo_i - _CLOSING_TOLERANCE_M)
            meet &= ~collinear | overlap
        hits = np.flatnonzero(meet)
        if hits.size:
            k = int(hits[0])
            denom = di[0] * dj[k, 1] - di[1] * dj[k, 0]
            if abs(denom) > tol[i] * lengths[j[k]]:
                t = ((aj[k, 0] - ai[0]) * dj[k, 1] - (aj[k, 1] - ai[1]) * dj[k, 0]) / denom
                t = min(max(t, 0.0), 1.0)
                where = (float(ai[0] + t * di[0]), float(ai[1] + t * di[1]))
            else:
                where = (float(aj[k, 0]), float(aj[k, 1]))
            return i, int(j[k]), where
    return None


def check_field(value: object, source: str) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = _check_numbers(
        value, 4, "field", source, "[xmin, ymin, xmax, ymax] of finite numbers (metres)"
    )
    if not (xmin < xmax and ymin < ymax):
        raise TrackError(
            f"{source}: key 'field' is {_short(value)}; it must satisfy xmin < xmax and ymin < ymax"
        )
    if xmax - xmin > MAX_FIELD_SIDE_M or ymax - ymin > MAX_FIELD_SIDE_M:
        raise TrackError(
            f"{source}: key 'field' is {_short(value)}; each side must be at most "
            f"{MAX_FIELD_SIDE_M} m"
        )
    return xmin, ymin, xmax, ymax


def check_home(value: object, source: str) -> tuple[float, float, float]:
    x, y, theta = _check_numbers(value, 3, "home", source, "[x, y, theta_rad] of finite numbers")
    return x, y, theta


def check_layout(
    points: np.ndarray,
    field: tuple[float, float, float, float],
    home: tuple[float, float, float],
    source: str,
) -> None:
    """The field must enclose every point and the home pose, with room for the robot."""
    xmin, ymin, xmax, ymax = field
    inner = (
        xmin + FIELD_MARGIN_M,
        ymin + FIELD_MARGIN_M,
        xmax - FIELD_MARGIN_M,
        ymax - FIELD_MARGIN_M,
    )
    outside = np.flatnonzero(
        (points[:, 0] < inner[0])
        | (points[:, 0] > inner[2])
        | (points[:, 1] < inner[1])
        | (points[:, 1] > inner[3])
    )
    if outside.size:
        index = int(outside[0])
        raise TrackError(
            f"{source}: points[{index}] = {points[index].tolist()} is not inside key 'field' "
            f"{list(field)} by at least {FIELD_MARGIN_M} m ({outside.size} point(s) are not)"
        )
    if not (inner[0] <= home[0] <= inner[2] and inner[1] <= home[1] <= inner[3]):
        raise TrackError(
            f"{source}: key 'home' = {list(home)} is not inside key 'field' {list(field)} by at "
            f"least {FIELD_MARGIN_M} m"
        )
