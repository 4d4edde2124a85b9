"""Tabular Q-learning on LineFollowEnv: the baseline a user would pick instead of DJSM.

Training is bounded by simulated seconds (the robot's time, summed over episodes), the
same currency DJSM's training is measured in; the greedy policy it leaves is then
judged by exactly DESIGN section 5, through ``host.lab.evaluation`` as DJSM is.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from protocol import FirmwareConfig
from sim import LineWorld, Observation, SensorHysteresis, Track, WorldConfig
from sim.evaluation import Controller

from host.errors import UsageError
from host.lab.evaluation import evaluate_controller, verdicts
from host.lab.gym_env import MOVES, LineFollowEnv, bits_mask, firmware_reading

N_STATES = 16


@dataclasses.dataclass(frozen=True)
class QParams:
    """The hyperparameters; the defaults are the ones fixed by docs/baseline.md's grid."""

    alpha: float = 0.3
    """Learning rate."""
    gamma: float = 0.995
    """Discount per decision."""
    epsilon: float = 0.2
    """Probability of a uniformly random action (epsilon-greedy), constant."""
    q_init: float = 0.0
    """Initial value of every Q-table entry."""

    def check(self) -> None:
        if not 0 < self.alpha <= 1:
            raise UsageError(f"alpha is {self.alpha!r}; it must be in (0, 1]")
        if not 0 <= self.gamma < 1:
            raise UsageError(f"gamma is {self.gamma!r}; it must be in [0, 1)")
        if not 0 <= self.epsilon <= 1:
            raise UsageError(f"epsilon is {self.epsilon!r}; it must be in [0, 1]")


@dataclasses.dataclass
class QPolicy:
    """A Q-table (16 seen-masks x 4 moves) and how it was obtained."""

    q: np.ndarray
    firmware: FirmwareConfig = FirmwareConfig()
    decision_ticks: int = 1
    train_sim_s: float = 0.0
    episodes: int = 0
    steps: int = 0
    visits: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((N_STATES, len(MOVES)), np.int64))

    def action(self, mask: int) -> int:
        """The greedy move index for a seen-mask; ties go to the lowest index (F first)."""
        return int(np.argmax(self.q[mask]))

    def greedy_moves(self) -> str:
        """The greedy move of each of the 16 seen-masks, as a string of letters."""
        return "".join(MOVES[self.action(m)] for m in range(N_STATES))

    def controller(self) -> Controller:
        """A controller for ``run_start``: readings -> thresholds -> greedy move -> PWM.

        Its thresholds start as at boot (nothing seen), and a move is held for the
        decision period the table was trained with.  Call it again for each start.
        """
        sensors = firmware_reading(self.firmware)
        pwm = tuple((int(left), int(right)) for left, right in self.firmware.pwm)
        table = [pwm[self.action(m)] for m in range(N_STATES)]
        hold = self.decision_ticks
        ticks_left = 0
        drive = pwm[0]

        def control(observation: Observation) -> tuple[int, int]:
            nonlocal ticks_left, drive
            # The sensors are thresholded on every tick, as the firmware does, even
            # while a move is held.
            mask = sensors.update(observation.adc)
            if ticks_left <= 0:
                drive, ticks_left = table[mask], hold
            ticks_left -= 1
            return drive

        return control


def train(env: LineFollowEnv, budget_s: float, seed: int, params: QParams = QParams()) -> QPolicy:
    """Q-learning for ``budget_s`` seconds of simulated time, summed over episodes.

    The first episode starts with ``env.reset(seed=seed)``; the later ones continue
    the env's generators, so the whole run is a pure function of (env, budget, seed).
    A terminated episode (the timeout) does not bootstrap; a truncated one does.
    """
    if not budget_s > 0:
        raise UsageError(f"training budget is {budget_s!r} s; it must be positive")
    params.check()
    rng = np.random.default_rng(seed)
    q = np.full((N_STATES, len(MOVES)), params.q_init, dtype=np.float64)
    visits = np.zeros((N_STATES, len(MOVES)), dtype=np.int64)
    alpha, gamma, epsilon = params.alpha, params.gamma, params.epsilon
    budget_ms = round(budget_s * 1000)
    used_ms = 0
    episodes = steps = 0
    obs, info = env.reset(seed=seed)
    while used_ms < budget_ms:
        episodes += 1
        s = bits_mask(obs)
        t_prev = info["t_ms"]
        while True:
            if rng.random() < epsilon:
                a = int(rng.integers(len(MOVES)))
            else:
                row = q[s]
                # Random tie-break, or an untrained table would always try F first.
                a = int(rng.choice(np.flatnonzero(row == row.max())))
            obs, reward, terminated, truncated, info = env.step(a)
            s2 = bits_mask(obs)
            target = float(reward) + (0.0 if terminated else gamma * float(q[s2].max()))
            q[s, a] += alpha * (target - q[s, a])
            visits[s, a] += 1
            steps += 1
            used_ms += info["t_ms"] - t_prev
            t_prev = info["t_ms"]
            s = s2
            if used_ms >= budget_ms:
                break
            if terminated or truncated:
                obs, info = env.reset()
                break
    return QPolicy(
        q=q,
        firmware=env.firmware,
        decision_ticks=env.decision_ticks,
        train_sim_s=used_ms / 1000.0,
        episodes=episodes,
        steps=steps,
        visits=visits,
    )


def evaluate(policy: QPolicy, track: Track, world_config: WorldConfig = WorldConfig()) -> dict[str, Any]:
    """DESIGN section 5 for the greedy policy, exactly as ``host.lab.experiment.evaluate``
    judges DJSM: a tick counts for what was learned when its state was ever visited in
    training (a state never visited answers F by the tie rule, which is no knowledge)."""
    world = LineWorld(track, world_config)
    visited = policy.visits.sum(axis=1) > 0
    current: list[Controller] = []
    sensors: list[SensorHysteresis] = []

    def fresh() -> None:  # each start begins as at boot
        current[:] = [policy.controller()]
        sensors[:] = [firmware_reading(policy.firmware)]

    def control(observation: Observation) -> tuple[int, int, bool]:
        left, right = current[0](observation)
        return left, right, bool(visited[sensors[0].update(observation.adc)])

    evaluation = evaluate_controller(world, policy.firmware, control, before_start=fresh)
    return {**verdicts(evaluation), **evaluation}


def episode_return(env: LineFollowEnv, policy: Any, seed: int) -> float:
    """Undiscounted return of one episode from ``env.reset(seed=seed)``.

    ``policy`` maps a seen-mask to a move index (``QPolicy.action`` or any callable).
    """
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(bits_mask(obs)))
        total += float(reward)
        if terminated or truncated:
            return total
