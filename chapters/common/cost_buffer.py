"""Replay buffer that stores the per-step cost next to the reward (thesis Algorithm 1, line 6)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class CostReplayBufferSamples(NamedTuple):
    """SB3's replay samples plus `costs` (batch, 1)."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    costs: th.Tensor
    discounts: th.Tensor | None = None


class CostReplayBuffer(ReplayBuffer):
    """SB3 `ReplayBuffer` that also keeps `info["cost"]` of every transition (0 where absent)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.costs = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        self.costs[self.pos] = np.array([float(info.get("cost", 0.0)) for info in infos], dtype=np.float32)
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> CostReplayBufferSamples:
        env_idx = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.optimize_memory_usage:
            next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_idx, :]
        else:
            next_obs = self.next_observations[batch_inds, env_idx, :]
        # Only true terminations mask the bootstrap; time-limit truncations do not.
        dones = self.dones[batch_inds, env_idx] * (1 - self.timeouts[batch_inds, env_idx])
        data = (
            self._normalize_obs(self.observations[batch_inds, env_idx, :], env),
            self.actions[batch_inds, env_idx, :],
            self._normalize_obs(next_obs, env),
            dones.reshape(-1, 1),
            self._normalize_reward(self.rewards[batch_inds, env_idx].reshape(-1, 1), env),
            self.costs[batch_inds, env_idx].reshape(-1, 1),
        )
        return CostReplayBufferSamples(*map(self.to_torch, data))
