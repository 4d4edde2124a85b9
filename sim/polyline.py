"""Geometry of a closed polyline: arc length, nearest-point projection, pose at s.

The centreline of a track is a closed polyline.  Projection has two paths: a global one
(vectorised over every segment) for when nothing is known about where the point is, and a
hinted one that walks downhill from a previous segment index, which is what a robot
moving a few millimetres per control step needs: constant work per call.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

# Segments scanned either side of the hint before deciding whether to walk further.
_HINT_WINDOW = 2
#: The offsets of the window around the hint segment, the hint itself left out.
_WINDOW_OFFSETS = tuple(k for k in range(-_HINT_WINDOW, _HINT_WINDOW + 1) if k != 0)


class ClosedPolyline:
    """A closed chain of straight segments; segment i runs from point i to point i+1."""

    def __init__(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise ValueError("a closed polyline needs an (N, 2) array with N >= 3")
        vec = np.roll(pts, -1, axis=0) - pts
        seg_len = np.hypot(vec[:, 0], vec[:, 1])
        if np.any(seg_len <= 0.0):
            raise ValueError("a closed polyline cannot have zero-length segments")
        self._start = pts
        self._vec = vec
        self._seg_len = seg_len
        self._inv_len2 = 1.0 / (seg_len * seg_len)
        self._cum = np.concatenate(([0.0], np.cumsum(seg_len)[:-1]))
        self.length = float(seg_len.sum())
        self.count = int(pts.shape[0])
        # The hinted path runs in plain Python: for a handful of segments that is several
        # times faster than numpy's per-call overhead.
        self._ax = pts[:, 0].tolist()
        self._ay = pts[:, 1].tolist()
        self._dx = vec[:, 0].tolist()
        self._dy = vec[:, 1].tolist()
        self._inv_len2_list = self._inv_len2.tolist()
        self._seg_len_list = seg_len.tolist()
        self._cum_list = self._cum.tolist()
        self._heading = np.arctan2(vec[:, 1], vec[:, 0]).tolist()
        # The global path runs on contiguous columns, in place: a third less time per call
        # than on strided views with a temporary per operation.
        self._sx = np.ascontiguousarray(pts[:, 0])
        self._sy = np.ascontiguousarray(pts[:, 1])
        self._vx = np.ascontiguousarray(vec[:, 0])
        self._vy = np.ascontiguousarray(vec[:, 1])

    def project(self, x: float, y: float, hint: int | None = None) -> tuple[float, float, int]:
        """Nearest point of the polyline to (x, y): (arc length s, distance, segment)."""
        if hint is None:
            index, t, d2 = self._nearest_global(x, y)
        else:
            index, t, d2 = self._nearest_from(x, y, int(hint) % self.count)
        s = self._cum_list[index] + t * self._seg_len_list[index]
        if s >= self.length:
            s -= self.length
        return s, math.sqrt(d2), index

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """Point at arc length s (taken modulo the length) and the heading of increasing s."""
        s = float(s) % self.length
        index = bisect.bisect_right(self._cum_list, s) - 1
        t = (s - self._cum_list[index]) / self._seg_len_list[index]
        x = self._ax[index] + t * self._dx[index]
        y = self._ay[index] + t * self._dy[index]
        return x, y, self._heading[index]

    def _segment_d2(self, i: int, x: float, y: float) -> tuple[float, float]:
        ax = self._ax[i]
        ay = self._ay[i]
        dx = self._dx[i]
        dy = self._dy[i]
        t = ((x - ax) * dx + (y - ay) * dy) * self._inv_len2_list[i]
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        ex = ax + t * dx - x
        ey = ay + t * dy - y
        return ex * ex + ey * ey, t

    def _nearest_from(self, x: float, y: float, centre: int) -> tuple[int, float, float]:
        n = self.count
        if n <= 2 * _HINT_WINDOW + 1:
            return self._nearest_global(x, y)
        best_d2, best_t = self._segment_d2(centre, x, y)
        ax_, ay_, dx_, dy_, inv_ = self._ax, self._ay, self._dx, self._dy, self._inv_len2_list
        # Each round either stops at a minimum inside the window or moves the centre to a
        # strictly nearer segment, so it terminates; far jumps cost more rounds, not errors.
        for _ in range(n):
            best_i = centre
            for k in _WINDOW_OFFSETS:
                i = (centre + k) % n
                # _segment_d2 written out (the same arithmetic, term for term): it runs
                # for every segment of the window on every step of the world.
                ax = ax_[i]
                ay = ay_[i]
                dx = dx_[i]
                dy = dy_[i]
                t = ((x - ax) * dx + (y - ay) * dy) * inv_[i]
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
                ex = ax + t * dx - x
                ey = ay + t * dy - y
                d2 = ex * ex + ey * ey
                if d2 < best_d2:
                    best_d2, best_t, best_i = d2, t, i
            offset = (best_i - centre + n // 2) % n - n // 2
            if abs(offset) < _HINT_WINDOW:
                return best_i, best_t, best_d2
            centre = best_i
        return centre, best_t, best_d2

    def _nearest_global(self, x: float, y: float) -> tuple[int, float, float]:
        rx = x - self._sx
        ry = y - self._sy
        t = rx * self._vx
        t += ry * self._vy
        t *= self._inv_len2
        np.clip(t, 0.0, 1.0, out=t)
        ex = t * self._vx
        ex -= rx
        ey = t * self._vy
        ey -= ry
        ex *= ex
        ey *= ey
        ex += ey  # squared distance to each segment
        index = int(ex.argmin())
        return index, float(t[index]), float(ex[index])
