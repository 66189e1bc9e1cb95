"""Gaussian observation and action noise for any Box env (thesis Sec. 6.5.8 robustness study)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class GaussianNoise(gym.Wrapper):
    """Adds N(0, sigma^2) to every observation (sensor error) and every action (actuator error).

    The noisy action is clipped to the action box, the noisy observation is not (as in the thesis:
    "inject Gaussian noise into both observations and actions"). Noise is drawn from the env's own
    seeded generator, so a seeded run is reproducible.
    """

    def __init__(self, env: gym.Env, obs_sigma: float, action_sigma: float | None = None) -> None:
        super().__init__(env)
        if obs_sigma < 0 or (action_sigma is not None and action_sigma < 0):
            raise ValueError(f"noise sigmas must be >= 0, got {obs_sigma}, {action_sigma}")
        self.obs_sigma = float(obs_sigma)
        self.action_sigma = float(obs_sigma if action_sigma is None else action_sigma)

    def _noisy_obs(self, obs: np.ndarray) -> np.ndarray:
        noise = self.np_random.normal(0.0, self.obs_sigma, size=np.shape(obs)) if self.obs_sigma else 0.0
        return (obs + noise).astype(self.observation_space.dtype)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return self._noisy_obs(obs), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action)
        if self.action_sigma:
            space = self.action_space
            action = np.clip(
                action + self.np_random.normal(0.0, self.action_sigma, np.shape(action)),
                space.low,
                space.high,
            )
        obs, reward, terminated, truncated, info = self.env.step(action.astype(self.action_space.dtype))
        return self._noisy_obs(obs), reward, terminated, truncated, info
