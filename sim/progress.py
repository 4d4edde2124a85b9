"""Progress of the robot along the track: unwrapped arc length, laps and cross-track error.

Arc length s wraps at the seam (s = 0); progress is the sum of the signed, wrapped
changes of s from one update to the next, so it keeps growing across the seam when the
robot goes the way of increasing s and goes negative when it goes the other way.
"""

from __future__ import annotations

from sim.track import Track

# Beyond this many line widths from the line the hinted (local) projection may have
# locked onto a far part of the track; a global search then confirms or corrects it.
RELOCK_WIDTHS = 2.0


class ProgressTracker:
    """Fed the robot centre each step; the first update after (re)start is progress 0."""

    def __init__(self, track: Track) -> None:
        self._track = track
        self._length = track.length
        self._relock_m = RELOCK_WIDTHS * track.line_width_m
        self.restart()

    def restart(self) -> None:
        """Forget the past: the next update sets the new origin of progress."""
        self._hint: int | None = None
        self._s = 0.0
        self.progress_m = 0.0
        self.cross_track_m = 0.0

    @property
    def laps(self) -> float:
        """Signed laps since the last restart (progress / track length)."""
        return self.progress_m / self._length

    @property
    def s_m(self) -> float:
        """Current arc length of the nearest centreline point, in [0, length)."""
        return self._s

    def update(self, x: float, y: float) -> None:
        track = self._track
        if self._hint is None:
            s, distance, self._hint = track.project(x, y)
            self._s = s
            self.cross_track_m = distance
            return
        s, distance, hint = track.project(x, y, self._hint)
        if distance > self._relock_m:
            s_all, distance_all, hint_all = track.project(x, y)
            if distance_all < distance:
                s, distance, hint = s_all, distance_all, hint_all
        half = 0.5 * self._length
        delta = (s - self._s + half) % self._length - half
        self.progress_m += delta
        self._s = s
        self._hint = hint
        self.cross_track_m = distance
