"""Shared fixtures: one torch thread (the machine has two cores), the toy env, a smoke budget."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import envs_src  # noqa: F401  (registers the env ids)
from chapters.common.budget import Budget

torch.set_num_threads(1)


@pytest.fixture
def toy_env() -> gym.Env:
    return gym.make("SpeedLimit1D-v0")


@pytest.fixture
def tiny_budget() -> Budget:
    return Budget(
        total_timesteps=300,
        seeds=[0],
        learning_starts=50,
        log_every=50,
        eval_every=100,
        eval_episodes=1,
        checkpoint_every=100,
        buffer_size=5000,
    )
