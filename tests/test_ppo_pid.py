"""PPO-PID: cost GAE, the penalised advantage, the per-rollout PID step, save/load."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import RolloutBuffer

from chapters.ch6_regulator.baselines import PPOPID
from chapters.ch6_regulator.baselines.ppo_pid import penalized_advantage
from chapters.common.gae import gae


def test_gae_matches_sb3_on_the_same_rollout() -> None:
    rng = np.random.default_rng(0)
    space = gym.spaces.Box(-1, 1, (1,), np.float32)
    buf = RolloutBuffer(16, space, space, device="cpu", gamma=0.9, gae_lambda=0.8, n_envs=2)
    starts = (rng.random((16, 2)) < 0.2).astype(np.float32)
    rewards, values = rng.normal(size=(16, 2)).astype(np.float32), rng.normal(size=(16, 2)).astype(np.float32)
    for t in range(16):
        buf.add(
            np.zeros((2, 1)), np.zeros((2, 1)), rewards[t], starts[t], th.as_tensor(values[t]), th.zeros(2)
        )
    last_v, last_d = rng.normal(size=2).astype(np.float32), np.array([True, False])
    buf.compute_returns_and_advantage(th.as_tensor(last_v), last_d)
    adv, ret = gae(rewards, values, starts, last_v, last_d, gamma=0.9, lam=0.8)
    np.testing.assert_allclose(adv, buf.advantages, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ret, buf.returns, rtol=1e-5, atol=1e-6)


def test_penalized_advantage() -> None:
    out = penalized_advantage(th.tensor([1.0, -2.0]), th.tensor([0.5, 1.0]), lam=3.0)
    assert th.allclose(out, th.tensor([(1 - 1.5) / 4, (-2 - 3.0) / 4]))


def _model(**kw) -> PPOPID:
    return PPOPID(
        "MlpPolicy", gym.make("SpeedLimit1D-v0"), n_steps=100, batch_size=50, n_epochs=2, seed=0,
        cost_limit=0.0, pid_kwargs={"kp": 0.05, "ki": 0.05, "kd": 0.0}, **kw,
    )  # fmt: skip


def test_ppo_pid_raises_lambda_while_episodes_cost_and_records_costs() -> None:
    model = _model()
    start = model.pid.value
    model.learn(400)
    stats = model.log_quantities()
    assert model.episode_costs and model.episode_costs.mean > 0  # a random start speeds past 0.5
    assert model.pid.value > start and stats["lagrange_multiplier"] == model.pid.value
    assert np.isfinite([stats["policy_loss"], stats["value_loss"], stats["cost_value_loss"]]).all()
    costs = model.rollout_buffer.costs
    binary = np.isin(costs, [0.0, 1.0])
    assert costs.sum() > 0 and (~binary).sum() <= 2  # 50-step episodes: at most 2 truncations per rollout
    assert np.isfinite(costs).all()  # a truncated episode adds gamma * V_c(terminal obs) to its last cost
    assert np.all(model.rollout_buffer.cost_advantages.mean() == pytest.approx(0.0, abs=1e-5))


def test_ppo_pid_save_load(tmp_path) -> None:
    model = _model()
    model.learn(200)
    model.save(tmp_path / "m.zip")
    loaded = PPOPID.load(tmp_path / "m.zip")
    obs = np.array([[0.3, 0.2]], np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    assert loaded.pid.value == model.pid.value
