"""The never-tuned tracks of the results: what their names say, shipped as drawn, and
passable by the teacher (DESIGN section 5's sanity check)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from protocol import FirmwareConfig
from sim import load_track
from sim.evaluation import V2, teacher_two_lap_seconds
from sim.track import track_json
from sim.track_shapes import UNTUNED

from paths import REPO

TRACKS = REPO / "docs" / "results" / "tracks"


def turns_deg(points: np.ndarray) -> list[float]:
    """The signed heading change at every vertex of a closed polyline, degrees (left +)."""
    d = np.diff(np.vstack([points, points[:1]]), axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    change = np.diff(np.concatenate([heading, heading[:1]]))
    return [math.degrees((c + math.pi) % (2 * math.pi) - math.pi) for c in change]


@pytest.mark.parametrize("name", sorted(UNTUNED))
def test_an_untuned_track_has_the_corners_and_width_its_name_says(name: str) -> None:
    track = load_track(str(TRACKS / f"{name}.json"))
    turn, width_mm = (float(v) for v in re.fullmatch(r"zigzag(\d+)_w(\d+)mm", name).groups())  # type: ignore[union-attr]
    assert track.line_width_m == pytest.approx(width_mm / 1000)
    sharp = [t for t in turns_deg(track.points) if abs(t) > 1]
    assert any(t == pytest.approx(turn, abs=0.1) for t in sharp) and any(t == pytest.approx(-turn, abs=0.1) for t in sharp)
    assert max(abs(t) for t in sharp) <= 90.0 + 1e-6


@pytest.mark.parametrize("name", sorted(UNTUNED))
def test_an_untuned_track_file_is_what_its_builder_draws(name: str) -> None:
    assert (TRACKS / f"{name}.json").read_text(encoding="utf-8") == track_json(UNTUNED[name]())


@pytest.mark.parametrize("name", sorted(UNTUNED))
def test_the_teacher_makes_two_laps_of_an_untuned_track(name: str) -> None:
    track = load_track(str(TRACKS / f"{name}.json"))
    config = FirmwareConfig()  # the factory move table and thresholds
    seconds = teacher_two_lap_seconds(track, dict(zip("FBLR", config.pwm)), criteria=V2,
                                      hysteresis=(config.threshold_on, config.threshold_off))
    assert 0 < seconds < 120
