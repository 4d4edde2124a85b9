"""ProgressTracker: unwrapping across the seam, driving backwards, cross-track, relocking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.progress import ProgressTracker
from sim.track import BUILTIN_TRACKS, load_track


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_progress_unwraps_across_the_seam(name: str, direction: float) -> None:
    track = load_track(name)
    tracker = ProgressTracker(track)
    # Start just before the seam (s = 0) and go 2.5 laps in 4 mm steps.
    start = track.length - 0.1
    steps = np.arange(0.0, 2.5 * track.length, 0.004)
    for ds in steps:
        x, y, _ = track.pose_at(start + direction * ds)
        tracker.update(x, y)
    assert tracker.progress_m == pytest.approx(direction * steps[-1], abs=1e-6)
    assert tracker.laps == pytest.approx(direction * steps[-1] / track.length, abs=1e-6)
    assert tracker.cross_track_m == pytest.approx(0.0, abs=1e-9)


def test_first_update_is_the_origin_and_restart_forgets() -> None:
    track = load_track("oval")
    tracker = ProgressTracker(track)
    for s in (2.0, 2.1, 2.2):
        tracker.update(*track.pose_at(s)[:2])
    assert tracker.progress_m == pytest.approx(0.2)
    tracker.restart()
    tracker.update(*track.pose_at(0.5)[:2])
    assert tracker.progress_m == 0.0 and tracker.laps == 0.0
    assert tracker.s_m == pytest.approx(0.5)


def test_cross_track_is_distance_from_the_line() -> None:
    track = load_track("oval")
    tracker = ProgressTracker(track)
    x, y, heading = track.pose_at(0.2)  # on the bottom straight
    for offset in (0.0, 0.01, 0.03, 0.05):
        tracker.update(x - offset * math.sin(heading), y + offset * math.cos(heading))
        assert tracker.cross_track_m == pytest.approx(offset, abs=1e-9)
    assert tracker.progress_m == pytest.approx(0.0, abs=1e-9)


def test_far_from_the_line_it_relocks_on_the_nearest_part() -> None:
    # The notch of "corners" is a local minimum of distance for a point walking inward
    # from the bottom straight; the tracker must still report the true distance.
    track = load_track("corners")
    tracker = ProgressTracker(track)
    x0, y0, _ = track.pose_at(0.0)  # (1.0, 0.35), bottom straight
    for y in np.arange(y0, 0.79, 0.004):
        tracker.update(x0, y)
        _, true_distance, _ = track.project(x0, y)
        assert tracker.cross_track_m == pytest.approx(true_distance, abs=1e-9)
