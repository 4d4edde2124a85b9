"""The line-following task as a Gymnasium environment, for baselines that DJSM is compared with.

It is the same simulator, seen the way the firmware sees it: four thresholded sensor
bits in, one of the four moves out, and the target function T as the reward.  It lives
in ``host.lab`` because the target's truth table, the move table and the thresholds are the
firmware's configuration (``protocol``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from protocol import FirmwareConfig, TargetExpressionError, compile_target
from protocol.target import truth
from sim import LineWorld, Observation, SensorHysteresis, SimError, Track, WorldConfig
from sim.track import Pose

from host.errors import UsageError
from host.lab.tracks import find_track

#: Action index -> move letter; the order of ``FirmwareConfig.pwm``.
MOVES: tuple[str, ...] = ("F", "B", "L", "R")
START_HOME = "home"
START_LINE = "line"
DEFAULT_MAX_EPISODE_S = 60.0


def firmware_reading(config: FirmwareConfig) -> SensorHysteresis:
    """The sensors read with ``config``'s thresholds and hysteresis, as the firmware does."""
    return SensorHysteresis(config.threshold_on, config.threshold_off)


def mask_bits(mask: int) -> np.ndarray:
    """The MultiBinary(4) observation of a seen-mask: element k-1 is sensor k."""
    return np.array([(mask >> k) & 1 for k in range(4)], dtype=np.int8)


def bits_mask(bits: Sequence[int] | np.ndarray) -> int:
    """The seen-mask (0..15) of a MultiBinary(4) observation."""
    return sum(1 << k for k in range(4) if bits[k])


def resolve_track(track: str | Track) -> Track:
    if isinstance(track, Track):
        return track
    return find_track(track)


def target_table(target: str) -> int:
    try:
        return compile_target(target)
    except TargetExpressionError as exc:
        raise UsageError(str(exc)) from exc


