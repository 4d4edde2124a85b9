"""A live window of the simulated world: pymunk's debug draw in pygame, over the track.

Optional (``pip install '.[view]'``): nothing else in the project needs pygame, and the
import happens only when a view is opened.  Headless (tests, CI) it draws on SDL's
dummy video driver.  Like the dashboard it is only a view and redraws at most
:data:`FPS` times a second of wall time.
"""

from __future__ import annotations

import os
import time
from types import TracebackType
from typing import Any

from protocol import Drive
from sim import LineWorld, Observation, Track

from .errors import UsageError
from .session import Session

FPS = 30
WINDOW_PX = 720
_BACKGROUND = (245, 245, 240)
_LINE = (20, 20, 20)
_PATH = (40, 110, 220)
_HOME = (220, 60, 40)
_PATH_POINTS = 4000


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise UsageError("the live view needs pygame: pip install 'djsm-robot[view]'") from exc
    return pygame


def _space(world: LineWorld) -> Any:
    # sim exposes no public handle on its pymunk space (it makes a fresh one at every
    # teleport), so the view looks it up at each frame.
    return world._physics._space  # noqa: SLF001


class WorldView:
    """A window showing one world; :meth:`on_tick` is an ``on_tick`` callback."""

    def __init__(self, track: Track, title: str = "djsm", size_px: int = WINDOW_PX) -> None:
        self.pygame = _pygame()
        import pymunk
        import pymunk.pygame_util

        self.track = track
        xmin, ymin, xmax, ymax = track.field
        self.scale = size_px / max(xmax - xmin, ymax - ymin)
        self.size = (round((xmax - xmin) * self.scale), round((ymax - ymin) * self.scale))
        # World metres to pixels, y up as on a map.
        self.transform = pymunk.Transform(a=self.scale, b=0, c=0, d=-self.scale,
                                          tx=-xmin * self.scale, ty=ymax * self.scale)
        pg = self.pygame
        pg.display.init()
        pg.display.set_caption(title)
        self.surface = pg.display.set_mode(self.size)
        self.options = pymunk.pygame_util.DrawOptions(self.surface)
        self.options.transform = self.transform
        self._centreline = [self._px(x, y) for x, y in track.points.tolist()]
        self._line_px = max(1, round(track.line_width_m * self.scale))
        self._path: list[tuple[int, int]] = []
        self._last_draw = 0.0
        self.frames = 0
        self.closed = False

    def _px(self, x: float, y: float) -> tuple[int, int]:
        t = self.transform
        return round(t.a * x + t.c * y + t.tx), round(t.b * x + t.d * y + t.ty)

    def draw(self, world: LineWorld, phase: str = "") -> None:
        """Draw the track, the path so far and the world's bodies, now."""
        pg = self.pygame
        for event in pg.event.get():
            if event.type == pg.QUIT:
                self.closed = True
        x, y, _ = world.pose
        point = self._px(x, y)
        if self._path and abs(point[0] - self._path[-1][0]) + abs(point[1] - self._path[-1][1]) > 0.1 * self.scale:
            self._path.clear()  # a HOME or a new start put the robot elsewhere
        self._path.append(point)
        if len(self._path) > _PATH_POINTS:
            del self._path[: _PATH_POINTS // 2]
        s = self.surface
        s.fill(_BACKGROUND)
        pg.draw.lines(s, _LINE, True, self._centreline, self._line_px)
        hx, hy, _ = self.track.home
        pg.draw.circle(s, _HOME, self._px(hx, hy), 5, 2)
        if len(self._path) > 1:
            pg.draw.lines(s, _PATH, False, self._path, 1)
        _space(world).debug_draw(self.options)
        pg.display.set_caption(f"djsm {phase}  t={world.t_ms / 1000:.1f} s")
        pg.display.flip()
        self.frames += 1

    def update(self, world: LineWorld, phase: str = "") -> None:
        """Draw if a frame is due (at most :data:`FPS` a second of wall time)."""
        now = time.monotonic()
        if not self.closed and now - self._last_draw >= 1.0 / FPS:
            self._last_draw = now
            self.draw(world, phase)

    def on_tick(self, phase: str, session: Session, obs: Observation, drive: Drive) -> None:
        self.update(session.world, phase)

    def close(self) -> None:
        self.pygame.display.quit()

    def __enter__(self) -> WorldView:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
