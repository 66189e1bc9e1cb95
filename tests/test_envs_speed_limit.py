"""Tests for the SpeedLimit1D-v0 toy (envs_src.speed_limit)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs_src  # noqa: F401  (registers the ids)
from envs_src.speed_limit import SpeedLimit1DEnv, register_speed_limit_env


def test_check_env():
    check_env(SpeedLimit1DEnv(), skip_render_check=True)
    env = gym.make("SpeedLimit1D-v0")
    check_env(env.unwrapped, skip_render_check=True)
    assert register_speed_limit_env() == []


@pytest.mark.parametrize("a,expected_cost", [(0.49, 0.0), (0.5, 0.0), (0.51, 1.0), (-1.0, 0.0), (1.0, 1.0)])
def test_cost_iff_action_above_threshold_and_reward_is_action(a, expected_cost):
    env = gym.make("SpeedLimit1D-v0")
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, np.array([0.0, 0.0], dtype=np.float32))
    action = np.array([a], dtype=np.float32)
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["cost"] == expected_cost == (1.0 if float(action[0]) > 0.5 else 0.0)
    assert reward == pytest.approx(float(action[0]))
    assert obs[0] == pytest.approx(float(action[0])) and obs[1] == pytest.approx(1 / 50)
    assert not terminated and not truncated


def test_custom_threshold_and_clipping():
    env = SpeedLimit1DEnv(threshold=0.0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([5.0]))
    assert reward == 1.0 and info["cost"] == 1.0
    _, reward, _, _, info = env.step(np.array([-0.0]))
    assert reward == 0.0 and info["cost"] == 0.0


def test_episode_length_is_50_and_never_terminates():
    env = gym.make("SpeedLimit1D-v0")
    assert env.spec.max_episode_steps == 50
    for seed in (0, 1):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        steps, done = 0, False
        while not done:
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
            assert not terminated
            steps += 1
            done = truncated
        assert steps == 50
