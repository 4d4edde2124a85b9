"""A live window of the simulated world: pymunk's debug draw in pygame, over the track.

Optional (``pip install '.[view]'``): nothing else in the project needs pygame, and the
import happens only when a view is opened.  Headless (tests, CI) it draws on SDL's
dummy video driver.  Like the dashboard it is only a view and redraws at most
:data:`FPS` times a second of wall time.
"""

from __future__ import annotations

import os
import sys
import time
from types import TracebackType
from typing import Any

from protocol import Drive
from sim import LineWorld, Observation, Track

from host.errors import UsageError
from host.runtime.session import Session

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


#: SDL's drivers that draw into memory: what it falls back to when no display answers.
_HEADLESS_DRIVERS = ("offscreen", "dummy")


def _no_display(why: str) -> UsageError:
    return UsageError(f"no display is available for the live view ({why}); run it in a desktop session, "
                      "or set SDL_VIDEODRIVER=dummy to draw into memory")


def check_display() -> None:
    """UsageError when no window can be shown: pygame missing, or no display to show it on.

    SDL does not fail without a display: it prints a line and draws into memory, so a
    view would run to its end with nothing on screen."""
    pg = _pygame()
    if os.environ.get("SDL_VIDEODRIVER"):
        return  # a driver chosen on purpose, e.g. "dummy" in tests
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise _no_display("neither DISPLAY nor WAYLAND_DISPLAY is set")
    driver = _probe_driver(pg)
    if driver in _HEADLESS_DRIVERS:
        raise _no_display(f"SDL reached none and fell back to its {driver!r} driver")


def _probe_driver(pg: Any) -> str:
    """The video driver SDL settles on, without the lines it prints on the way."""
    saved = os.dup(2)
    try:
        # SDL writes its failed attempts (e.g. "XDG_RUNTIME_DIR is invalid") straight to
        # fd 2; the error raised instead says it once, in this program's words.
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            try:
                pg.display.init()
                return str(pg.display.get_driver())
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)
        pg.display.quit()


def _space(world: LineWorld) -> Any:
    # sim exposes no public handle on its pymunk space (it makes a fresh one at every
    # teleport), so the view looks it up at each frame.
    return world._physics._space  # noqa: SLF001


class WorldView:
    """A window showing one world; :meth:`on_tick` is an ``on_tick`` callback."""

    def __init__(self, track: Track, title: str = "djsm", size_px: int = WINDOW_PX) -> None:
        check_display()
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
