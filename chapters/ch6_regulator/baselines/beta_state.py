"""SRCPO's beta: a learned sampler of the dual variables and the env wrapper that tracks them per step.

E[(Z - beta)^+] is not an expectation of a per-step signal, but it is Markov in the augmented state
(s_t, beta_t) with beta_0 = beta and beta_{t+1} = (beta_t - c_t) / gamma, since
(Z - beta)^+ = gamma^t (Z_t - beta_t)^+ for the cost-to-go Z_t (the CVaR-MDP augmentation). The policy and
critics are therefore conditioned on beta_t, appended to the observation as symlog(beta_t) / symlog(z_max).
The wrapper also reports each episode's first observation (with beta_0), where SRCPO evaluates R(beta).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from torch import nn


def encode_beta(beta: Any, z_max: float) -> Any:
    """Observation feature of beta_t: sign(b) log(1 + |b|) / log(1 + z_max) (invertible, bounded growth)."""
    lib = th if isinstance(beta, th.Tensor) else np
    return lib.sign(beta) * lib.log1p(lib.abs(beta)) / np.log1p(z_max)


def decode_beta(feature: Any, z_max: float) -> Any:
    """Inverse of `encode_beta`."""
    lib = th if isinstance(feature, th.Tensor) else np
    return lib.sign(feature) * lib.expm1(lib.abs(feature) * np.log1p(z_max))


class BetaSampler(nn.Module):
    """Truncated normal over beta in [0, z_max]^J with a learned mean and a fixed std (SRCPO: 0.05 of the
    range); `sample` reparameterises, so the outer loss -V_r + k relu(R - d) trains the mean. The mean is a
    parameter in units of z_max, projected back into [0, 1] after each step (`project`)."""

    def __init__(self, n_levels: int, z_max: float, std: float = 0.05, init: float = 0.01) -> None:
        super().__init__()
        self.z_max, self.std = float(z_max), float(std)
        self.mean_param = nn.Parameter(th.full((n_levels,), float(init)))

    @property
    def mean_unit(self) -> th.Tensor:
        return self.mean_param.clamp(0.0, 1.0)

    @th.no_grad()
    def project(self) -> None:
        self.mean_param.clamp_(0.0, 1.0)

    def mean(self) -> np.ndarray:
        return (self.mean_unit.detach().cpu().numpy() * self.z_max).astype(np.float64)

    def sample(self, n: int) -> th.Tensor:
        """n reparameterised draws (n, J), truncated to the range by resampling the noise."""
        mu = self.mean_unit
        eps = th.randn(n, len(mu), device=mu.device)
        for _ in range(20):  # redraw the noise of out-of-range draws (few, std is small)
            bad = ((mu + self.std * eps) < 0) | ((mu + self.std * eps) > 1)
            if not bad.any():
                break
            eps = th.where(bad, th.randn_like(eps), eps)
        return (mu + self.std * eps).clamp(0.0, 1.0) * self.z_max


def beta_sampler_loss(q_reward: th.Tensor, risk: th.Tensor, threshold: float, penalty: float) -> th.Tensor:
    """SRCPO's outer loss for beta draws (n_beta, n_s0): -E[Q_r] + k relu(R(beta) - d/(1-gamma)), where
    R(beta) is the sub-risk averaged over initial states for each draw (baselines.md, beta loss)."""
    return -q_reward.mean() + penalty * th.relu(risk.mean(-1) - threshold).mean()


class BetaStateWrapper(gym.Wrapper):
    """Appends the J encoded beta_t to a Box observation; beta_0 is drawn at every reset from the
    distribution the algorithm last set (`set_beta_distribution`); `info["beta"]` holds beta_{t+1} and
    `info["episode_initial_obs"]` the episode's first (augmented) observation."""

    def __init__(self, env: gym.Env, n_levels: int = 1, z_max: float = 100.0, gamma: float = 0.99) -> None:
        super().__init__(env)
        if not isinstance(env.observation_space, gym.spaces.Box):
            raise TypeError("BetaStateWrapper needs a Box observation space")
        self.n_levels, self.z_max, self.gamma = n_levels, float(z_max), float(gamma)
        low = np.append(env.observation_space.low, -np.inf * np.ones(n_levels)).astype(np.float32)
        high = np.append(env.observation_space.high, np.inf * np.ones(n_levels)).astype(np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.beta_mean = np.full(n_levels, 0.5 * self.z_max)
        self.beta_std = 0.0
        self.beta = self.beta_mean.copy()
        self.initial_obs: np.ndarray | None = None
        self._rng = np.random.default_rng()

    def set_beta_distribution(self, mean: np.ndarray, std: float) -> None:
        """Mean (J,) and std (fraction of z_max) of the next resets' beta_0; std 0 gives the mean."""
        self.beta_mean, self.beta_std = np.asarray(mean, dtype=np.float64).reshape(self.n_levels), float(std)

    def _draw(self) -> np.ndarray:
        mu = self.beta_mean / self.z_max
        u = mu + self.beta_std * self._rng.standard_normal(self.n_levels)
        for _ in range(20):
            bad = (u < 0) | (u > 1)
            if not bad.any():
                break
            u = np.where(bad, mu + self.beta_std * self._rng.standard_normal(self.n_levels), u)
        return np.clip(u, 0.0, 1.0) * self.z_max

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        return np.append(obs, encode_beta(self.beta, self.z_max)).astype(np.float32)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        if kwargs.get("seed") is not None:
            self._rng = np.random.default_rng(kwargs["seed"] + 7919)
        obs, info = self.env.reset(**kwargs)
        self.beta = self._draw()
        self.initial_obs = self._augment(obs)
        return self.initial_obs.copy(), {**info, "beta": self.beta.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.beta = (self.beta - float(info.get("cost", 0.0))) / self.gamma
        info = {**info, "beta": self.beta.copy(), "episode_initial_obs": self.initial_obs}
        return self._augment(obs), reward, terminated, truncated, info
