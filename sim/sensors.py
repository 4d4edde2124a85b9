"""The four reflectance line sensors: footprint coverage of the line, turned into ADC counts.

Each sensor sees a small disc of floor.  Its reading is the fraction of sample points of
that disc lying on the black line, mapped linearly from ``adc_white`` to ``adc_black``,
plus gaussian noise, rounded and clipped to the 10-bit range.

Speed matters (100 readings per simulated second, thousands of runs), so the footprint
sampling is done once per track: a boolean raster of the line at ``raster_m`` is
averaged over the disc's sample offsets into a coverage map, and a reading is one map
look-up per sensor.  The noise is drawn from the generator in blocks for the same reason;
the sequence still depends only on the seed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.errors import ConfigError
from sim.track import Track

ADC_MAX = 1023
# Cells beyond this count make the raster bigger than is reasonable for a field; the
# raster is then coarsened rather than refused.
_MAX_RASTER_CELLS = 16_000_000
_NOISE_BLOCK = 4096


@dataclass(frozen=True)
class CoverageMap:
    """Fraction of the sensor footprint on the line, per raster cell (row = y, col = x)."""

    fraction: np.ndarray
    x0: float
    y0: float
    cell_m: float


def _line_mask(
    track: Track, x0: float, y0: float, cell_m: float, shape: tuple[int, int]
) -> np.ndarray:
    """Cells whose centre lies within half a line width of the centreline."""
    mask = np.zeros(shape, dtype=bool)
    half = track.line_width_m / 2.0
    pts = track.points
    ends = np.roll(pts, -1, axis=0)
    rows, cols = shape
    for (ax, ay), (bx, by) in zip(pts.tolist(), ends.tolist(), strict=True):
        c0 = max(math.floor((min(ax, bx) - half - x0) / cell_m), 0)
        c1 = min(math.ceil((max(ax, bx) + half - x0) / cell_m) + 1, cols)
        r0 = max(math.floor((min(ay, by) - half - y0) / cell_m), 0)
        r1 = min(math.ceil((max(ay, by) + half - y0) / cell_m) + 1, rows)
        if c0 >= c1 or r0 >= r1:
            continue
        cx = x0 + (np.arange(c0, c1) + 0.5) * cell_m
        cy = y0 + (np.arange(r0, r1) + 0.5) * cell_m
        dx, dy = bx - ax, by - ay
        rx = cx[None, :] - ax
        ry = cy[:, None] - ay
        t = np.clip((rx * dx + ry * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        ex = rx - t * dx
        ey = ry - t * dy
        mask[r0:r1, c0:c1] |= ex * ex + ey * ey <= half * half
    return mask


def _disc_offsets(radius_m: float, cell_m: float) -> list[tuple[int, int]]:
    reach = math.floor(radius_m / cell_m)
    return [
        (di, dj)
        for di in range(-reach, reach + 1)
        for dj in range(-reach, reach + 1)
        if (di * di + dj * dj) * cell_m * cell_m <= radius_m * radius_m + 1e-15
    ]


@functools.lru_cache(maxsize=8)
def coverage_map(track: Track, footprint_radius_m: float, raster_m: float) -> CoverageMap:
    """The coverage map of a track for a footprint; cached, tracks are immutable."""
    pad = track.line_width_m / 2.0 + footprint_radius_m + 2.0 * raster_m
    lo = track.points.min(axis=0) - pad
    hi = track.points.max(axis=0) + pad
    cell = raster_m
    area_cells = (hi[0] - lo[0]) * (hi[1] - lo[1]) / (cell * cell)
    if area_cells > _MAX_RASTER_CELLS:
        cell *= math.sqrt(area_cells / _MAX_RASTER_CELLS)
    offsets = _disc_offsets(footprint_radius_m, cell)
    reach = max(max(abs(di), abs(dj)) for di, dj in offsets)
    cols = math.ceil((hi[0] - lo[0]) / cell)
    rows = math.ceil((hi[1] - lo[1]) / cell)
    # One extra ring of cells so every disc offset of an inner cell stays in the array.
    x0 = float(lo[0]) - reach * cell
    y0 = float(lo[1]) - reach * cell
    mask = _line_mask(track, x0, y0, cell, (rows + 2 * reach, cols + 2 * reach))
    total = np.zeros(mask.shape, dtype=np.float32)
    for di, dj in offsets:
        # total[r, c] += mask[r + di, c + dj], with the out-of-array part left white.
        total[
            max(-di, 0) : mask.shape[0] - max(di, 0), max(-dj, 0) : mask.shape[1] - max(dj, 0)
        ] += mask[
            max(di, 0) : mask.shape[0] - max(-di, 0), max(dj, 0) : mask.shape[1] - max(-dj, 0)
        ]
    total /= len(offsets)
    total.flags.writeable = False
    return CoverageMap(total, x0, y0, cell)


class LineSensorArray:
    """Four sensors in a row across the robot's front, sensor 1 leftmost (+y of the robot)."""

    def __init__(
        self,
        track: Track,
        forward_m: float,
        lateral_m: tuple[float, ...],
        footprint_radius_m: float,
        raster_m: float,
        adc_white: int,
        adc_black: int,
        adc_noise: float,
    ) -> None:
        self._map = coverage_map(track, footprint_radius_m, raster_m)
        self._cells = self._map.fraction
        self._rows, self._cols = self._cells.shape
        self._inv_cell = 1.0 / self._map.cell_m
        self._forward = forward_m
        self._lateral = tuple(lateral_m)
        self._white = float(adc_white)
        self._span = float(adc_black - adc_white)
        self._sigma = float(adc_noise)
        self._rng = np.random.default_rng(0)
        self._noise: list[float] = []
        self._next = 0

    def reseed(self, seed: int) -> None:
        """Restart the noise sequence from seed, dropping any noise drawn in advance."""
        self._rng = np.random.default_rng(seed)
        self._noise = []
        self._next = 0

    def positions(self, x: float, y: float, theta: float) -> list[tuple[float, float]]:
        """World positions of the sensor centres for the robot's axle pose."""
        c = math.cos(theta)
        s = math.sin(theta)
        fx = x + c * self._forward
        fy = y + s * self._forward
        return [(fx - s * lat, fy + c * lat) for lat in self._lateral]

    def coverage(self, x: float, y: float, theta: float) -> tuple[float, ...]:
        """Noise-free fraction of each footprint on the line, sensor 1 first."""
        return tuple(self._coverage(x, y, theta))

    def _coverage(self, x: float, y: float, theta: float) -> list[float]:
        """:meth:`coverage` as a list, the positions computed in line (the same
        arithmetic, term for term, as :meth:`positions`): it runs on every step."""
        cells = self._cells
        inv = self._inv_cell
        x0 = self._map.x0
        y0 = self._map.y0
        rows = self._rows
        cols = self._cols
        c = math.cos(theta)
        s = math.sin(theta)
        fx = x + c * self._forward
        fy = y + s * self._forward
        out = []
        for lat in self._lateral:
            col = math.floor((fx - s * lat - x0) * inv)
            row = math.floor((fy + c * lat - y0) * inv)
            out.append(cells.item(row, col) if 0 <= row < rows and 0 <= col < cols else 0.0)
        return out

    def read(self, x: float, y: float, theta: float) -> tuple[int, int, int, int]:
        """ADC counts (0..1023, higher = darker) of the four sensors, sensor 1 first."""
        if self._next + 4 > len(self._noise):
            self._noise = (self._rng.standard_normal(_NOISE_BLOCK * 4) * self._sigma).tolist()
            self._next = 0
        k = self._next
        self._next = k + 4
        noise = self._noise
        white = self._white
        span = self._span
        a, b, c, d = self._coverage(x, y, theta)
        return (
            min(max(round(white + a * span + noise[k]), 0), ADC_MAX),
            min(max(round(white + b * span + noise[k + 1]), 0), ADC_MAX),
            min(max(round(white + c * span + noise[k + 2]), 0), ADC_MAX),
            min(max(round(white + d * span + noise[k + 3]), 0), ADC_MAX),
        )


