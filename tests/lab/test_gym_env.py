"""The Gymnasium environment: API conformance, determinism, reward = T, rule-5 termination."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.sensing import LineSensors
from host.errors import UsageError
from host.lab.gym_env import LineFollowEnv, bits_mask, firmware_reading, mask_bits
from protocol import FirmwareConfig, compile_target
from protocol.target import truth
from protocol.words import seen_mask
from paths import RING


@pytest.mark.parametrize("start", ["home", "line"])
def test_passes_the_gymnasium_env_checker_without_warnings(start: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(LineFollowEnv(RING, "P2", start=start), skip_render_check=True)


def _rollout(env: LineFollowEnv, seed: int, actions: list[int]) -> list[tuple[object, ...]]:
    obs, info = env.reset(seed=seed)
    out: list[tuple[object, ...]] = [(tuple(obs), info)]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((tuple(obs), reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            out.append((tuple(obs), info))
    return out


def test_same_seed_same_trajectory_other_seed_other_start() -> None:
    actions = [int(a) for a in np.random.default_rng(7).integers(0, 4, size=600)]
    a = _rollout(LineFollowEnv(RING, "P2", start="line"), 3, actions)
    b = _rollout(LineFollowEnv(RING, "P2", start="line"), 3, actions)
    assert a == b
    env = LineFollowEnv(RING, "P2", start="line")
    env.reset(seed=3)
    pose3 = env.world.pose
    env.reset(seed=4)
    assert env.world.pose != pose3


@pytest.mark.parametrize("target", ["P2", "P1 OR P2 OR P3 OR P4", "P2 AND NOT P1", "FALSE"])
def test_reward_is_the_target_truth_table_of_the_state_after_the_step(target: str) -> None:
    env = LineFollowEnv(RING, target, start="line")
    table = compile_target(target)
    rng = np.random.default_rng(11)
    obs, _ = env.reset(seed=1)
    seen = set()
    for _ in range(1500):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(4)))
        mask = bits_mask(obs)
        assert info["seen_mask"] == mask
        assert reward == (1.0 if truth(table, mask) else 0.0)
        seen.add(mask)
        if terminated or truncated:
            obs, _ = env.reset()
    assert len(seen) > 2  # the walk saw the line with some sensors and lost it
    for mask in range(16):
        assert env.reward_of(mask) == float(truth(table, mask))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(*[st.integers(0, 1023)] * 4), min_size=1, max_size=40))
def test_thresholds_are_the_firmware_hysteresis(readings: list[tuple[int, int, int, int]]) -> None:
    config = FirmwareConfig()
    ours = firmware_reading(config)
    firmware = LineSensors(config.threshold_on, config.threshold_off)
    for adc in readings:
        assert ours.update(adc) == seen_mask(firmware.update(adc))


def test_observation_bits_are_sensors_one_to_four() -> None:
    for mask in range(16):
        bits = mask_bits(mask)
        assert bits.dtype == np.int8 and bits.shape == (4,)
        assert [int(b) for b in bits] == [(mask >> k) & 1 for k in range(4)]
        assert bits_mask(bits) == mask


def test_unchanged_state_for_the_timeout_terminates_like_rule_5() -> None:
    # Straight ahead from home crosses the line, then meets the wall with nothing seen.
    env = LineFollowEnv("oval", "P2")
    obs, info = env.reset(seed=0)
    last_change, mask = info["t_ms"], bits_mask(obs)
    while True:
        obs, _, terminated, truncated, info = env.step(0)
        if bits_mask(obs) != mask:
            last_change, mask = info["t_ms"], bits_mask(obs)
        if terminated or truncated:
            break
    assert terminated and not truncated and info["timeout"]
    assert info["t_ms"] - last_change == FirmwareConfig().timeout_ms
    with pytest.raises(UsageError):
        env.step(0)
    obs, info = env.reset()
    assert env.world.pose == pytest.approx(env.track.home)
    assert info["t_ms"] == 0 and info["progress_m"] == 0.0


def test_timeout_penalty_is_paid_on_the_terminating_step_only() -> None:
    env = LineFollowEnv("oval", "P2", timeout_penalty=1.0)
    env.reset(seed=0)
    rewards: list[float] = []
    while True:
        _, reward, terminated, truncated, _ = env.step(0)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    assert rewards[-1] == -1.0 and min(rewards[:-1]) >= 0.0


def test_episode_cap_truncates_and_decision_period_holds_several_ticks() -> None:
    env = LineFollowEnv(RING, "P2", start="line", max_episode_s=0.3, decision_ticks=5)
    env.reset(seed=2)
    steps = []
    while True:
        _, _, terminated, truncated, info = env.step(2)
        steps.append(info["t_ms"])
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert steps == [50, 100, 150, 200, 250, 300]
    assert info["laps"] == pytest.approx(info["progress_m"] / env.track.length)


def test_bad_settings_and_actions_are_usage_errors() -> None:
    with pytest.raises(UsageError, match="expected"):
        LineFollowEnv(RING, "P1 AND (P2")
    with pytest.raises(UsageError):
        LineFollowEnv("no-such-track")
    with pytest.raises(UsageError):
        LineFollowEnv(RING, "P2", decision_ticks=0)
    with pytest.raises(UsageError):
        LineFollowEnv(RING, "P2", start="anywhere")
    env = LineFollowEnv(RING, "P2")
    with pytest.raises(UsageError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(UsageError):
        env.step(4)
