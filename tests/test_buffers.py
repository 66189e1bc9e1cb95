"""The cost replay buffer stores info['cost'] aligned with its transition."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from chapters.ch6_regulator import CostReplayBuffer


def test_cost_is_stored_and_sampled_with_its_transition() -> None:
    obs_space = gym.spaces.Box(-10, 10, (2,), np.float32)
    act_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    buf = CostReplayBuffer(50, obs_space, act_space, device="cpu", n_envs=2)
    for t in range(30):  # wraps around the 25-slot (50 / 2 envs) buffer
        obs = np.full((2, 2), t, np.float32)
        buf.add(
            obs,
            obs + 1,
            np.zeros((2, 1)),
            np.array([t, t], np.float32),
            np.zeros(2),
            [{"cost": float(t % 3)}, {"cost": float(t % 3) + 10}],
        )
    batch = buf.sample(256)
    t = batch.observations[:, 0].numpy()
    env_offset = (batch.costs[:, 0].numpy() >= 10) * 10
    np.testing.assert_array_equal(batch.costs[:, 0].numpy(), t % 3 + env_offset)
    np.testing.assert_array_equal(batch.rewards[:, 0].numpy(), t)
    assert t.min() >= 5  # the oldest five were overwritten


def test_missing_cost_is_zero_and_timeouts_do_not_mask() -> None:
    space = gym.spaces.Box(-1, 1, (1,), np.float32)
    buf = CostReplayBuffer(10, space, space, device="cpu")
    buf.add(
        np.zeros((1, 1)),
        np.zeros((1, 1)),
        np.zeros((1, 1)),
        np.zeros(1),
        np.ones(1),
        [{"TimeLimit.truncated": True}],
    )
    batch = buf.sample(4)
    assert batch.costs.sum().item() == 0.0
    assert batch.dones.sum().item() == 0.0  # truncation is not termination
