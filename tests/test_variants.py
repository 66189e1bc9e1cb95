"""Run names for ablations and the noise wrapper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from chapters.ch6_regulator.variants import parse_run_name, run_name
from chapters.common.config import ConfigError
from chapters.common.noise import GaussianNoise


def test_run_names_round_trip() -> None:
    assert run_name("sac_reg") == "sac_reg" == run_name("sac_reg", "default")
    name = run_name("sac_reg", "regulator.lam=0.05,noise=0.1")
    run = parse_run_name(name)
    assert (run.method, run.overrides, run.noise) == ("sac_reg", ["regulator.lam=0.05"], 0.1)
    assert run.variant == "regulator.lam=0.05,noise=0.1"
    assert parse_run_name("td3_reg").variant == "default"
    with pytest.raises(ConfigError, match="key=value"):
        parse_run_name("sac_reg@lam")


def test_gaussian_noise_perturbs_obs_and_actions_reproducibly() -> None:
    class Echo(gym.Env):
        observation_space = gym.spaces.Box(-10, 10, (3,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (3,), np.float32)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(3, np.float32), {}

        def step(self, action):
            return np.array(action, np.float32), 0.0, False, False, {}  # observes the executed action

    runs = []
    for _ in range(2):
        env = GaussianNoise(Echo(), 0.1)
        obs0, _ = env.reset(seed=1)
        obs = [env.step(np.full(3, 0.95, np.float32))[0] for _ in range(2000)]
        runs.append((obs0, np.array(obs)))
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    obs = runs[0][1]
    assert np.all(obs <= 1.0 + 1.0)  # executed action clipped to 1, then obs noise
    executed_plus_noise = obs - 0.95
    assert abs(executed_plus_noise.std() - np.sqrt(0.1**2 + 0.1**2)) < 0.03  # both noises, with clipping
    assert np.abs(runs[0][0]).max() > 0  # the first observation is noisy too
