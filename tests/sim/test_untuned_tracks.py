"""The never-tuned tracks of the results and the tracks to tune on: what their names say,
shipped as drawn, passable by the teacher (DESIGN section 5's sanity check), and the two
sets apart."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from protocol import FirmwareConfig
from sim import Track, load_track
from sim.evaluation import V2, teacher_two_lap_seconds
from sim.track import track_json
from sim.track_shapes import TUNING, UNTUNED

from paths import REPO

Builder = Callable[[], Track]
TRACKS = REPO / "docs" / "results" / "tracks"
#: (name, folder of its file, builder) of every shipped zigzag, never tuned on or to tune on.
SHIPPED = [(name, TRACKS, make) for name, make in UNTUNED.items()] + \
          [(name, REPO / "examples" / "tracks", make) for name, make in TUNING.items()]
IDS = [name for name, _, _ in SHIPPED]


def turns_deg(points: np.ndarray) -> list[float]:
    """The signed heading change at every vertex of a closed polyline, degrees (left +)."""
    d = np.diff(np.vstack([points, points[:1]]), axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    change = np.diff(np.concatenate([heading, heading[:1]]))
    return [math.degrees((c + math.pi) % (2 * math.pi) - math.pi) for c in change]


@pytest.mark.parametrize(("name", "folder", "make"), SHIPPED, ids=IDS)
def test_a_zigzag_has_the_corners_and_width_its_name_says(name: str, folder: Path, make: Builder) -> None:
    track = load_track(str(folder / f"{name}.json"))
    turn, width_mm = (float(v) for v in re.fullmatch(r"zigzag(\d+)_w(\d+)mm", name).groups())  # type: ignore[union-attr]
    assert track.line_width_m == pytest.approx(width_mm / 1000)
    sharp = [t for t in turns_deg(track.points) if abs(t) > 1]
    assert any(t == pytest.approx(turn, abs=0.1) for t in sharp) and any(t == pytest.approx(-turn, abs=0.1) for t in sharp)
    assert max(abs(t) for t in sharp) <= 90.0 + 1e-6


@pytest.mark.parametrize(("name", "folder", "make"), SHIPPED, ids=IDS)
def test_a_zigzag_file_is_what_its_builder_draws(name: str, folder: Path, make: Builder) -> None:
    assert (folder / f"{name}.json").read_text(encoding="utf-8") == track_json(make())


@pytest.mark.parametrize(("name", "folder", "make"), SHIPPED, ids=IDS)
def test_the_teacher_makes_two_laps_of_a_zigzag(name: str, folder: Path, make: Builder) -> None:
    track = load_track(str(folder / f"{name}.json"))
    config = FirmwareConfig()  # the factory move table and thresholds
    seconds = teacher_two_lap_seconds(track, dict(zip("FBLR", config.pwm)), criteria=V2,
                                      hysteresis=(config.threshold_on, config.threshold_off))
    assert 0 < seconds < 120


def test_no_track_to_tune_on_is_one_of_the_set_never_tuned_on() -> None:
    drawn = {name: make() for name, make in {**UNTUNED, **TUNING}.items()}
    for name in TUNING:
        for other in UNTUNED:
            same_corners = sorted({round(abs(t)) for t in turns_deg(drawn[name].points)}) == \
                sorted({round(abs(t)) for t in turns_deg(drawn[other].points)})
            assert not (same_corners or drawn[name].line_width_m == drawn[other].line_width_m), (name, other)
