"""Saute's safety state and reward replacement, Simmer's budget controller, PPOSimmer end to end."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from chapters.ch6_regulator.baselines import PPOSimmer
from chapters.ch6_regulator.baselines.saute import SauteWrapper, normalised_budget
from chapters.ch6_regulator.baselines.simmer import SimmerController


def test_saute_state_and_reward_follow_their_equations() -> None:
    env = SauteWrapper(gym.make("SpeedLimit1D-v0"), safety_budget=2.0, saute_gamma=0.9, max_ep_len=50)
    B = 2.0 * (1 - 0.9**50) / ((1 - 0.9) * 50)
    assert env.B == pytest.approx(B) == pytest.approx(normalised_budget(2.0, 0.9, 50))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3,) and obs[-1] == pytest.approx(1.0)
    z = 1.0
    for action in [0.9, 0.1, 0.9, 0.9, 0.1]:  # cost 1 when the speed exceeds 0.5
        obs, reward, *_, info = env.step(np.array([action], np.float32))
        z = (z - (1.0 if action > 0.5 else 0.0) / B) / 0.9
        assert info["saute_z"] == pytest.approx(z) and obs[-1] == pytest.approx(z, rel=1e-6)
        assert info["task_reward"] == pytest.approx(action)
        assert reward == (pytest.approx(action) if z > 0 else -1.0)
    assert z < 0  # the budget is spent: the last reward was replaced


def test_simmer_budget_moves_down_when_costs_exceed_it_and_back_up() -> None:
    ctrl = SimmerController(
        upper_budget=25.0, initial_budget=25.0, saute_gamma=0.999, horizon=1000, kp=0.5, ki=0.0, polyak=0.0
    )
    down = [ctrl.update(100.0) for _ in range(40)]
    assert down[-1] < 25.0 and np.all(np.diff(down) <= 1e-12)
    up = [ctrl.update(0.0) for _ in range(400)]
    assert up[-1] > down[-1] and max(up) <= 25.0 + 1e-9
    assert up[-1] == pytest.approx(25.0)  # recovers to the upper budget while episodes cost nothing


def test_simmer_saute_budget_reaches_the_wrapped_envs() -> None:
    env = PPOSimmer.wrap_env(gym.make("SpeedLimit1D-v0"), safety_budget=5.0, upper_budget=5.0, max_ep_len=50)
    model = PPOSimmer(
        "MlpPolicy", env, safety_budget=5.0, upper_budget=5.0, max_ep_len=50, kp=0.5, ki=0.01,
        n_steps=100, batch_size=50, n_epochs=2, seed=0,
    )  # fmt: skip
    model.learn(400)
    stats = model.log_quantities()
    assert stats["window_episode_cost"] > 5.0  # random speeds overspend a budget of 5 per 50 steps
    assert stats["simmer_budget"] < 5.0
    assert model.env.get_attr("budget")[0] == pytest.approx(stats["simmer_budget"])
    with pytest.raises(ValueError, match="wrap_env"):
        PPOSimmer("MlpPolicy", gym.make("SpeedLimit1D-v0"))