class LineFollowEnv(gym.Env[np.ndarray, np.int64]):
    """The robot on a track; each step holds one move for one decision period.

    ==================  ==========================  ==========================================
    item                value / unit                meaning
    ==================  ==========================  ==========================================
    observation         ``MultiBinary(4)``, int8    element k-1 is 1 when sensor k sees the
                                                    line, after the firmware's thresholds
                                                    (on above 600, off below 400, keep in
                                                    between; from ``FirmwareConfig``)
    action              ``Discrete(4)``             0 F, 1 B, 2 L, 3 R: the move's (left,
                                                    right) PWM from ``FirmwareConfig.pwm``
                                                    (note: the wire codes are 1..4)
    decision period     ``decision_ticks`` x        the move is driven this many control
                        ``WorldConfig.dt_s``        ticks; default 1 tick = 10 ms
    reward              1.0 or 0.0 per step         T(S') of the target's truth table on the
                                                    sensor state after the step; minus
                                                    ``timeout_penalty`` (default 0) on the
                                                    step that terminates by the timeout
    terminated          bool                        the sensor state has not changed for the
                                                    timeout (``FirmwareConfig.timeout_ms``,
                                                    2 s): DJSM's rule 5.  Like HOME, the
                                                    next ``reset()`` puts the robot back at
                                                    its start pose
    truncated           bool                        the episode reached ``max_episode_s`` of
                                                    simulated time (default 60 s)
    start pose          ``start``                   ``"home"`` (default): the track's home
                                                    pose, off the line, where DJSM trains;
                                                    ``"line"``: a point of the centreline
                                                    drawn from ``np_random``, heading along
                                                    it; ``reset(options={"pose": (x, y,
                                                    theta)})`` overrides either
    info                dict                        ``t_ms`` (int, simulated ms since the
                                                    reset), ``progress_m`` (m, signed, along
                                                    the centreline since the reset),
                                                    ``laps`` (progress / track length),
                                                    ``seen_mask`` (0..15), ``cross_track_m``
                                                    (m), ``timeout`` (bool)
    ==================  ==========================  ==========================================

    ``reset(seed=n)`` seeds both ``np_random`` and the world's sensor noise, so the same
    seed and the same actions give the same trajectory; ``reset()`` without a seed goes
    on with both generators, as the robot's sensors would.

    Why ``MultiBinary(4)`` rather than ``Discrete(16)``: it is what the robot measures,
    one bit per sensor, so an agent with function approximation sees which sensor is
    which; a tabular agent gets its row index with :func:`bits_mask`, the same index
    the target's truth table uses.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 (Gymnasium declares it so)

    def __init__(
        self,
        track: str | Track = "oval",
        target: str = "P2",
        world_config: WorldConfig = WorldConfig(),
        firmware: FirmwareConfig = FirmwareConfig(),
        decision_ticks: int = 1,
        max_episode_s: float = DEFAULT_MAX_EPISODE_S,
        start: str = START_HOME,
        timeout_penalty: float = 0.0,
    ) -> None:
        if type(decision_ticks) is not int or decision_ticks < 1:
            raise UsageError(f"decision_ticks is {decision_ticks!r}; it must be an int >= 1")
        if not max_episode_s > 0:
            raise UsageError(f"max_episode_s is {max_episode_s!r}; it must be positive")
        if start not in (START_HOME, START_LINE):
            raise UsageError(f"start is {start!r}; it must be {START_HOME!r} or {START_LINE!r}")
        if not timeout_penalty >= 0:
            raise UsageError(f"timeout_penalty is {timeout_penalty!r}; it must be >= 0")
        self.track = resolve_track(track)
        self.target = target
        self.table = target_table(target)
        self.firmware = firmware
        self.decision_ticks = decision_ticks
        self.max_episode_ms = round(max_episode_s * 1000)
        self.timeout_ms = firmware.timeout_ms
        self.start = start
        self.timeout_penalty = float(timeout_penalty)
        self._pwm = tuple((int(left), int(right)) for left, right in firmware.pwm)
        self._sensors = firmware_reading(firmware)
        self.observation_space = spaces.MultiBinary(4)
        self.action_space = spaces.Discrete(len(MOVES))
        try:
            self.world = LineWorld(self.track, world_config)
        except SimError as exc:
            raise UsageError(str(exc)) from exc
        self._obs: Observation | None = None
        self._same_since_ms = 0
        self._done = True

    def reward_of(self, mask: int) -> float:
        """T(S) for a seen-mask: 1.0 when the target holds."""
        return 1.0 if truth(self.table, mask) else 0.0

    def _start_pose(self, options: dict[str, Any] | None) -> Pose:
        if options and "pose" in options:
            x, y, theta = options["pose"]
            return float(x), float(y), float(theta)
        if self.start == START_LINE:
            return self.track.pose_at(float(self.np_random.uniform(0.0, self.track.length)))
        return self.track.home

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        try:
            obs = self.world.reset(seed=seed, pose=self._start_pose(options))
        except SimError as exc:
            raise UsageError(str(exc)) from exc
        self._sensors.reset()
        mask = self._sensors.update(obs.adc)
        self._obs = obs
        self._same_since_ms = obs.t_ms
        self._done = False
        return mask_bits(mask), self._info(obs, mask, timeout=False)

    def step(self, action: int | np.integer[Any]) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._done or self._obs is None:
            raise UsageError("step() after the episode ended; call reset() first")
        if not self.action_space.contains(action):
            raise UsageError(f"action {action!r} is not one of 0..3 (F, B, L, R)")
        pwm_left, pwm_right = self._pwm[int(action)]
        before = self._sensors.mask
        sensors, world = self._sensors, self.world
        obs = self._obs
        for _ in range(self.decision_ticks):
            obs = world.step(pwm_left, pwm_right)
            mask = sensors.update(obs.adc)
            if mask != before:
                # The hold of rule 5 restarts whenever S changes, also inside a decision.
                before = mask
                self._same_since_ms = obs.t_ms
        self._obs = obs
        mask = sensors.mask
        timeout = obs.t_ms - self._same_since_ms >= self.timeout_ms
        reward = self.reward_of(mask) - (self.timeout_penalty if timeout else 0.0)
        truncated = not timeout and obs.t_ms >= self.max_episode_ms
        self._done = timeout or truncated
        return mask_bits(mask), reward, timeout, truncated, self._info(obs, mask, timeout)

    def _info(self, obs: Observation, mask: int, timeout: bool) -> dict[str, Any]:
        return {
            "t_ms": obs.t_ms,
            "progress_m": obs.progress_m,
            "laps": obs.progress_m / self.track.length,
            "seen_mask": mask,
            "cross_track_m": obs.cross_track_m,
            "timeout": timeout,
        }
