"""Tracks: built-ins, the JSON format and its validation, projection and pose_at."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.errors import SimError, TrackError
from sim.track import BUILTIN_TRACKS, DEFAULT_TRACK, Track, load_track, parse_track, track_json
from sim.track_shapes import BUILDERS
from paths import REPO

TRACKS_DIR = REPO / "sim" / "tracks"


def _cyclic_gap(a: float, b: float, length: float) -> float:
    gap = abs(a - b) % length
    return min(gap, length - gap)


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_builtin_track_is_as_specified(name: str) -> None:
    track = load_track(name)
    assert track.name == name
    assert track.line_width_m == 0.02
    assert track.field == (0.0, 0.0, 2.0, 1.5)
    assert 3.0 <= track.length <= 5.0


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_home_is_off_the_line_heading_towards_it(name: str) -> None:
    track = load_track(name)
    x, y, theta = track.home
    s, distance, _ = track.project(x, y)
    assert 0.15 <= distance <= 0.25
    # Angle between the heading and the line direction at the nearest point.
    _, _, line_heading = track.pose_at(s)
    angle = abs((theta - line_heading + math.pi) % (2 * math.pi) - math.pi)
    assert math.radians(30) <= min(angle, math.pi - angle) <= math.radians(60)
    # Driving straight on from home reaches the line.
    ahead = [
        track.project(x + d * math.cos(theta), y + d * math.sin(theta))[1]
        for d in np.arange(0, 0.5, 0.002)
    ]
    assert min(ahead) < track.line_width_m / 2


def test_builtin_tracks_have_the_required_shapes() -> None:
    corners = load_track("corners")
    headings = [corners.pose_at(s)[2] for s in np.linspace(0, corners.length, 2000, endpoint=False)]
    turns = np.diff(np.unwrap(headings))
    assert np.any(np.isclose(turns, math.pi / 2, atol=1e-6))  # a sharp 90° left corner
    assert np.any(np.isclose(turns, -math.pi / 2, atol=1e-6))  # and a right one

    sbend = load_track("sbend")
    sbend_headings = [
        sbend.pose_at(s)[2] for s in np.linspace(0, sbend.length, 400, endpoint=False)
    ]
    turning = np.diff(np.unwrap(sbend_headings))
    assert turning.max() > 0.005 and turning.min() < -0.005  # curvature changes sign


def test_default_track_is_oval() -> None:
    assert DEFAULT_TRACK == "oval" and DEFAULT_TRACK in BUILTIN_TRACKS


def test_shipped_json_matches_the_builders() -> None:
    assert tuple(BUILDERS) == BUILTIN_TRACKS
    for name, build in BUILDERS.items():
        assert (TRACKS_DIR / f"{name}.json").read_text(encoding="utf-8") == track_json(build())


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_json_round_trip(name: str, tmp_path: Path) -> None:
    track = load_track(name)
    assert parse_track(track_json(track)) == track
    assert Track.from_dict(json.loads(json.dumps(track.to_dict()))) == track
    path = tmp_path / "copy.json"
    path.write_text(json.dumps(track.to_dict()), encoding="utf-8")
    loaded = load_track(str(path))
    assert loaded == track and hash(loaded) == hash(track)
    assert np.array_equal(loaded.points, track.points)


def test_closing_duplicate_point_is_dropped() -> None:
    base = load_track("corners").to_dict()
    closed = dict(base, points=base["points"] + [base["points"][0]])
    assert Track.from_dict(closed) == Track.from_dict(base)


def test_track_is_immutable() -> None:
    track = load_track("oval")
    with pytest.raises(ValueError):
        track.points[0, 0] = 5.0
    with pytest.raises(AttributeError):
        track.name = "other"  # type: ignore[misc]


def _square(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "name": "square",
        "line_width_m": 0.02,
        "points": [[0.5, 0.5], [1.5, 0.5], [1.5, 1.0], [0.5, 1.0]],
        "field": [0.0, 0.0, 2.0, 1.5],
        "home": [1.0, 0.75, 0.0],
    }
    data.update(changes)
    return data


def test_square_is_valid() -> None:
    track = Track.from_dict(_square())
    assert track.length == pytest.approx(3.0)


BAD_TRACKS = [
    ([1, 2], ["JSON object"]),
    ({k: v for k, v in _square().items() if k != "home"}, ["missing", "'home'"]),
    (_square(colour="black"), ["unknown", "'colour'"]),
    (_square(name=""), ["'name'", "''"]),
    (_square(name=7), ["'name'", "7"]),
    (_square(line_width_m=0), ["'line_width_m'", "0", "positive"]),
    (_square(line_width_m=-0.02), ["'line_width_m'", "-0.02"]),
    (_square(line_width_m="0.02"), ["'line_width_m'", "'0.02'"]),
    (_square(line_width_m=True), ["'line_width_m'", "True"]),
    (_square(line_width_m=0.5), ["'line_width_m'", "0.5", "at most"]),
    (_square(points=[[0.5, 0.5], [1.5, 0.5]]), ["'points'", "2", "at least 3"]),
    (_square(points=[[0.5, 0.5], [1.5, 0.5], [0.5, 0.5]]), ["'points'", "at least 3"]),
    (_square(points="abc"), ["'points'", "'abc'"]),
    (_square(points=[[0.5, 0.5], [1.5], [1.5, 1.0]]), ["points[1]", "[1.5]"]),
    (_square(points=[[0.5, 0.5], [1.5, "x"], [1.5, 1.0]]), ["points[1]", "'x'"]),
    (
        _square(points=[[0.5, 0.5], [1.5, 0.5], [1.5, 0.5], [1.5, 1.0]]),
        ["'points'", "indices 1 and 2"],
    ),
    (_square(points=[[0.5, 0.5], [1.0, 0.5], [1.5, 0.5]]), ["'points'", "no area"]),
    (_square(field=[0.0, 0.0, 2.0]), ["'field'", "xmin, ymin, xmax, ymax"]),
    (_square(field=[2.0, 0.0, 0.0, 1.5]), ["'field'", "xmin < xmax"]),
    (_square(field=[0.0, 0.0, 50.0, 1.5]), ["'field'", "at most"]),
    (
        _square(points=[[0.05, 0.5], [1.5, 0.5], [1.5, 1.0]]),
        ["points[0]", "0.05", "'field'", "0.1 m"],
    ),
    (_square(home=[1.95, 0.75, 0.0]), ["'home'", "1.95", "'field'"]),
    (_square(home=[1.0, 0.75]), ["'home'", "theta_rad"]),
    (_square(home=[1.0, 0.75, float("nan")]), ["'home'", "nan"]),
]


@pytest.mark.parametrize(
    ("data", "words"), BAD_TRACKS, ids=[w[0] + "-" + str(i) for i, (_, w) in enumerate(BAD_TRACKS)]
)
def test_bad_track_file_names_the_problem(data: object, words: list[str], tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(TrackError) as caught:
        load_track(str(path))
    message = str(caught.value)
    assert "bad.json" in message
    for word in words:
        assert word in message


def _pentagram() -> list[list[float]]:
    # Every second vertex of a regular pentagon: the five-pointed star drawn in one stroke.
    return [[1.0 + 0.6 * math.cos(math.pi / 2 + k * 4 * math.pi / 5),
             0.75 + 0.6 * math.sin(math.pi / 2 + k * 4 * math.pi / 5)] for k in range(5)]


def _figure_eight(n: int = 64) -> list[list[float]]:
    # Bernoulli's lemniscate: one loop through its centre (1.0, 0.75) twice.
    out = []
    for k in range(n):
        t = 2 * math.pi * k / n
        r = 1 + math.sin(t) ** 2
        out.append([1.0 + 0.8 * math.cos(t) / r, 0.75 + 0.8 * math.sin(t) * math.cos(t) / r])
    return out


SELF_CROSSING = [
    ("pentagram", _pentagram()),
    ("figure-eight", _figure_eight()),
    ("bow-tie", [[0.5, 0.5], [1.5, 1.0], [1.5, 0.5], [0.5, 1.0]]),
    # A corner of the loop touching a side without crossing it is refused too.
    ("touch", [[0.5, 0.3], [1.8, 0.3], [1.8, 1.2], [1.1, 0.3], [0.5, 1.2]]),
    # A spike: the line runs out and back over itself.
    ("fold", [[0.5, 0.5], [1.5, 0.5], [1.5, 1.2], [1.5, 1.0], [0.5, 1.0]]),
]


@pytest.mark.parametrize(("shape", "points"), SELF_CROSSING, ids=[s for s, _ in SELF_CROSSING])
def test_a_centreline_that_crosses_itself_is_refused_with_its_own_reason(
    shape: str, points: list[list[float]], tmp_path: Path
) -> None:
    path = tmp_path / f"{shape}.json"
    path.write_text(json.dumps(_square(points=points)), encoding="utf-8")
    with pytest.raises(TrackError) as caught:
        load_track(str(path))
    message = str(caught.value)
    assert f"{shape}.json" in message and "'points' crosses itself" in message
    assert "no area" not in message
    assert re.search(r"points\[\d+\]-points\[\d+\] meets points\[\d+\]-points\[\d+\] near \[", message)


def test_a_bow_tie_is_refused_where_its_sides_cross() -> None:
    with pytest.raises(TrackError, match=r"points\[0\]-points\[1\] meets points\[2\]-points\[3\] near \[1, 0.75\]"):
        Track.from_dict(_square(points=[[0.5, 0.5], [1.5, 1.0], [1.5, 0.5], [0.5, 1.0]]))


def test_invalid_json_names_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"name": "x",\n  "line_width_m": }', encoding="utf-8")
    with pytest.raises(TrackError, match=r"broken\.json.*line 2 column") as caught:
        load_track(str(path))
    assert isinstance(caught.value.__cause__, json.JSONDecodeError)


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(TrackError, match="oval, corners, sbend"):
        load_track("spiral")


def test_unreadable_file_is_a_track_error(tmp_path: Path) -> None:
    path = tmp_path / "binary.json"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(TrackError) as caught:
        load_track(str(path))
    assert caught.value.__cause__ is not None
    assert isinstance(caught.value, SimError)


def test_track_built_in_code_is_validated_too() -> None:
    with pytest.raises(TrackError, match="line_width_m"):
        Track(
            "x",
            -1.0,
            np.array([[0.5, 0.5], [1.5, 0.5], [1.5, 1.0]]),
            (0.0, 0.0, 2.0, 1.5),
            (1.0, 0.7, 0.0),
        )


@settings(max_examples=300, derandomize=True, deadline=None)
@given(name=st.sampled_from(BUILTIN_TRACKS), fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_pose_at_projects_back_to_s(name: str, fraction: float) -> None:
    track = load_track(name)
    s = fraction * track.length
    x, y, _ = track.pose_at(s)
    s_back, distance, index = track.project(x, y)
    assert 0.0 <= s_back < track.length
    assert distance == pytest.approx(0.0, abs=1e-9)
    assert _cyclic_gap(s_back, s, track.length) < 1e-9
    # A hint on a neighbouring segment gives the same answer.
    for hint in (index, index - 1, index + 1):
        s_hint, d_hint, _ = track.project(x, y, hint=hint)
        assert d_hint == pytest.approx(0.0, abs=1e-9)
        assert _cyclic_gap(s_hint, s, track.length) < 1e-9


@settings(max_examples=200, derandomize=True, deadline=None)
@given(
    name=st.sampled_from(("oval", "sbend")),
    fraction=st.floats(0.0, 1.0, exclude_max=True),
    offset=st.floats(-0.05, 0.05),
)
def test_offset_from_the_line_is_the_distance(name: str, fraction: float, offset: float) -> None:
    # On smooth tracks with curve radii above 0.15 m, a point moved along the normal by
    # less than that projects back to the same s at that distance.
    track = load_track(name)
    s = fraction * track.length
    x, y, heading = track.pose_at(s)
    px = x - offset * math.sin(heading)
    py = y + offset * math.cos(heading)
    s_back, distance, index = track.project(px, py)
    assert distance == pytest.approx(abs(offset), abs=2e-4)
    # At a vertex the normal of one segment is off the other's by the turn (~0.03 rad).
    assert _cyclic_gap(s_back, s, track.length) < 5e-3
    s_hint, d_hint, _ = track.project(px, py, hint=index + 2)
    assert (s_hint, d_hint) == pytest.approx((s_back, distance))


def test_hint_far_away_walks_to_the_nearest_segment() -> None:
    track = load_track("oval")
    x, y, _ = track.pose_at(1.0)
    s, distance, index = track.project(x, y)
    far = index + track.segment_count // 2
    assert track.project(x, y, hint=far) == pytest.approx((s, distance, index))


def test_pose_at_heading_follows_increasing_s() -> None:
    track = load_track("oval")
    for s in np.linspace(0.0, track.length, 50, endpoint=False):
        x0, y0, heading = track.pose_at(s)
        x1, y1, _ = track.pose_at(s + 0.002)
        chord = math.atan2(y1 - y0, x1 - x0)
        assert abs((chord - heading + math.pi) % (2 * math.pi) - math.pi) < 0.05
    # s wraps: one length further is the same point.
    assert track.pose_at(0.3 + track.length) == pytest.approx(track.pose_at(0.3))