class SensorHysteresis:
    """ADC readings to the seen-mask, with the firmware's hysteresis.

    Sensor k starts seeing the line when its reading is above ``threshold_on[k]`` and
    stops when it is below ``threshold_off[k]``; in between it keeps its state.  Bit
    k-1 of the mask is set when sensor k sees the line (``protocol.target``'s index).
    It lives with the sensors because every reader of their counts outside the firmware
    (the teacher, the Q-learning baseline, the report of a log) must read them as the
    firmware does.
    """

    __slots__ = ("_off", "_on", "_seen")

    def __init__(self, threshold_on: Sequence[int], threshold_off: Sequence[int]) -> None:
        self._on = tuple(int(v) for v in threshold_on)
        self._off = tuple(int(v) for v in threshold_off)
        if len(self._on) != 4 or len(self._off) != 4:
            raise ConfigError(f"thresholds need four values each, one per sensor; got {len(self._on)} on "
                              f"and {len(self._off)} off")
        self._seen = 0

    def reset(self) -> None:
        """Nothing seen, as the firmware boots."""
        self._seen = 0

    @property
    def mask(self) -> int:
        return self._seen

    def update(self, adc: Sequence[int]) -> int:
        """Apply one reading of the four sensors; return the seen-mask (0..15)."""
        seen = self._seen
        for k in range(4):
            v = adc[k]
            if v > self._on[k]:
                seen |= 1 << k
            elif v < self._off[k]:
                seen &= ~(1 << k)
        self._seen = seen
        return seen
